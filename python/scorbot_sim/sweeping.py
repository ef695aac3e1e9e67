"""A planned sweep run with a Python controller, on every core.

Plan the sweep with the CLI (``scorbot-sim sweep plan SWEEP.toml --out DIR``), then::

    import scorbot_sim
    scorbot_sim.run_sweep("DIR", MyController)   # MyController(scenario) -> a controller

Each variant's result goes to ``DIR/results/<index>.json``, written by the same code as
``scorbot-sim sweep run-one``, so ``scorbot-sim sweep status DIR`` and ``sweep report DIR``
read them as their own. A variant with a result is skipped, so a sweep stopped half-way
resumes where it stopped. Each process steps its share of the variants three to a rapier
world, as ``scorbot-sim sweep run`` does, each result bit for bit the one it gets alone.
"""

from __future__ import annotations

import functools
import hashlib
import os
import pickle
from concurrent.futures import ProcessPoolExecutor
from typing import Callable, Optional

from . import _core


def controller_origin(factory: Callable) -> tuple[str, str]:
    """How a sweep's results name ``factory`` and replay a variant with it: ``(name,
    replay)``. The name is the factory's qualified name (``module.QualName``; a
    :func:`functools.partial`'s function) and the first 12 hex digits of the SHA-256 of its
    pickle, which holds its parameters (a partial's arguments, an instance's attributes), or
    ``unpicklable``. The replay is a shell command, ``{scenario}`` standing for the variant's
    scenario file; a factory with parameters must be rebuilt with them, which the command says.
    """
    function = factory.func if isinstance(factory, functools.partial) else factory
    if not hasattr(function, "__qualname__"):
        function = type(function)
    module = getattr(function, "__module__", None) or "__main__"
    qualified = f"{module}.{function.__qualname__}"
    try:
        digest = hashlib.sha256(pickle.dumps(factory, protocol=4)).hexdigest()[:12]
    except Exception:
        digest = "unpicklable"
    name = f"python {qualified} (sha256 {digest})"
    importable = function is factory and module != "__main__" and "<" not in qualified
    if not importable:
        replay = (
            f"rebuild the factory {qualified} (sha256 {digest}) and run "
            "scorbot_sim.run('{scenario}', factory(scorbot_sim.Scenario.load('{scenario}')))"
        )
    else:
        replay = (
            f"python3 -c \"import scorbot_sim, {module}; "
            "scenario = scorbot_sim.Scenario.load('{scenario}'); "
            f"scorbot_sim.run(scenario, {qualified}(scenario), out='runs/replay')\""
        )
    return name, replay


def sweep_status(directory: str | os.PathLike) -> dict:
    """The sweep's state as ``scorbot-sim sweep status`` counts it: ``count``, ``done``
    (variants whose run was made), ``passed`` (of those), ``failed`` (indices whose run could
    not be made) and ``missing`` (indices without a result)."""
    return _core.sweep_status(os.fspath(directory))


def run_sweep(
    directory: str | os.PathLike,
    factory: Callable,
    workers: Optional[int] = None,
    batch: int = 3,
    retry_failed: bool = False,
) -> dict:
    """Runs every variant of the sweep planned in ``directory`` that has no result yet (with
    ``retry_failed``, also every variant whose run could not be made before), with
    the controller ``factory(scenario)`` makes for each variant's :class:`Scenario`, on
    ``workers`` processes (default: one per core; 1 runs them in this process), each stepping
    its share ``batch`` (1 to 3) to a rapier world. Returns :func:`sweep_status` afterwards.

    ``factory`` must be picklable for ``workers > 1`` (a class or a function defined at a
    module's top level), as for any process pool. A controller that raises or answers with
    a command the rig cannot apply makes a variant that could not run (listed under
    ``failed``); the rest go on. Each result names the factory (:func:`controller_origin`),
    and ``scorbot-sim sweep report`` gives the command that replays a variant with it.
    Ctrl-C stops every run under way at its next period, keeps no result for them (they run
    again next time) and raises ``KeyboardInterrupt``.
    """
    directory = os.fspath(directory)
    status = _core.sweep_status(directory)
    missing = sorted(status["missing"] + (status["failed"] if retry_failed else []))
    if workers is None:
        workers = os.cpu_count() or 1
    if workers < 1:
        raise ValueError(f"workers must be at least 1, not {workers}")
    workers = min(workers, max(len(missing), 1))
    size = -(-len(missing) // workers) if missing else 1
    shares = [missing[i : i + size] for i in range(0, len(missing), size)]
    if workers == 1:
        for share in shares:
            _core.sweep_run_batch(directory, share, factory, batch, retry_failed)
    else:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            futures = [
                pool.submit(_core.sweep_run_batch, directory, share, factory, batch, retry_failed)
                for share in shares
            ]
            for future in futures:
                future.result()
    return sweep_status(directory)
