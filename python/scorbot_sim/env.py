"""A Gymnasium environment: follow the unknown contour with a held contact force.

Needs ``gymnasium`` 1.x (``pip install scorbot-sim[gym]``)::

    import scorbot_sim
    from scorbot_sim.env import ContourTrackingEnv
    scenario = scorbot_sim.Scenario.load("scenarios/fig08_path.toml")
    env = ContourTrackingEnv(scenario.with_changes({"plant.kind": "ideal"}))
    observation, info = env.reset(seed=0)

One step is one control period of the scenario (10 ms on the paper's rig), on the scenario's
plant through :class:`scorbot_sim.Rig`, so the same rules, trace and scoring hold as for
``scorbot-sim run`` (``env.score()`` judges the episode so far).

Observation, shape (4,), float64, the measurement in the task frame T (the workpiece plane is
xy): the tool centre's x and y relative to where the episode started, m, and the sensor's
force x and y, N (in contact it points from the wall into the pocket).

Action, shape (2,), float64: the tool centre's displacement over the next period, x and y in
T, m, within ``[-max_step_m, max_step_m]`` each (default 0.5 mm: 50 mm/s at 100 Hz). An
action outside the bounds is clipped to them; one that is not finite, or of another shape,
raises ``ValueError``. The environment names each period's phase for the rig: ``approach``
before the first contact, ``tracking`` while the in-plane force is at least the scenario's
contact threshold, ``recovering`` after a contact was lost.

Reward, per step: ``−(e / F_set)² − (gap / path_scale_m)²``, with e = F_set − |F| the force
error (N) of the measurement the step leads to and gap the true distance of the probe's
surface from the exact wall (ground truth, m; 0 on the exact tool path), ``path_scale_m``
default 1 mm; and ``−failure_penalty`` (default 10) on the step that ends in a safety stop
or a lost contact.

Termination: the loop is closed (the probe, by the ground truth, has gone once round the
contour since its first contact: ``info["progress_m"]`` reaches the perimeter), a safety stop
(the in-plane force above the scenario's ``max_force_n``), or contact lost for longer than
the scenario's ``max_contact_loss_s``. Truncation: the scenario's time limit. ``info``
holds ``time_s``, ``force_error_n``, ``wall_gap_m``, ``progress_m`` and ``in_contact``.

Seeds: ``reset(seed=s)`` runs the scenario with seed ``s`` (its sensor noise), so the same
seed and actions give the same episode exactly; ``reset()`` without a seed draws the next
episode's seed from the environment's generator.
"""

from __future__ import annotations

import os
from typing import Any, Optional

import gymnasium
import numpy as np
from gymnasium import spaces

from . import Command, Rig, RigError, Scenario, _core

#: The largest seed a scenario holds (TOML integers are signed 64-bit).
_SEED_LIMIT = 2**63 - 1


