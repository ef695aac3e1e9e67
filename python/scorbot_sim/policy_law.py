"""A trained policy as a controller: ``run``, ``run_sweep`` and ``Rig`` drive it as any law.

Every period it observes the measurement and maps the policy's action to a command through
:class:`scorbot_sim.policy_io.PolicyIO`, the code the environment trains with, so the policy
meets the inputs it was trained on (and no ground truth)::

    import functools, scorbot_sim
    from scorbot_sim.policy_law import PolicyLaw
    scenario = scorbot_sim.Scenario.load("scenarios/fig08_path.toml")
    law = PolicyLaw.load(scenario, "runs/train/policy.zip")          # a Stable-Baselines3 save
    result = scorbot_sim.run(scenario, law, out="runs/learned")
    scorbot_sim.run_sweep("runs/robust", functools.partial(PolicyLaw.load, path="runs/train/policy.zip"))

A policy is any object with ``predict(observation, deterministic=True)`` returning
``(action, state)``, as Stable-Baselines3's models have; ``PolicyLaw(scenario, policy,
residual=…)`` wraps one in memory. ``PolicyLaw.load`` reads a model saved by
``python/examples/train.py``: the ``.zip`` and, beside it, the ``.json`` naming the algorithm
and the environment's settings (residual mode, step sizes), which must be the ones it was
trained with. Loading needs ``stable-baselines3`` (``pip install "./python[rl]"``).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, Optional

from . import Command
from .policy_io import PolicyIO

#: The Stable-Baselines3 algorithms ``load`` knows.
ALGORITHMS = ("PPO", "SAC")


class PolicyLaw:
    """A policy driving the rig through :class:`PolicyIO` (see the module)."""

    def __init__(
        self,
        scenario,
        policy: Any,
        *,
        residual: Optional[str] = None,
        max_step_m: float = 0.5e-3,
        residual_bound_m: float = 0.02e-3,
        name: Optional[str] = None,
    ) -> None:
        if not callable(getattr(policy, "predict", None)):
            raise TypeError(f"a policy needs a predict(observation) method; {policy!r} has none")
        self.policy = policy
        self.io = PolicyIO(
            scenario, residual=residual, max_step_m=max_step_m, residual_bound_m=residual_bound_m
        )
        self.period_s = self.io.period_s
        self.setpoint_n = self.io.setpoint_n
        self.friction_compensation = self.io.friction_compensation
        self.name = name or ("learned residual " + residual if residual else "learned")

    @classmethod
    def load(cls, scenario, path: str | os.PathLike) -> PolicyLaw:
        """The policy saved at ``path`` (a Stable-Baselines3 ``.zip``, its ``.json`` beside
        it) for a run of ``scenario``. Raises ``FileNotFoundError`` or ``ValueError`` naming
        the file and the field."""
        path = Path(path)
        settings_path = path.with_suffix(".json")
        try:
            settings = json.loads(settings_path.read_text())
        except FileNotFoundError:
            raise FileNotFoundError(f"{settings_path}: missing (train.py writes it beside the model)")
        except json.JSONDecodeError as error:
            raise ValueError(f"{settings_path}: line {error.lineno}: {error.msg}") from None
        algorithm = settings.get("algorithm")
        if algorithm not in ALGORITHMS:
            raise ValueError(f"{settings_path}: algorithm: {algorithm!r} is none of {ALGORITHMS}")
        environment = settings.get("environment", {})
        known = {"residual", "max_step_m", "residual_bound_m"}
        unknown = set(environment) - known
        if unknown:
            raise ValueError(f"{settings_path}: environment: unknown key {sorted(unknown)[0]!r}")
        import stable_baselines3

        model = getattr(stable_baselines3, algorithm).load(path, device="cpu")
        name = f"learned {settings.get('name', path.stem)}"
        return cls(scenario, model, name=name, **environment)

    def update(self, measurement) -> Command:
        """The command for the next period: the run's end if the measurement calls for it,
        else the policy's action on the observation of ``measurement``."""
        observation = self.io.observe(measurement)
        if self.io.ending is not None:
            return self.io.ending
        action, _ = self.policy.predict(observation, deterministic=True)
        return self.io.command(action)
