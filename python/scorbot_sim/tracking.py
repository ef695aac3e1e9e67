"""Pieces every contour-following law in Python shares: what it reads of its scenario, the
travel tangent, and the loop's closure as a law on a real arm can measure it (no ground
truth)."""

from __future__ import annotations

from typing import Optional

import numpy as np

from . import _core

#: How far the tool must get from its first settled contact before coming back closes the
#: loop, m.
ARM_DISTANCE_M = 0.010
#: How near it must come back, m.
CLOSE_DISTANCE_M = 0.001
#: The share of the set point within which the first contact counts as settled.
SETTLED_FRACTION = 0.05


class TrackingSettings:
    """What a contour-following law reads of its scenario (a :class:`Scenario`, or the path
    of a scenario file), SI: ``period_s``, ``setpoint_n``, ``contact_n`` (the contact
    threshold), ``max_force_n`` and ``max_loss_s`` (the safety stops), ``feed_m_s``,
    ``direction`` (``"ccw"``/``"cw"``), ``search_t`` (unit, T), ``believed_stiffness_n_per_m``
    and ``max_duration_s``."""

    def __init__(self, scenario) -> None:
        scenario = _core._as_scenario(scenario)
        settings = scenario.controller_settings()
        self.period_s: float = settings["period_s"]
        self.setpoint_n: float = settings["setpoint_n"]
        self.contact_n: float = settings["contact_threshold_n"]
        self.max_force_n: float = settings["max_force_n"]
        self.max_loss_s: float = settings["max_contact_loss_s"]
        self.feed_m_s: float = settings["feed_max_speed_m_s"]
        self.direction: str = settings["direction"]
        self.search_t = np.asarray(settings["search_direction_t"], dtype=float)
        self.believed_stiffness_n_per_m: float = settings["believed_stiffness_n_per_m"]
        self.max_duration_s: float = scenario.max_duration_s


def travel_tangent(normal: np.ndarray, direction: str) -> np.ndarray:
    """The travel tangent for a wall normal (unit, from the wall into the pocket): the
    normal turned by −90° for ``"ccw"``, +90° for ``"cw"``."""
    if direction == "ccw":
        return np.array([normal[1], -normal[0]])
    return np.array([-normal[1], normal[0]])


class LoopClosure:
    """The loop is closed when the tool, in contact, comes back within ``CLOSE_DISTANCE_M``
    of where its first contact settled (|e| under ``SETTLED_FRACTION`` of the set point),
    after going ``ARM_DISTANCE_M`` from it."""

    def __init__(self, setpoint_n: float) -> None:
        self.setpoint_n = setpoint_n
        self.reference_t: Optional[np.ndarray] = None
        self.armed = False

    def closed(self, position_t: np.ndarray, error_n: float) -> bool:
        """Whether a contact at ``position_t`` (m, T) with force error ``error_n`` (N)
        closes the loop."""
        if self.reference_t is None:
            if abs(error_n) < SETTLED_FRACTION * self.setpoint_n:
                self.reference_t = np.array(position_t, dtype=float)
            return False
        distance = float(np.linalg.norm(position_t - self.reference_t))
        self.armed |= distance > ARM_DISTANCE_M
        return self.armed and distance < CLOSE_DISTANCE_M