class ContourTrackingEnv(gymnasium.Env):
    """Contour tracking under force control on a scenario's plant (see the module)."""

    metadata = {"render_modes": []}

    def __init__(
        self,
        scenario: Scenario | str | os.PathLike,
        *,
        max_step_m: float = 0.5e-3,
        path_scale_m: float = 1e-3,
        failure_penalty: float = 10.0,
    ) -> None:
        if not (np.isfinite(max_step_m) and max_step_m > 0):
            raise ValueError(f"max_step_m must be a finite number > 0, not {max_step_m}")
        if not (np.isfinite(path_scale_m) and path_scale_m > 0):
            raise ValueError(f"path_scale_m must be a finite number > 0, not {path_scale_m}")
        scenario = _core._as_scenario(scenario)
        self.scenario = scenario
        self.max_step_m = float(max_step_m)
        self.path_scale_m = float(path_scale_m)
        self.failure_penalty = float(failure_penalty)
        settings = scenario.controller_settings()
        self._setpoint_n = settings["setpoint_n"]
        self._contact_n = settings["contact_threshold_n"]
        self._max_force_n = settings["max_force_n"]
        self._max_loss_s = settings["max_contact_loss_s"]
        self._perimeter_m = scenario.perimeter_m
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(4,), dtype=np.float64)
        self.action_space = spaces.Box(
            -self.max_step_m, self.max_step_m, shape=(2,), dtype=np.float64
        )
        self._rig: Optional[Rig] = None

    # -- episode ------------------------------------------------------------------------

    def reset(
        self, *, seed: Optional[int] = None, options: Optional[dict] = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        episode_seed = seed if seed is not None else int(self.np_random.integers(_SEED_LIMIT))
        if not 0 <= episode_seed <= _SEED_LIMIT:
            raise ValueError(f"seed must be within 0 … 2**63 − 1, not {episode_seed}")
        self.close()
        scenario = self.scenario.with_changes({"seed": episode_seed})
        self._rig = Rig(scenario, law="gymnasium")
        self._measurement = self._rig.read()
        self._start_t = self._measurement.tool_centre_t[:2].copy()
        self._contacted = False
        self._lost_since_s: Optional[float] = None
        self._progress_m = 0.0
        self._last_s: Optional[float] = None
        return self._observation(), self._info(self._rig.truth())

    def step(self, action) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self._rig is None:
            raise RuntimeError("call reset() before step()")
        displacement = self._displacement(action)
        rig = self._rig
        if rig.ended is not None:
            raise RuntimeError(f"the episode has ended ({rig.ended}); call reset()")
        rig.write(Command(displacement, self._phase()))
        try:
            self._measurement = rig.read()
        except RigError:
            # Only the time limit ends a run the environment's own phases did not end.
            if rig.ended is None:
                raise
            return self._observation(), 0.0, False, True, self._info(rig.truth())
        truth = rig.truth()
        self._follow(truth)
        force_n = self._force_n()
        error_n = self._setpoint_n - force_n
        reward = -((error_n / self._setpoint_n) ** 2) - (truth["wall_gap_m"] / self.path_scale_m) ** 2
        ending = self._ending(force_n)
        if ending is not None:
            phase, reason = ending
            rig.write(Command(np.zeros(3), phase, stop_reason=reason))
            if phase == "stopped":
                reward -= self.failure_penalty
        return self._observation(), float(reward), ending is not None, False, self._info(truth)

    def score(self):
        """The episode so far scored as ``run`` scores a run (a :class:`RunResult`)."""
        if self._rig is None:
            raise RuntimeError("call reset() before score()")
        return self._rig.score()

    def close(self) -> None:
        if self._rig is not None:
            self._rig.close()
            self._rig = None

    # -- pieces -------------------------------------------------------------------------

    def _displacement(self, action) -> np.ndarray:
        action = np.asarray(action, dtype=np.float64)
        if action.shape != (2,):
            raise ValueError(f"an action is 2 numbers (shape (2,)), got shape {action.shape}")
        if not np.all(np.isfinite(action)):
            raise ValueError(f"an action must be finite, got {action}")
        dx, dy = np.clip(action, -self.max_step_m, self.max_step_m)
        return np.array([dx, dy, 0.0])

    def _force_n(self) -> float:
        force = self._measurement.force_t
        return float(np.hypot(force[0], force[1]))

    def _phase(self) -> str:
        if self._force_n() >= self._contact_n:
            return "tracking"
        return "recovering" if self._contacted else "approach"

    def _follow(self, truth: dict) -> None:
        """Counts the contact, its loss, and the progress round the contour since the first
        contact (the change of the nearest wall point's arc length, wrapped)."""
        in_contact = self._force_n() >= self._contact_n
        if in_contact:
            self._contacted = True
            self._lost_since_s = None
        elif self._contacted and self._lost_since_s is None:
            self._lost_since_s = self._measurement.time_s
        if not self._contacted:
            return
        s = truth["wall_s_m"]
        if self._last_s is not None:
            half = self._perimeter_m / 2
            change = (s - self._last_s + half) % self._perimeter_m - half
            self._progress_m += change
        self._last_s = s

    def _ending(self, force_n: float) -> Optional[tuple[str, Optional[str]]]:
        if force_n > self._max_force_n:
            return "stopped", f"over-force above {self._max_force_n} N"
        if self._lost_since_s is not None:
            lost_s = self._measurement.time_s - self._lost_since_s
            if lost_s > self._max_loss_s:
                return "stopped", f"contact lost for longer than {self._max_loss_s} s"
        if abs(self._progress_m) >= self._perimeter_m:
            return "loop_closed", None
        return None

    def _observation(self) -> np.ndarray:
        m = self._measurement
        position = m.tool_centre_t[:2] - self._start_t
        force = m.force_t[:2]
        return np.array([position[0], position[1], force[0], force[1]], dtype=np.float64)

    def _info(self, truth: dict) -> dict[str, Any]:
        force_n = self._force_n()
        return {
            "time_s": self._measurement.time_s,
            "force_error_n": self._setpoint_n - force_n,
            "wall_gap_m": truth["wall_gap_m"],
            "progress_m": self._progress_m,
            "in_contact": force_n >= self._contact_n,
        }
