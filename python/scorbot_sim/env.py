"""Gymnasium environments: follow the unknown contour with a held contact force.

Needs ``gymnasium`` 1.x (``pip install "scorbot-sim[gym]"``). Importing ``scorbot_sim`` with
gymnasium installed registers both::

    import gymnasium
    import scorbot_sim
    env = gymnasium.make("scorbot_sim/ContourTracking-v0")            # the policy steers
    env = gymnasium.make("scorbot_sim/ResidualContourTracking-v0")    # it corrects a law
    env = gymnasium.make("scorbot_sim/ContourTracking-v0", scenario="scenarios/fig08_friction.toml")

One step is one control period of the scenario (10 ms on the paper's rig), on the scenario's
plant through :class:`scorbot_sim.Rig`, so the same rules, trace and scoring hold as for
``scorbot-sim run`` (``env.unwrapped.score()`` judges the episode so far). The default
scenario is the paper's Fig. 8 part (``scenarios/fig08_path.toml``, compiled into the
package: :meth:`Scenario.shipped`).

Observations and actions: :mod:`scorbot_sim.policy_io` (the same code that runs a trained
policy as a controller, :mod:`scorbot_sim.policy_law`). Observations are normalised (forces
by the set point, steps by the action's step), with the set point, the contact state and the
distance travelled; actions are two numbers in [−1, 1], the step toward the wall and along
it (direct), or a correction of a classical law's step within a bound (residual: ``base``
``"fuzzy"``, the paper's law, or ``"pi"``).

Reward per step, each term bounded, the ground truth used for it only (never observed):

- **force**, in contact: −min(|e| / e_tol, 1), with e = F_set − F_n the error of the
  true normal contact force F_n (the true contact force along the true wall normal: neither
  the sensor's noise nor friction's share of the reading counts) and e_tol
  ``force_tolerance_n`` (default a tenth of the set point, 0.54 N on the paper's rig); in
  [−1, 0]. After a loss, until contact again: −1. Linear, not squared, so the small errors a
  good law leaves (0.03 N RMS) still weigh: a square would make them a thousandth of the
  progress term.
- **progress**, in contact: ``progress_weight`` (default 0.1) × clip(Δs / (v_feed·T), −1, 1),
  Δs the probe's true advance along the contour in the travel direction over the step (the
  nearest wall point's arc length, wrapped) and v_feed the scenario's feed speed; in
  [−0.1, 0.1].
- **approach**, before the first contact: ``approach_weight`` (default 0.1) × clip((g₀ − g) /
  max_step_m, −1, 1), g the probe surface's true gap to the wall; in [−0.1, 0.1].
- **penalties**, at the moment: ``loss_penalty`` (default 5) on the step a contact is lost;
  ``over_force_penalty`` (default 10) on the step the force passes the scenario's
  ``max_force_n`` (a safety stop, which ends the episode).

So a tracking step weighs from −1 to +0.1, mostly the force it holds, and an approach step
from −0.1 to +0.1: a whole fig08 loop at 10 mm/s (about 3 800 tracking steps) returns at most
about 380, the approach's 105 steps at most ±10.5. The progress term is small beside the
force's on purpose: it keeps a policy moving, and a law that trades force for speed gains
little by it.

Termination: the run's end as :mod:`scorbot_sim.policy_io` decides it (the loop closed, a
safety stop; in residual mode the base law's end). Truncation: the scenario's time limit.
``info`` holds ``time_s``, ``force_error_n``, ``wall_gap_m``, ``progress_m`` (the true
advance since the first contact) and ``in_contact``.

Seeds and domain randomisation: ``reset(seed=s)`` seeds the environment's generator; each
episode's scenario seed (its sensor noise) and, with ``randomize`` (a sweep file), the
sweep variant drawn on the scenario (:meth:`Scenario.with_sweep_variant`: the sweep's
``[set]`` and its perturbations, by the sweep's own rules) come from that generator, so the
same seed and actions give the same episode exactly.
"""

from __future__ import annotations

import os
from typing import Any, Optional

import gymnasium
import numpy as np
from gymnasium import spaces

