"""A PI force law in Python: a complete contour-following controller for the rig.

The same law as ``examples/pi_controller.rs``, once per period T in the task plane: n̂ = F/|F|
is the wall normal (the force's direction, as the paper takes it), e = F_set − |F|, and the
tool moves by ``−n̂·v_n·T + t̂·v_feed·T`` with the normal velocity v_n = Kp·e + Ki·∫e toward
the wall (the integral frozen out of contact and clamped: the anti-windup) and t̂ the tangent
for the travel direction (n̂ turned by −90° counter-clockwise, +90° clockwise). Before contact
it moves along the search direction; after losing contact it stops feeding and presses back
toward the last wall; it stops on over-force or a contact lost too long; it finishes when it
is back where its contact first settled.

Gains from the contact stiffness k and the period T: Kp = 0.3/(k·T) (each period closes 30 %
of the force error), Ki = 0.03·Kp/T, the integral's share of v_n within ±5 mm/s.

    import scorbot_sim
    from scorbot_sim.pi_law import PiLaw
    scenario = scorbot_sim.Scenario.load("scenarios/fig08_path.toml")
    result = scorbot_sim.run(scenario, PiLaw(scenario), out="runs/pi_python")
"""

from __future__ import annotations

from typing import Optional

import numpy as np

from . import Command
from .tracking import LoopClosure, TrackingSettings, travel_tangent

#: The tool's approach speed before the first contact, m/s.
APPROACH_M_S = 0.005


class PiLaw(TrackingSettings):
    """PI force control with the paper's tangent-from-force tracking (see the module)."""

    name = "pi_python"

    def __init__(self, scenario) -> None:
        """``scenario``: a :class:`Scenario`, or the path of a scenario file."""
        super().__init__(scenario)
        k = self.believed_stiffness_n_per_m
        self.kp = 0.3 / (k * self.period_s)
        self.ki = self.kp * 0.03 / self.period_s
        self.integral_limit_n_s = 0.005 / self.ki
        self.integral_n_s = 0.0
        self.normal_t = np.zeros(2)
        self.lost_since_s: Optional[float] = None
        self.closure = LoopClosure(self.setpoint_n)
        self.done: Optional[Command] = None

    def _normal_velocity(self, error_n: float, in_contact: bool) -> float:
        if in_contact:
            self.integral_n_s = float(
                np.clip(
                    self.integral_n_s + error_n * self.period_s,
                    -self.integral_limit_n_s,
                    self.integral_limit_n_s,
                )
            )
        return self.kp * error_n + self.ki * self.integral_n_s

    def _end(self, phase: str, reason: Optional[str] = None) -> Command:
        self.done = Command(np.zeros(3), phase, stop_reason=reason)
        return self.done

    def update(self, m) -> Command:
        """The command for the next period from one measurement."""
        if self.done is not None:
            return self.done
        force_t = m.force_t[:2]
        force_n = float(np.hypot(force_t[0], force_t[1]))
        position = m.tool_centre_t[:2]
        if force_n > self.max_force_n:
            return self._end("stopped", f"over-force: {force_n:.3f} N")
        error_n = self.setpoint_n - force_n
        if force_n >= self.contact_n:
            self.normal_t = force_t / force_n
            self.lost_since_s = None
            phase = "tracking"
            if self.closure.closed(position, error_n):
                return self._end("loop_closed")
            v_n = self._normal_velocity(error_n, True)
            step = (-self.normal_t * v_n + travel_tangent(self.normal_t, self.direction) * self.feed_m_s)
        elif not self.normal_t.any():
            phase = "approach"
            step = self.search_t * APPROACH_M_S
        else:
            if self.lost_since_s is None:
                self.lost_since_s = m.time_s
            lost_s = m.time_s - self.lost_since_s
            if lost_s > self.max_loss_s:
                return self._end("stopped", f"contact lost for {lost_s:.3f} s")
            phase = "recovering"
            step = -self.normal_t * self._normal_velocity(error_n, False)
        displacement = np.array([step[0], step[1], 0.0]) * self.period_s
        return Command(displacement, phase, wall_normal_t=self.normal_t)
