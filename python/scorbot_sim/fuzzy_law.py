"""The paper's self-tuning fuzzy compliant controller, written in Python with numpy.

"Application of the force control on the working path tracking" (the paper in
``shared/paper/force-control-path-tracking.md``): a probe on the wrist force sensor finds an
unknown wall, presses on it with a set force and travels along it until it is back where it
started. Each control period the normal step Δx toward the wall is tuned by fuzzy inference on
the force error e(k) (Fig. 2, Table 1, Eq. 8); the tangent is the measured force turned by 90°
(the paper ignores friction, so the force is normal to the wall).

This is an independent implementation of the Rust controller (``crates/control/``,
``TrackingController`` with ``FuzzyStepLaw``, described in ``docs/controller.md``), written to
give the same command, period for period, on the same measurements. Every floating-point
operation is done in the Rust code's order, so the two agree to the last bit, not just to a
tolerance: a force one rounding off a threshold would otherwise take another branch.

Units are SI inside (m, N, s); the scenario keys that configure it keep the scenario file's
units (mm, kgf, ms, Hz) and are converted here as the Rust scenario loader converts them.
Frames: T is the task frame (the workpiece plane is its xy plane, z up); the controller works
in T only. Signs: a wall normal points from the wall into the pocket, a normal step is positive
toward the wall, the force error e = F_set − F_n is positive when pressing too lightly.

Only the paper's frictionless normal (``controller.friction_compensation = "none"``) is
implemented; a scenario asking for another is refused.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from decimal import Decimal
from typing import Any

import numpy as np

#: Standard gravity, m/s²: 1 kgf = 9.80665 N (``crates/control/src/units.rs``).
STANDARD_GRAVITY = 9.80665

#: The paper's operating point, where its fuzzy sets were sized: 0.55 kgf, a 5 kN/m contact
#: (the sensor's compliance), 100 Hz.
PAPER_SETPOINT_N = 0.55 * STANDARD_GRAVITY
PAPER_STIFFNESS_N_PER_M = 5000.0
PAPER_RATE_HZ = 100.0

#: A force within this fraction of the set point (a part per billion) is at the set point:
#: e = 0 and no step. Below it the difference is the rounding of the frame change, not the
#: measurement (``SETPOINT_MATCH_FRACTION`` in ``crates/control/src/tracking.rs``).
SETPOINT_MATCH_FRACTION = 1e-9

#: Contact counts as settled, and the loop's reference is taken, once |e| is within this
#: fraction of the set point.
SETTLED_FRACTION = 0.05

#: The force error at which the feed target reaches zero at the paper's point, N (by default
#: scaled with the set point, like the error sets).
PAPER_SLOWDOWN_ERROR_N = 2.5

#: Default safety limit on the in-plane force, N: at least this, and at least twice the set
#: point (room for the spike of a sharp corner).
DEFAULT_MAX_FORCE_N = 20.0


# ---------------------------------------------------------------------------------------------
# Membership functions (Figs. 3 and 4)


#: One straight piece of a membership function: (x0, μ0, x1, μ1), x0 < x1.
Piece = tuple[float, float, float, float]


@dataclasses.dataclass(frozen=True)
class Trapezoid:
    """A trapezoidal membership function μ(x) on the real line.

    μ rises linearly from 0 at ``a`` to 1 at ``b``, is 1 up to ``c`` and falls to 0 at ``d``;
    it is 0 outside [a, d]. A triangle has b == c, a left shoulder a == b (μ(a) = 1), a right
    shoulder c == d. x is in the unit of the set's universe: N for the force-error sets, m per
    control period for the step sets.
    """

    a: float
    b: float
    c: float
    d: float

    def __post_init__(self) -> None:
        points = (self.a, self.b, self.c, self.d)
        if not all(math.isfinite(x) for x in points):
            raise ValueError(f"breakpoints {points} must be finite")
        if not self.a <= self.b <= self.c <= self.d or self.a == self.d:
            raise ValueError(f"breakpoints {points} must be sorted, with a < d")

    @classmethod
    def triangle(cls, a: float, peak: float, d: float) -> Trapezoid:
        """A triangle with feet ``a``, ``d`` and its peak at ``peak``."""
        return cls(a, peak, peak, d)

    @property
    def breakpoints(self) -> tuple[float, float, float, float]:
        """The four breakpoints (a, b, c, d)."""
        return (self.a, self.b, self.c, self.d)

    def membership(self, x: float) -> float:
        """μ(x) ∈ [0, 1]."""
        if x < self.a or x > self.d:
            return 0.0
        if x < self.b:
            return (x - self.a) / (self.b - self.a)
        if x <= self.c:
            return 1.0
        return (self.d - x) / (self.d - self.c)

    def pieces(self) -> list[Piece]:
        """The straight pieces of μ as (x0, μ0, x1, μ1) with x0 < x1: rise, top, fall."""
        candidates = [
            (self.a, 0.0, self.b, 1.0),
            (self.b, 1.0, self.c, 1.0),
            (self.c, 1.0, self.d, 0.0),
        ]
        return [piece for piece in candidates if piece[2] > piece[0]]

    def scaled(self, factor: float) -> Trapezoid:
        """The same set with every breakpoint times ``factor`` (> 0)."""
        return Trapezoid(self.a * factor, self.b * factor, self.c * factor, self.d * factor)


def _slope(piece: Piece) -> float:
    x0, mu0, x1, mu1 = piece
    return (mu1 - mu0) / (x1 - x0)


def _strictly_inside(piece: Piece, y: float) -> bool:
    return piece[0] < y < piece[2]


def _level_crossing(piece: Piece, level: float) -> float | None:
    """Where a sloped piece crosses the horizontal μ = ``level``, strictly inside it."""
    slope = _slope(piece)
    if slope == 0.0:
        return None
    y = piece[0] + (level - piece[1]) / slope
    return y if _strictly_inside(piece, y) else None


def _intersection(p: Piece, q: Piece) -> float | None:
    """Where pieces ``p`` and ``q`` of two sets cross, strictly inside both."""
    sp, sq = _slope(p), _slope(q)
    if sp == sq:
        return None
    # p.μ0 + sp·(y − p.x0) = q.μ0 + sq·(y − q.x0)
    y = (q[1] - p[1] + sp * p[0] - sq * q[0]) / (sp - sq)
    return y if _strictly_inside(p, y) and _strictly_inside(q, y) else None


# ---------------------------------------------------------------------------------------------
# The fuzzy step law (Table 1, Eq. 8)

#: Error terms NB, NM, ZO, PM, PB (index into the error sets) and step terms S, M, B.
ERROR_TERMS = ("NB", "NM", "ZO", "PM", "PB")
STEP_TERMS = ("S", "M", "B")

#: Table 1: NB→B, NM→M, ZO→S, PM→M, PB→B, as (error term, step term) indices.
RULES = ((0, 2), (1, 1), (2, 0), (3, 1), (4, 2))

#: The paper's sets at its operating point (the figures give their shapes, not their numbers:
#: these are the reconstruction ``docs/controller.md`` and ``docs/scenarios.md`` document).
#: Error universe ±F_set: with no contact e = F_set, the top of PB.
PAPER_ERROR_UNIVERSE_N = 5.3936575
PAPER_ERROR_SETS_N = (
    Trapezoid(-PAPER_ERROR_UNIVERSE_N, -PAPER_ERROR_UNIVERSE_N, -3.0, -1.5),  # NB
    Trapezoid.triangle(-3.0, -1.5, -0.2),  # NM
    Trapezoid.triangle(-0.3, 0.0, 0.3),  # ZO: three counts of the 0.01 kgf sensor
    Trapezoid.triangle(0.2, 1.5, 3.0),  # PM
    Trapezoid(1.5, 3.0, PAPER_ERROR_UNIVERSE_N, PAPER_ERROR_UNIVERSE_N),  # PB
)
#: Step sets, m per period: S's centroid 3.3 µm is the dither on the set point, B's 0.36 mm the
#: approach step (36 mm/s at 100 Hz); M is symmetric so the curve rises with |e|.
PAPER_STEP_SETS_M = (
    Trapezoid.triangle(0.0, 0.0, 10e-6),  # S
    Trapezoid.triangle(10e-6, 55e-6, 100e-6),  # M
    Trapezoid(100e-6, 400e-6, 500e-6, 500e-6),  # B
)


class FuzzyStepLaw:
    """The self-tuning step size: force error e(k) (N) → signed normal step Δx (m per period).

    "If e(k) is A_i, then Δx is B_i" (Table 1). Each rule fires at the membership of e in its
    error set (e clamped to the error universe first, so NB and PB saturate); min implication
    clips the rule's step set at that level; the clipped sets are combined by max; |Δx| is the
    aggregate's centre of gravity, Eq. 8. The aggregate is piecewise linear, so Eq. 8 is
    integrated exactly, piece by piece between every abscissa where its slope can change. The
    sign of Δx is the sign of e (positive: toward the wall); e = 0 gives no step.
    """

    def __init__(
        self,
        error_universe_n: float,
        error_sets_n: tuple[Trapezoid, ...],
        step_sets_m: tuple[Trapezoid, ...],
    ) -> None:
        """``error_sets_n``: NB, NM, ZO, PM, PB in N; ``step_sets_m``: S, M, B in m (≥ 0)."""
        if len(error_sets_n) != len(ERROR_TERMS) or len(step_sets_m) != len(STEP_TERMS):
            raise ValueError("a fuzzy step law needs five error sets and three step sets")
        if not error_universe_n > 0.0:
            raise ValueError(f"error universe {error_universe_n} N must be > 0")
        for term, step_set in zip(STEP_TERMS, step_sets_m):
            if step_set.a < 0.0:
                raise ValueError(f"step set {term} starts at {step_set.a} m, below 0")
        self.error_universe_n = error_universe_n
        self.error_sets_n = tuple(error_sets_n)
        self.step_sets_m = tuple(step_sets_m)

    def firing_levels(self, error_n: float) -> list[float]:
        """The level each step set S, M, B is clipped at: the max over the rules naming it."""
        edge = self.error_universe_n
        e = min(max(error_n, -edge), edge)
        levels = [0.0, 0.0, 0.0]
        for error_term, step_term in RULES:
            levels[step_term] = max(levels[step_term], self.error_sets_n[error_term].membership(e))
        return levels

    def magnitude_m(self, error_n: float) -> float:
        """|Δx| for ``error_n``, m: Eq. 8, the centre of gravity of the clipped, max-combined
        step sets (0 if none fires)."""
        levels = self.firing_levels(error_n)

        def aggregate(y: float) -> float:
            return max(min(level, s.membership(y)) for s, level in zip(self.step_sets_m, levels))

        area = moment = 0.0
        points = self._slope_changes(levels)
        for y0, y1 in zip(points, points[1:]):
            m0, m1 = aggregate(y0), aggregate(y1)
            width = y1 - y0
            area += 0.5 * width * (m0 + m1)
            moment += width / 6.0 * (m0 * (2.0 * y0 + y1) + m1 * (y0 + 2.0 * y1))
        return moment / area if area > 0.0 else 0.0

    def step_m(self, error_n: float) -> float:
        """The signed step sign(e)·|Δx|(e), m, positive toward the wall; 0 at e = 0."""
        if error_n == 0.0:
            return 0.0
        return math.copysign(self.magnitude_m(error_n), error_n)

    def _slope_changes(self, levels: list[float]) -> list[float]:
        """Every abscissa (m) where the aggregate of the firing sets may change slope, sorted:
        the sets' breakpoints, where a set's sides cross a clip level, and where two sets'
        sides cross. Between two consecutive ones the aggregate is linear."""
        active = [j for j, level in enumerate(levels) if level > 0.0]
        points: set[float] = set()
        for j in active:
            points.update(self.step_sets_m[j].breakpoints)
            for piece in self.step_sets_m[j].pieces():
                crossings = (_level_crossing(piece, levels[k]) for k in active)
                points.update(y for y in crossings if y is not None)
        for j, k in itertools.combinations(active, 2):
            for p in self.step_sets_m[j].pieces():
                for q in self.step_sets_m[k].pieces():
                    y = _intersection(p, q)
                    if y is not None:
                        points.add(y)
        return sorted(points)

    @classmethod
    def for_operating_point(
        cls, setpoint_n: float, stiffness_n_per_m: float, rate_hz: float
    ) -> FuzzyStepLaw:
        """The paper's sets carried to another set point, contact stiffness and rate.

        Error sets (and the universe) scale by s_F = F_set / 0.55 kgf; step sets by
        min(1, s_F · 5 kN/m / k) · min(1, 100 Hz / rate), so the loop gain k·Δ(e)/|e| never
        exceeds the paper's and no speed its 36 mm/s (``operating_point.rs``). At the paper's
        point both factors are exactly 1.
        """
        error_scale = setpoint_n / PAPER_SETPOINT_N
        depth_scale = error_scale * (PAPER_STIFFNESS_N_PER_M / stiffness_n_per_m)
        step_scale = min(depth_scale, 1.0) * min(PAPER_RATE_HZ / rate_hz, 1.0)
        return cls(
            PAPER_ERROR_UNIVERSE_N * error_scale,
            tuple(s.scaled(error_scale) for s in PAPER_ERROR_SETS_N),
            tuple(s.scaled(step_scale) for s in PAPER_STEP_SETS_M),
        )

    @classmethod
    def from_params(cls, params: dict[str, Any], setpoint_n: float) -> FuzzyStepLaw:
        """The sets a scenario sets: its ``[controller.fuzzy]`` table as written (errors in N,
        steps in mm per period), or without one the paper's carried to its operating point
        (the stiffness the controller believes: ``plant.calibrated_stiffness_n_per_mm``, by
        default the true ``plant.stiffness_n_per_mm``)."""
        if any(key.startswith("controller.fuzzy.") for key in params):

            def table(name: str, factor: float) -> Trapezoid:
                return Trapezoid(*(float(x) * factor for x in params[f"controller.fuzzy.{name}"]))

            return cls(
                float(params["controller.fuzzy.error_universe_n"]),
                tuple(table(f"{t.lower()}_n", 1.0) for t in ERROR_TERMS),
                tuple(table(f"{t.lower()}_mm", 1e-3) for t in STEP_TERMS),
            )
        stiffness_n_per_mm = params.get(
            "plant.calibrated_stiffness_n_per_mm", params["plant.stiffness_n_per_mm"]
        )
        rate_hz = float(params["controller.rate_hz"])
        return cls.for_operating_point(setpoint_n, float(stiffness_n_per_mm) * 1e3, rate_hz)


# ---------------------------------------------------------------------------------------------
# The adaptive feed


def first_order(value: float, target: float, period_s: float, tau_s: float) -> float:
    """One period of a first-order lag of time constant ``tau_s`` from ``value`` toward
    ``target`` (backward Euler, value + T/(τ + T)·(target − value); τ = 0 jumps to it)."""
    return value + period_s / (tau_s + period_s) * (target - value)


class AdaptiveFeed:
    """The speed along the wall, m/s: target v* = v_max·max(0, 1 − |e|/e_slow), followed
    through a first-order lag, so the tool slows where the force is disturbed (corners) and
    runs at full feed on a steady contact."""

    def __init__(self, max_speed_m_s: float, slowdown_error_n: float, smoothing_s: float):
        self.max_speed_m_s = max_speed_m_s
        self.slowdown_error_n = slowdown_error_n
        self.smoothing_s = smoothing_s
        self.speed_m_s = 0.0

    def update(self, error_n: float, period_s: float) -> float:
        """Advances one period toward the target for ``error_n`` (N); the new speed, m/s."""
        target = self.max_speed_m_s * max(1.0 - abs(error_n) / self.slowdown_error_n, 0.0)
        self.speed_m_s = first_order(self.speed_m_s, target, period_s, self.smoothing_s)
        return self.speed_m_s

    def halt(self) -> None:
        """Stops the feed at once (approach, contact lost, end of run)."""
        self.speed_m_s = 0.0


# ---------------------------------------------------------------------------------------------
# The tracking law around it


@dataclasses.dataclass(frozen=True)
class TrackingConfig:
    """Every parameter of the tracking law, SI units, task frame T."""

    setpoint_n: float  #: contact force set point F_set, N
    period_s: float  #: control period, s
    clockwise: bool  #: travel direction round the pocket, seen from +z
    search_t: tuple[float, float]  #: unit direction the approach searches along
    contact_threshold_n: float  #: in-plane force at which contact is declared, N
    contact_lost_n: float  #: in-plane force below which tracking loses contact, N
    max_force_n: float  #: safety stop above this in-plane force, N
    max_approach_distance_m: float  #: safety stop: no wall this far from the start, m
    max_contact_loss_s: float  #: safety stop: contact lost this long, s
    max_excursion_m: float  #: safety stop: tool reported this far from its start, m
    approach_smoothing_s: float  #: time constant of the approach speed's ramp, s
    max_feed_m_s: float  #: full feed along the wall, m/s
    slowdown_error_n: float  #: |e| at which the feed target reaches 0, N
    feed_smoothing_s: float  #: time constant of the feed's lag, s
    arm_distance_m: float  #: must first get this far from the loop's reference, m
    close_distance_m: float  #: then closes once back within this distance and past it, m
    min_travel_m: float  #: path length in contact needed before a return counts, m
    max_travel_m: float | None  #: finish after this path length (open runs), m

    @classmethod
    def from_params(cls, params: dict[str, Any]) -> TrackingConfig:
        """The configuration a resolved scenario sets (keys in its units; the keys whose
        default depends on others, ``controller.max_force_n``, ``controller.feed.
        slowdown_error_n`` and ``controller.loop_closure.max_travel_mm``, may be absent)."""

        def number(key: str) -> float:
            return float(params[f"controller.{key}"])

        friction = params["controller.friction_compensation"]
        if friction != "none":
            raise ValueError(
                f"controller.friction_compensation = {friction!r}: this law implements only "
                'the paper\'s frictionless normal, "none"'
            )
        direction = params["controller.direction"]
        if direction not in ("counter_clockwise", "clockwise"):
            raise ValueError(f"controller.direction = {direction!r}")
        setpoint_n = number("setpoint_kgf") * STANDARD_GRAVITY
        sx, sy = (float(v) for v in params["controller.search_direction"])
        search_norm = _norm(sx, sy)
        max_force_n = params.get(
            "controller.max_force_n", max(DEFAULT_MAX_FORCE_N, 2.0 * setpoint_n)
        )
        slowdown_error_n = params.get(
            "controller.feed.slowdown_error_n",
            PAPER_SLOWDOWN_ERROR_N * setpoint_n / PAPER_SETPOINT_N,
        )
        max_travel_mm = params.get("controller.loop_closure.max_travel_mm")
        return cls(
            setpoint_n=setpoint_n,
            period_s=1.0 / number("rate_hz"),
            clockwise=direction == "clockwise",
            search_t=(sx / search_norm, sy / search_norm),
            contact_threshold_n=number("contact_threshold_n"),
            contact_lost_n=number("contact_lost_n"),
            max_force_n=float(max_force_n),
            max_approach_distance_m=number("max_approach_distance_mm") * 1e-3,
            max_contact_loss_s=number("max_contact_loss_s"),
            max_excursion_m=number("max_excursion_mm") * 1e-3,
            approach_smoothing_s=number("approach_smoothing_ms") * 1e-3,
            max_feed_m_s=number("feed.max_speed_mm_s") * 1e-3,
            slowdown_error_n=float(slowdown_error_n),
            feed_smoothing_s=number("feed.smoothing_ms") * 1e-3,
            arm_distance_m=number("loop_closure.arm_distance_mm") * 1e-3,
            close_distance_m=number("loop_closure.close_distance_mm") * 1e-3,
            min_travel_m=number("loop_closure.min_travel_mm") * 1e-3,
            max_travel_m=None if max_travel_mm is None else float(max_travel_mm) * 1e-3,
        )


@dataclasses.dataclass(frozen=True)
class Step:
    """What one update decided: the command, and for the trace what the law saw and did."""

    displacement_t: np.ndarray  #: (3,) tool-centre displacement over the next period, m, T; z = 0
    phase: str  #: approach, tracking, recovering, loop_closed, travel_done or stopped
    stop_reason: str | None  #: why the law stopped the arm (phase "stopped"), else None
    wall_normal_t: np.ndarray  #: (2,) unit wall normal, wall → pocket, T; zeros before contact
    normal_force_n: float  #: the controlled force F·n̂ (here the in-plane |F|), N
    error_n: float  #: e = F_set − F_n, N; exactly 0 within a part per billion of F_set
    normal_step_m: float  #: signed normal step of the period, m, positive toward the wall
    feed_m_s: float  #: speed along the wall this period, m/s
    travelled_m: float  #: path length travelled in contact so far, m


#: Phases after which every command is zero.
TERMINAL_PHASES = ("loop_closed", "travel_done", "stopped")


def _norm(x: float, y: float) -> float:
    """|(x, y)|, as nalgebra computes it (sqrt(x·x + y·y)), so both sides round alike."""
    return math.sqrt(x * x + y * y)


def _rust_float(x: float) -> str:
    """``x`` as Rust's ``Display`` writes an f64: shortest round-trip digits, no exponent."""
    text = format(Decimal(repr(x)), "f")
    return text.removesuffix(".0")