from . import Rig, RigError, Scenario, _core
from ._registration import DIRECT_ID, RESIDUAL_ID
from .policy_io import PolicyIO

#: The largest seed a scenario holds (TOML integers are signed 64-bit).
_SEED_LIMIT = 2**63 - 1
#: How many sweep variants an episode draws from.
_VARIANT_LIMIT = 2**32


def default_scenario() -> Scenario:
    """The paper's Fig. 8 part: the shipped ``fig08_path`` (the rapier world, the chain arm)."""
    return Scenario.shipped("fig08_path")


class ContourTrackingEnv(gymnasium.Env):
    """Contour tracking under force control on a scenario's plant (see the module).

    ``residual``: ``None`` (the policy steers), or the base law it corrects (``"fuzzy"``,
    ``"pi"``). ``randomize``: a sweep file whose variants the episodes draw. The step sizes
    and reward weights as the module says.

    After ``reset``: ``episode_scenario``, the scenario the episode runs (its seed, its drawn
    variant); ``measurement``, the last :class:`Measurement` read.
    """

    metadata = {"render_modes": []}

    def __init__(
        self,
        scenario: Scenario | str | os.PathLike | None = None,
        *,
        residual: Optional[str] = None,
        randomize: str | os.PathLike | None = None,
        max_step_m: float = 0.5e-3,
        residual_bound_m: float = 0.02e-3,
        progress_weight: float = 0.1,
        approach_weight: float = 0.1,
        loss_penalty: float = 5.0,
        over_force_penalty: float = 10.0,
        force_tolerance_n: Optional[float] = None,
    ) -> None:
        self._arguments = dict(
            residual=residual,
            randomize=randomize,
            max_step_m=max_step_m,
            residual_bound_m=residual_bound_m,
            progress_weight=progress_weight,
            approach_weight=approach_weight,
            loss_penalty=loss_penalty,
            over_force_penalty=over_force_penalty,
            force_tolerance_n=force_tolerance_n,
        )
        for name in ("progress_weight", "approach_weight", "loss_penalty", "over_force_penalty"):
            value = self._arguments[name]
            if not (np.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be a finite number >= 0, not {value}")
        self.scenario = default_scenario() if scenario is None else _core._as_scenario(scenario)
        self.randomize = None if randomize is None else os.fspath(randomize)
        if self.randomize is not None:
            # Checked now, so a bad sweep file fails here, not at the first reset.
            self.scenario.with_sweep_variant(self.randomize, 0)
        if force_tolerance_n is not None and not (np.isfinite(force_tolerance_n) and force_tolerance_n > 0):
            raise ValueError(f"force_tolerance_n must be a finite number > 0, not {force_tolerance_n}")
        self._io = self._new_io(self.scenario)
        low, high = self._io.observation_bounds()
        self.observation_space = spaces.Box(low, high, dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self._rig: Optional[Rig] = None

    def _new_io(self, scenario: Scenario) -> PolicyIO:
        arguments = self._arguments
        return PolicyIO(
            scenario,
            residual=arguments["residual"],
            max_step_m=arguments["max_step_m"],
            residual_bound_m=arguments["residual_bound_m"],
        )

    # -- pickling: the configuration, not an episode --------------------------------------

    def __getstate__(self) -> dict[str, Any]:
        return {"scenario": self.scenario, **self._arguments}

    def __setstate__(self, state: dict[str, Any]) -> None:
        # The base class's own __init__: the state names the residual mode itself, whatever
        # the subclass's arguments call it.
        state = dict(state)
        ContourTrackingEnv.__init__(self, state.pop("scenario"), **state)

    # -- episode ------------------------------------------------------------------------

    def reset(
        self, *, seed: Optional[int] = None, options: Optional[dict] = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        self.close()
        scenario = self.scenario
        if self.randomize is not None:
            index = int(self.np_random.integers(_VARIANT_LIMIT))
            scenario = scenario.with_sweep_variant(self.randomize, index)
        scenario = scenario.with_changes({"seed": int(self.np_random.integers(_SEED_LIMIT))})
        self.episode_scenario = scenario
        self._io = self._new_io(scenario)
        tolerance_n = self._arguments["force_tolerance_n"]
        self._tolerance_n = 0.1 * self._io.setpoint_n if tolerance_n is None else tolerance_n
        law = f"residual {self._io.residual}" if self._io.residual else "policy"
        self._rig = Rig(scenario, law=law, friction_compensation=self._io.friction_compensation)
        self._perimeter_m = scenario.perimeter_m
        self.measurement = self._rig.read()
        observation = self._io.observe(self.measurement)
        truth = self._rig.truth()
        self._gap_m = max(truth["wall_gap_m"], 0.0)
        self._last_s: Optional[float] = None
        self._progress_m = 0.0
        return observation, self._info(truth)

    def step(self, action) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self._rig is None:
            raise RuntimeError("call reset() before step()")
        rig = self._rig
        if rig.ended is not None:
            raise RuntimeError(f"the episode has ended ({rig.ended}); call reset()")
        io = self._io
        was_contacted, was_in_contact = io.contacted, io.in_contact
        rig.write(io.command(action))
        try:
            measurement = rig.read()
        except RigError:
            # Only the time limit ends a run the environment's own phases did not end.
            if rig.ended is None:
                raise
            return io.observation(), 0.0, False, True, self._info(rig.truth())
        self.measurement = measurement
        observation = io.observe(measurement)
        truth = rig.truth()
        advance_m = self._advance(truth)
        reward = self._reward(truth, advance_m, was_contacted, was_in_contact)
        terminated = io.ending is not None
        if terminated:
            rig.write(io.ending)
            if io.force_n > io.max_force_n:
                reward -= self._arguments["over_force_penalty"]
        return observation, float(reward), terminated, False, self._info(truth)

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

    def _advance(self, truth: dict) -> float:
        """The probe's true advance along the contour in the travel direction over the step,
        m, from the first contact on (the nearest wall point's arc length, wrapped)."""
        if not self._io.contacted:
            return 0.0
        s = truth["wall_s_m"]
        advance = 0.0
        if self._last_s is not None:
            half = self._perimeter_m / 2
            advance = (s - self._last_s + half) % self._perimeter_m - half
            # The arc length runs counter-clockwise: a clockwise travel advances as it falls.
            if self._io.direction == "cw":
                advance = -advance
        self._last_s = s
        self._progress_m += advance
        return advance

    def _reward(
        self, truth: dict, advance_m: float, was_contacted: bool, was_in_contact: bool
    ) -> float:
        io, arguments = self._io, self._arguments
        gap_m = max(truth["wall_gap_m"], 0.0)
        reward = 0.0
        if io.in_contact:
            normal_n = abs(float(np.dot(truth["contact_force_t"][:2], truth["wall_normal_t"][:2])))
            reward -= min(abs(io.setpoint_n - normal_n) / self._tolerance_n, 1.0)
            nominal_m = io.feed_m_s * io.period_s
            reward += arguments["progress_weight"] * float(np.clip(advance_m / nominal_m, -1, 1))
        elif was_contacted:
            reward -= 1.0
            if was_in_contact:
                reward -= arguments["loss_penalty"]
        else:
            closing = (self._gap_m - gap_m) / arguments["max_step_m"]
            reward += arguments["approach_weight"] * float(np.clip(closing, -1, 1))
        self._gap_m = gap_m
        return reward

    def _info(self, truth: dict) -> dict[str, Any]:
        io = self._io
        return {
            "time_s": io.time_s,
            "force_error_n": io.setpoint_n - io.force_n,
            "wall_gap_m": truth["wall_gap_m"],
            "progress_m": self._progress_m,
            "in_contact": io.in_contact,
        }


class ResidualContourTrackingEnv(ContourTrackingEnv):
    """:class:`ContourTrackingEnv` in residual mode: the action corrects ``base``'s step
    (``"fuzzy"``, the paper's law, by default; or ``"pi"``) by up to ``residual_bound_m``
    each way per period."""

    def __init__(self, scenario=None, *, base: str = "fuzzy", **arguments) -> None:
        arguments.pop("residual", None)
        super().__init__(scenario, residual=base, **arguments)
