"""What a learned policy sees and does on the rig: observations from measurements alone, and
commands from actions, the same in the Gymnasium environment (:mod:`scorbot_sim.env`) and in
the controller that runs a trained policy (:mod:`scorbot_sim.policy_law`), so a policy meets
on ``run`` exactly the inputs it was trained on.

Nothing here reads the ground truth: a policy driven by it could drive a real arm. The frame
of an action is the wall's, as the task frame formalism puts it: n̂, the measured force's
direction (from the wall into the pocket) while in contact, the last such direction after a
loss, the scenario's search direction reversed before the first contact; t̂, the travel
tangent (n̂ turned by −90° counter-clockwise, +90° clockwise).

Observation (float32, every entry dimensionless; ``OBSERVATION_NAMES`` names them), each
within the bounds the physics and the rig give (``observation_bounds``; F_max the scenario's
``max_force_n``, whose safety stop ends the run, v_max the rig's top tool speed
``MAX_TOOL_SPEED_M_S``, 1 m/s):

- 0, 1 ``force_x``, ``force_y``: the measured in-plane force in T, / F_set; within
  ±F_max / F_set (clipped there).
- 2 ``force_error``: e / F_set = (F_set − |F|) / F_set; within [1 − F_max / F_set, 1].
- 3 ``in_contact``: 1 while |F| ≥ the contact threshold, else 0.
- 4 ``contacted``: 1 once the first contact was made, else 0.
- 5 ``travelled``: the measured tool-centre path in contact, / 100 mm; from 0 to
  v_max × the time limit.
- 6 ``setpoint``: F_set / 10 N; from 0 to F_max / 10 N.
- 7 ``direction``: +1 counter-clockwise, −1 clockwise.
- 8, 9 ``moved_n``, ``moved_t``: the tool centre's measured move over the last period toward
  the wall (−n̂) and along t̂, / ``max_step_m``; within ±v_max·T / ``max_step_m``.
- 10, 11 ``last_action_n``, ``last_action_t``: the previous action, in [−1, 1].
- 12, 13 ``base_n``, ``base_t`` (residual mode only): the base law's step toward the wall
  and along t̂, / ``max_step_m``; within ±v_max·T / ``max_step_m``.

Action (two numbers within [−1, 1]; outside is clipped): the step of the next period toward
the wall (−n̂) and along t̂. Direct mode: the whole step, each part times ``max_step_m``
(default 0.5 mm, 50 mm/s at 100 Hz). Residual mode: a correction on the base law's step,
each part times ``residual_bound_m`` (default 0.02 mm, 2 mm/s at 100 Hz), applied while the
base law tracks (in its other phases its command goes unchanged).

Phases and ends. Direct mode: ``approach`` before the first contact, ``tracking`` in contact,
``recovering`` after a loss; a safety stop when |F| exceeds the scenario's
``max_force_n`` or the contact stays lost beyond ``max_contact_loss_s``; ``loop_closed`` when
the tool comes back within 1 mm of where its first contact settled after going 10 mm from
it. Residual mode: the base law's phases and ends.
"""

from __future__ import annotations

import math
from typing import Optional

import numpy as np

from . import BuiltinController, Command, _core
from .tracking import LoopClosure, TrackingSettings, travel_tangent

#: The observation's entries, in order (the residual mode's two last).
OBSERVATION_NAMES = (
    "force_x",
    "force_y",
    "force_error",
    "in_contact",
    "contacted",
    "travelled",
    "setpoint",
    "direction",
    "moved_n",
    "moved_t",
    "last_action_n",
    "last_action_t",
    "base_n",
    "base_t",
)
#: The length that ``travelled`` counts in, m.
TRAVEL_SCALE_M = 0.1
#: The force that ``setpoint`` counts in, N.
SETPOINT_SCALE_N = 10.0
#: The base laws a residual corrects.
BASE_LAWS = ("pi", "fuzzy")


