"""scorbot-sim from Python: the force-controlled contour-tracking rig of the SCORBOT-ER VII.

The rig itself is Rust (``scorbot_sim._core``); this package hands it numpy arrays and Python
objects, and nothing is computed twice: a scenario loads and validates as the CLI loads it, a
run goes through the same run loop, scoring, trace, figures and recording as
``scorbot-sim run``.

- :class:`Scenario`: load a scenario file, read its dotted keys, derive changed copies.
- :func:`run`: replay a scenario with its own controller or with yours (an object with an
  ``update(measurement)`` method returning a :class:`Command`); metrics, trace, output files.
- :class:`Rig`: the plant step by step (``read`` a :class:`Measurement`, ``write`` a
  :class:`Command`, ``truth()``, ``score()``).
- :func:`run_sweep`: a planned sweep's variants with your controller on every core.
- :mod:`scorbot_sim.env`: Gymnasium environments (``pip install "scorbot-sim[gym]"``),
  registered as ``scorbot_sim/ContourTracking-v0`` and ``scorbot_sim/ResidualContourTracking-v0``
  when gymnasium is installed; :mod:`scorbot_sim.policy_io` what a policy observes and does,
  :mod:`scorbot_sim.policy_law` a trained policy as a controller.
- :mod:`scorbot_sim.pi_law` and :mod:`scorbot_sim.fuzzy_law`: two controllers in Python.

SI units (m, N, s, rad) everywhere but in scenario keys, which keep the file's units (their
names say which: ``radius_mm``, ``setpoint_kgf``). Frames: T, the task frame (the workpiece
plane is its xy plane, z up out of the workpiece); S, the force/torque sensor's frame.

Exceptions: :class:`ScenarioError` (a bad scenario or key, the CLI's one-line message),
:class:`ControllerError` (your controller raised or answered with something the rig cannot
apply; ``.result`` holds the run up to there), :class:`CommandError` (a command the rig
cannot apply, from :meth:`Rig.write`), :class:`RigError` (the plant, an output file, a closed
or ended rig) and :class:`InternalError` (a bug in the rig: Rust panicked).
"""

from ._core import (
    BuiltinController,
    Command,
    CommandError,
    ControllerError,
    InternalError,
    Measurement,
    Rig,
    RigError,
    RunResult,
    Scenario,
    ScenarioError,
    run,
)
from .sweeping import run_sweep, sweep_status
from . import _registration

__all__ = [
    "BuiltinController",
    "Command",
    "CommandError",
    "ControllerError",
    "InternalError",
    "Measurement",
    "Rig",
    "RigError",
    "RunResult",
    "Scenario",
    "ScenarioError",
    "run",
    "run_sweep",
    "sweep_status",
]