def _is_finite(m: Any) -> bool:
    """Whether every number in the measurement is finite."""
    arrays = (m.tool_centre_t, m.force_t, m.force_s, m.torque_s, m.pose_t_s)
    return math.isfinite(m.time_s) and all(np.isfinite(a).all() for a in arrays)


class FuzzyLaw:
    """The paper's compliant contour-tracking controller with its self-tuning fuzzy step.

    Each period it reads the tool-centre position and the force in the task frame T. The wall
    normal n̂ is the in-plane force's direction; e = F_set − |F|; the command is the
    displacement ``−n̂·Δx(e) + t̂·v·T`` over the period T, with Δx from :class:`FuzzyStepLaw`,
    t̂ = n̂ turned −90° (counter-clockwise travel) or +90° (clockwise) and v the
    :class:`AdaptiveFeed`. Phases:

    - **approach**: along the search direction at the speed Δx(e)/T (the B step with no
      contact), reached through a first-order ramp so the tool's inertia never reads as a
      contact, until |F| reaches the contact threshold;
    - **tracking**: pressing and feeding, until |F| falls below the contact-lost force;
    - **recovering**: back along −n̂ toward the last wall by Δx(e), feed stopped, until the
      threshold is reached again;
    - **loop_closed**: back within the closing distance of where contact first settled
      (|e| ≤ 5 % of F_set), past it along the wall, after having been the arming distance away;
      **travel_done**: the set path length travelled;
    - **stopped**: a latched safety stop (force over the limit, a NaN or infinite reading, time
      not increasing, the tool reported implausibly far from its start, no wall within the
      approach distance, contact lost too long).

    In the last three every command is zero.
    """

    name = "fuzzy_numpy"

    def __init__(self, params: dict[str, Any]) -> None:
        """``params``: the resolved scenario as dotted keys in its own units (see
        :func:`params_from_toml`)."""
        self.config = TrackingConfig.from_params(params)
        self.law = FuzzyStepLaw.from_params(params, self.config.setpoint_n)
        self.period_s = self.config.period_s  #: control period, s
        self.setpoint_n = self.config.setpoint_n  #: contact force set point, N
        self._feed = AdaptiveFeed(
            self.config.max_feed_m_s, self.config.slowdown_error_n, self.config.feed_smoothing_s
        )
        self._phase = "approach"
        self._stop_reason: str | None = None
        self._recovering_since_s = 0.0
        self._start_t: tuple[float, float] | None = None
        self._last_position_t: tuple[float, float] | None = None
        self._last_time_s: float | None = None
        self._normal_t = (0.0, 0.0)
        self._approach_speed_m_s = 0.0
        self._travelled_m = 0.0
        #: Where contact first settled and the travel tangent there: the loop's reference.
        self._reference: tuple[tuple[float, float], tuple[float, float]] | None = None
        self._armed = False

    def update(self, m: Any) -> Step:
        """The command for the next period from measurement ``m`` (see the module's frames)."""
        time_s = float(m.time_s)
        if self._phase in TERMINAL_PHASES:
            return self._hold(0.0)
        if not _is_finite(m):
            return self._stop("non-finite value in the reading", 0.0)
        if self._last_time_s is not None and time_s <= self._last_time_s:
            return self._stop(f"time stamp {_rust_float(time_s)} s did not increase", 0.0)
        self._last_time_s = time_s

        position = (float(m.tool_centre_t[0]), float(m.tool_centre_t[1]))
        if self._start_t is None:
            self._start_t = position
        excursion_m = _norm(position[0] - self._start_t[0], position[1] - self._start_t[1])
        if excursion_m > self.config.max_excursion_m:
            return self._stop(f"tool reported {excursion_m * 1e3:.1f} mm from its start", 0.0)
        force = (float(m.force_t[0]), float(m.force_t[1]))
        force_n = _norm(*force)
        if force_n > self.config.max_force_n:
            return self._stop(f"over-force: {force_n:.3f} N", force_n)
        self._travel_to(position)

        if self._in_contact(force_n):
            self._touch(position, force, force_n)
            if self._phase in TERMINAL_PHASES:
                return self._hold(force_n)
        else:
            reason = self._miss(time_s, excursion_m)
            if reason is not None:
                return self._stop(reason, force_n)
        return self._command(force_n)

    def _travel_to(self, position: tuple[float, float]) -> None:
        """Adds the motion since the last reading to the path length while in contact (or
        recovering it), m."""
        last = self._last_position_t
        if last is not None and self._phase in ("tracking", "recovering"):
            self._travelled_m += _norm(position[0] - last[0], position[1] - last[1])
        self._last_position_t = position

    def _in_contact(self, force_n: float) -> bool:
        """Contact with hysteresis: declared at the threshold, lost below the lower force."""
        if self._phase == "tracking":
            return force_n >= self.config.contact_lost_n
        return force_n >= self.config.contact_threshold_n

    def _touch(
        self, position: tuple[float, float], force: tuple[float, float], force_n: float
    ) -> None:
        """In contact: the wall normal is the force's direction (the paper ignores friction);
        takes the loop's reference where contact first settles; finishes the run when due."""
        self._normal_t = (force[0] / force_n, force[1] / force_n)
        self._phase = "tracking"
        if self._reference is None and (
            abs(self._force_error_n(force_n)) <= SETTLED_FRACTION * self.config.setpoint_n
        ):
            self._reference = (position, self._tangent())
        finish = self._finish(position)
        if finish is not None:
            self._phase = finish

    def _finish(self, position: tuple[float, float]) -> str | None:
        """``travel_done`` once the set path length is travelled; ``loop_closed`` once back
        within the closing distance of the reference and past it along its tangent, after
        having been the arming distance away; otherwise None."""
        config = self.config
        if config.max_travel_m is not None and self._travelled_m >= config.max_travel_m:
            return "travel_done"
        if self._reference is None:
            return None
        (rx, ry), (tx, ty) = self._reference
        ox, oy = position[0] - rx, position[1] - ry
        distance_m = _norm(ox, oy)
        if distance_m > config.arm_distance_m:
            self._armed = True
        closed = (
            self._armed
            and self._travelled_m >= config.min_travel_m
            and distance_m <= config.close_distance_m
            and ox * tx + oy * ty >= 0.0
        )
        return "loop_closed" if closed else None

    def _miss(self, time_s: float, excursion_m: float) -> str | None:
        """No contact: the approach goes on (or stops when no wall is within reach), tracking
        turns to recovering, recovering stops once contact has been lost too long. Returns
        the stop reason, if any."""
        config = self.config
        if self._phase == "approach":
            if excursion_m > config.max_approach_distance_m:
                return f"no wall found within {excursion_m * 1e3:.1f} mm"
        elif self._phase == "recovering":
            lost_s = time_s - self._recovering_since_s
            if lost_s > config.max_contact_loss_s:
                return f"contact lost for {lost_s:.3f} s"
        else:
            self._phase = "recovering"
            self._recovering_since_s = time_s
        return None

    def _command(self, force_n: float) -> Step:
        """The displacement for the next period in the current (live) phase."""
        error_n = self._force_error_n(force_n)
        step_m = self.law.step_m(error_n)
        period = self.period_s
        nx, ny = self._normal_t
        if self._phase == "tracking":
            feed = self._feed.update(error_n, period)
            tx, ty = self._tangent()
            displacement = (-nx * step_m + tx * feed * period, -ny * step_m + ty * feed * period)
            return self._step(displacement, force_n, error_n, step_m, feed)
        self._feed.halt()
        if self._phase == "recovering":
            return self._step((-nx * step_m, -ny * step_m), force_n, error_n, step_m, 0.0)
        self._approach_speed_m_s = first_order(
            self._approach_speed_m_s, step_m / period, period, self.config.approach_smoothing_s
        )
        approach_m = self._approach_speed_m_s * period
        sx, sy = self.config.search_t
        return self._step((sx * approach_m, sy * approach_m), force_n, error_n, approach_m, 0.0)

    def _tangent(self) -> tuple[float, float]:
        """The travel tangent: n̂ turned −90° counter-clockwise, +90° clockwise."""
        nx, ny = self._normal_t
        return (-ny, nx) if self.config.clockwise else (ny, -nx)

    def _force_error_n(self, normal_force_n: float) -> float:
        """e = F_set − F_n, N; 0 when F_n is within a part per billion of the set point."""
        error_n = self.setpoint_n - normal_force_n
        if abs(error_n) <= SETPOINT_MATCH_FRACTION * self.setpoint_n:
            return 0.0
        return error_n

    def _step(self, displacement, force_n, error_n, normal_step_m, feed_m_s) -> Step:
        """The step of this period: ``displacement`` (x, y) in m, T; the rest as in Step."""
        return Step(
            displacement_t=np.array([displacement[0], displacement[1], 0.0]),
            phase=self._phase,
            stop_reason=self._stop_reason,
            wall_normal_t=np.array(self._normal_t),
            normal_force_n=force_n,
            error_n=error_n,
            normal_step_m=normal_step_m,
            feed_m_s=feed_m_s,
            travelled_m=self._travelled_m,
        )

    def _stop(self, reason: str, force_n: float) -> Step:
        """Latches a safety stop for ``reason`` and holds."""
        self._phase = "stopped"
        self._stop_reason = reason
        return self._hold(force_n)

    def _hold(self, force_n: float) -> Step:
        """A zero command in the current (terminal) phase."""
        self._feed.halt()
        error_n = self._force_error_n(force_n) if math.isfinite(force_n) else 0.0
        return self._step((0.0, 0.0), force_n, error_n, 0.0, 0.0)


# ---------------------------------------------------------------------------------------------
# Scenario files


def params_from_toml(path) -> dict[str, Any]:
    """A scenario file as dotted keys in its own units, the way ``FuzzyLaw`` takes it.

    Tables are walked into (``controller.feed.max_speed_mm_s``), arrays of tables indexed
    (``workpiece.segments[0].line_mm``), other arrays kept whole as lists
    (``controller.search_direction``). Give it a *resolved* scenario (one that
    ``scorbot-sim sweep plan`` writes, every key filled in) to get every key; a hand-written
    file gives only the keys it writes.
    """
    import tomllib  # Python 3.11+; the law itself runs on the package's 3.9

    with open(path, "rb") as f:
        doc = tomllib.load(f)
    params: dict[str, Any] = {}
    _flatten_into(doc, "", params)
    return params


def _flatten_into(value: Any, key: str, out: dict[str, Any]) -> None:
    if isinstance(value, dict):
        for name, child in value.items():
            _flatten_into(child, f"{key}.{name}" if key else name, out)
    elif isinstance(value, list) and value and all(isinstance(v, dict) for v in value):
        for i, item in enumerate(value):
            _flatten_into(item, f"{key}[{i}]", out)
    else:
        out[key] = value