class PolicyIO(TrackingSettings):
    """Observations from measurements and commands from actions for one run (see the
    module). ``observe`` each measurement, then ``command`` the action for it; ``ending`` is
    the command that ends the run, once the measurement calls for one."""

    def __init__(
        self,
        scenario,
        *,
        residual: Optional[str] = None,
        max_step_m: float = 0.5e-3,
        residual_bound_m: float = 0.02e-3,
    ) -> None:
        scenario = _core._as_scenario(scenario)
        super().__init__(scenario)
        if residual is not None and residual not in BASE_LAWS:
            raise ValueError(f"residual must be one of {BASE_LAWS} or None, not {residual!r}")
        for name, value in (("max_step_m", max_step_m), ("residual_bound_m", residual_bound_m)):
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a finite number > 0, not {value}")
        self.residual = residual
        self.step_m = residual_bound_m if residual else max_step_m
        self.max_step_m = max_step_m
        self.base = (
            BuiltinController(scenario.with_changes({"controller.law": residual}))
            if residual
            else None
        )
        #: How the commands' wall normal is found under friction: the base law's way, or the
        #: force's direction (``"none"``).
        self.friction_compensation = self.base.friction_compensation if self.base else "none"
        self.normal_t = -self.search_t[:2] / np.linalg.norm(self.search_t[:2])
        self.size = 14 if residual else 12
        # Fixed for the run: computed once, not every period.
        self._low, self._high = self._bounds()
        self.contacted = False
        self.in_contact = False
        self.travelled_m = 0.0
        self.lost_since_s: Optional[float] = None
        self.closure = LoopClosure(self.setpoint_n)
        self.last_action = np.zeros(2)
        self.last_position: Optional[np.ndarray] = None
        self.moved = np.zeros(2)
        self.base_command: Optional[Command] = None
        self.ending: Optional[Command] = None
        self.force_t = np.zeros(2)
        self.force_n = 0.0
        self.time_s = 0.0

    # -- bounds -------------------------------------------------------------------------

    def observation_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """The observation's lower and upper bounds, as the physics and the rig give them:
        the force up to the safety stop's ``max_force_n`` (a reading beyond ends the run, so
        it is clipped there), the steps and the travel at the rig's top tool speed
        (``MAX_TOOL_SPEED_M_S``) over a period and over the time limit."""
        return self._low, self._high

    def _bounds(self) -> tuple[np.ndarray, np.ndarray]:
        force = self.max_force_n / self.setpoint_n
        step = _core.MAX_TOOL_SPEED_M_S * self.period_s / self.max_step_m
        travel = _core.MAX_TOOL_SPEED_M_S * self.max_duration_s / TRAVEL_SCALE_M
        setpoint = self.max_force_n / SETPOINT_SCALE_N
        low = [-force, -force, 1 - force, 0, 0, 0, 0, -1, -step, -step, -1, -1, -step, -step]
        high = [force, force, 1, 1, 1, travel, setpoint, 1, step, step, 1, 1, step, step]
        return (
            np.array(low[: self.size], dtype=np.float32),
            np.array(high[: self.size], dtype=np.float32),
        )

    # -- each period --------------------------------------------------------------------

    def observe(self, m) -> np.ndarray:
        """Takes in measurement ``m``: the contact, the loss, the path, the base law's step,
        the run's end if ``m`` calls for one; returns the observation."""
        force_t = np.asarray(m.force_t[:2], dtype=float)
        position = np.asarray(m.tool_centre_t[:2], dtype=float)
        self.force_t = force_t
        self.force_n = float(np.hypot(force_t[0], force_t[1]))
        was_in_contact = self.in_contact
        self.in_contact = self.force_n >= self.contact_n
        if self.last_position is not None:
            self.moved = position - self.last_position
            if self.in_contact and was_in_contact:
                self.travelled_m += float(np.linalg.norm(self.moved))
        self.last_position = position
        if self.in_contact:
            self.contacted = True
            self.lost_since_s = None
            self.normal_t = force_t / self.force_n
        elif self.contacted and self.lost_since_s is None:
            self.lost_since_s = m.time_s
        if self.base is not None:
            self.base_command = self.base.update(m)
        self.time_s = float(m.time_s)
        self.ending = self._ending(m, position)
        return self.observation()

    def command(self, action) -> Command:
        """The command for the period after the last measurement observed, from ``action``
        (two numbers; clipped to [−1, 1]); the ending command if the run ends there.
        Raises ``ValueError`` for an action that is not two finite numbers."""
        action = np.asarray(action, dtype=np.float64).reshape(-1)
        if action.shape != (2,):
            raise ValueError(f"an action is 2 numbers (shape (2,)), got shape {action.shape}")
        if not np.all(np.isfinite(action)):
            raise ValueError(f"an action must be finite, got {action}")
        action = np.clip(action, -1.0, 1.0)
        self.last_action = action
        if self.ending is not None:
            return self.ending
        tangent = travel_tangent(self.normal_t, self.direction)
        step = (-self.normal_t * action[0] + tangent * action[1]) * self.step_m
        if self.base_command is not None:
            if self.base_command.phase != "tracking":
                return self.base_command
            return self.base_command.corrected(np.append(step, 0.0))
        return Command(np.append(step, 0.0), self._phase(), wall_normal_t=self.normal_t)

    # -- pieces -------------------------------------------------------------------------

    def _phase(self) -> str:
        if self.in_contact:
            return "tracking"
        return "recovering" if self.contacted else "approach"

    def _ending(self, m, position: np.ndarray) -> Optional[Command]:
        if self.base_command is not None:
            if self.base_command.phase in ("loop_closed", "travel_done", "stopped"):
                return self.base_command
            return None
        if self.force_n > self.max_force_n:
            return self._end("stopped", f"over-force: {self.force_n:.3f} N")
        if self.lost_since_s is not None:
            lost_s = m.time_s - self.lost_since_s
            if lost_s > self.max_loss_s:
                return self._end("stopped", f"contact lost for {lost_s:.3f} s")
        if self.in_contact and self.closure.closed(position, self.setpoint_n - self.force_n):
            return self._end("loop_closed")
        return None

    def _end(self, phase: str, reason: Optional[str] = None) -> Command:
        return Command(np.zeros(3), phase, stop_reason=reason)

    def observation(self) -> np.ndarray:
        """The observation of the last measurement observed."""
        tangent = travel_tangent(self.normal_t, self.direction)
        force = self.force_t
        entries = [
            force[0] / self.setpoint_n,
            force[1] / self.setpoint_n,
            (self.setpoint_n - self.force_n) / self.setpoint_n,
            float(self.in_contact),
            float(self.contacted),
            self.travelled_m / TRAVEL_SCALE_M,
            self.setpoint_n / SETPOINT_SCALE_N,
            1.0 if self.direction == "ccw" else -1.0,
            float(self.moved @ -self.normal_t) / self.max_step_m,
            float(self.moved @ tangent) / self.max_step_m,
            self.last_action[0],
            self.last_action[1],
        ]
        if self.base_command is not None:
            base = np.asarray(self.base_command.displacement_t, dtype=float)[:2]
            entries += [
                float(base @ -self.normal_t) / self.max_step_m,
                float(base @ tangent) / self.max_step_m,
            ]
        return np.clip(np.array(entries, dtype=np.float32), self._low, self._high)
