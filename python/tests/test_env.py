"""The Gymnasium environments: registered, Gymnasium's checker passes with no warning, seeds
reproduce episodes (with their domain randomisation), the reward's terms keep their bounds
and come when the page says, the residual mode with no correction is its base law, a policy
run by `run` meets what the environment gave it, and the environment pickles into a
spawned vector env. Gymnasium is a test requirement (scripts/install-test-tools installs it):
without it these tests fail loudly instead of skipping, as the Rust tests do when a tool is
missing."""

from __future__ import annotations

import pickle
import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import scorbot_sim
from scorbot_sim.env import DIRECT_ID, RESIDUAL_ID, ContourTrackingEnv, ResidualContourTrackingEnv
from scorbot_sim.pi_law import PiLaw
from scorbot_sim.policy_io import OBSERVATION_NAMES
from scorbot_sim.policy_law import PolicyLaw
from scorbot_sim.tracking import travel_tangent

from conftest import ROOT, run_cli

LEARNING_SWEEP = ROOT / "sweeps" / "fig08_learning.toml"

@pytest.mark.parametrize("env_id", [DIRECT_ID, RESIDUAL_ID])
def test_the_registered_ids_make_envs_that_gymnasiums_checker_passes_without_a_warning(env_id):
    env = gymnasium.make(env_id)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped, skip_render_check=True)
    assert env.unwrapped.scenario.name == "fig08_path"
    assert env.observation_space.shape == ((14,) if env_id == RESIDUAL_ID else (12,))
    assert env.observation_space.shape[0] <= len(OBSERVATION_NAMES)
    assert np.all(np.isfinite(env.observation_space.low)) and np.all(np.isfinite(env.observation_space.high))

def rollout(env, seed, steps=150, actions=None):
    observation, _ = env.reset(seed=seed)
    rng = np.random.default_rng(0)
    seen = [observation]
    for _ in range(steps):
        action = rng.uniform(-0.2, 0.2, 2) + [0.4, 0.0] if actions is None else actions(env)
        observation, reward, terminated, truncated, info = env.step(action)
        seen.append(np.append(observation, reward))
        if terminated or truncated:
            break
    return seen

def test_a_seed_reproduces_an_episode_exactly_and_another_seed_does_not(fig08):
    env = ContourTrackingEnv(fig08)
    first, again, other = rollout(env, 5), rollout(env, 5), rollout(env, 6)
    assert all(np.array_equal(a, b) for a, b in zip(first, again)) and len(first) == len(again)
    assert any(not np.array_equal(a, b) for a, b in zip(first, other)), "the sensor noise differs"

def test_domain_randomisation_draws_the_sweeps_variants_under_the_envs_seed(fig08):
    env = ContourTrackingEnv(fig08, randomize=LEARNING_SWEEP)
    drawn = []
    for seed in (3, 3, 4):
        env.reset(seed=seed)
        drawn.append({key: env.episode_scenario[key] for key in ("plant.friction", "workpiece.rotation_deg")})
    assert drawn[0] == drawn[1] and drawn[0] != drawn[2]
    # Each is a variant the sweep itself could plan: its [set] applied, its friction in range.
    assert env.episode_scenario["controller.friction_compensation"] == "estimated"
    assert all(0.0 <= d["plant.friction"] <= 0.5 and -2.0 <= d["workpiece.rotation_deg"] <= 2.0 for d in drawn)

def test_a_drawn_variant_is_the_one_sweep_plan_writes_for_that_index(tmp_path, cli, fig08):

    run_cli(cli, "sweep", "plan", str(LEARNING_SWEEP), "--out", str(tmp_path / "sweep"))
    for index in range(3):
        planned = scorbot_sim.Scenario.load(tmp_path / "sweep" / "scenarios" / f"{index}.toml")
        drawn = fig08.with_sweep_variant(LEARNING_SWEEP, index)
        assert drawn.keys() == planned.keys(), index

def test_a_bad_sweep_file_fails_when_the_env_is_made(tmp_path, fig08):
    bad = tmp_path / "bad.toml"
    bad.write_text(LEARNING_SWEEP.read_text().replace('key = "plant.friction"', 'key = "plant.nonsense"'))
    with pytest.raises(scorbot_sim.ScenarioError, match="bad.toml"):
        ContourTrackingEnv(fig08, randomize=bad)

@pytest.mark.parametrize("name", ["fig08_path", "fig08_friction"])
def test_with_no_correction_the_residual_env_is_its_base_law_run_by_run(name):
    # Independent of the environment's code: `run` replays the episode's scenario with the
    # paper's law itself. On the wall with friction the path is rebuilt with the law's own
    # friction estimate, which the corrected command carries.
    env = ResidualContourTrackingEnv(scorbot_sim.Scenario.shipped(name), base="fuzzy")
    env.reset(seed=11)
    rewards, terminated, truncated = [], False, False
    while not (terminated or truncated):
        _, reward, terminated, truncated, _ = env.step(np.zeros(2))
        rewards.append(reward)
    assert terminated and not truncated
    episode = env.score().metrics
    alone = scorbot_sim.run(env.episode_scenario).metrics
    for figure in ("rms_error_n", "max_abs_error_n"):
        assert episode["force"][figure] == alone["force"][figure], figure
    assert episode["path"] == alone["path"] and episode["friction"] == alone["friction"]
    assert episode["sim_time_s"] == alone["sim_time_s"]
    # Every step's reward keeps the bounds of its terms: in contact from −1 to +0.1.
    assert -1.0 <= min(rewards[200:]) and max(rewards) <= 0.1
    # The paper's law in steady contact earns the progress term and loses less than that to
    # the force term (its |e| is a few hundredths of a newton, the tolerance 0.54 N).
    assert 0.0 < np.median(rewards[len(rewards) // 2 :]) <= 0.1

class LinearPolicy:
    """A fixed deterministic policy (no learning): the action a clipped linear function of
    the observation. It makes a run differ from the base law's in every period."""

    def __init__(self, size):
        self.weights = np.random.default_rng(1).uniform(-0.3, 0.3, (2, size))

    def predict(self, observation, deterministic=True):
        return np.clip(self.weights @ observation, -1, 1), None

def test_a_policy_run_by_run_meets_what_the_env_gave_it(fig08):
    env = ResidualContourTrackingEnv(fig08, base="pi")
    policy = LinearPolicy(env.observation_space.shape[0])
    observation, _ = env.reset(seed=2)
    terminated = truncated = False
    while not (terminated or truncated):
        action, _ = policy.predict(observation)
        observation, _, terminated, truncated, _ = env.step(action)
    by_env = env.score().metrics
    law = PolicyLaw(env.episode_scenario, policy, residual="pi")
    by_run = scorbot_sim.run(env.episode_scenario, law).metrics
    assert by_run["force"] == by_env["force"] and by_run["sim_time_s"] == by_env["sim_time_s"]
    assert by_env["force"]["rms_error_n"] != scorbot_sim.run(
        env.episode_scenario.with_changes({"controller.law": "pi"})
    ).metrics["force"]["rms_error_n"], "the policy corrected the law"

def test_the_loss_penalty_comes_on_the_step_the_contact_is_lost(fig08_ideal):
    env = ContourTrackingEnv(fig08_ideal)
    env.reset(seed=0)
    contact_steps, losses = 0, []
    terminated = truncated = False
    step = 0
    while not (terminated or truncated):
        # Toward the wall until in contact a while, then straight away from it.
        io = env.unwrapped._io
        action = [0.2, 0.0] if contact_steps < 20 else [-1.0, 0.0]
        was_in_contact = io.in_contact
        _, reward, terminated, truncated, info = env.step(action)
        contact_steps += info["in_contact"]
        if was_in_contact and not info["in_contact"]:
            losses.append((step, reward))
        step += 1
    assert len(losses) == 1, losses
    lost_at, reward = losses[0]
    assert reward <= -1.0 - 5.0, reward
    assert terminated and step > lost_at + 1, "the episode ends later, when the loss lasts too long"
    assert env.unwrapped._rig.ended.startswith("contact lost")

class EnvPi:
    """The Python PI law acting through the direct env: its displacement as the action (the
    step toward the wall and along it, over the env's step)."""

    def __init__(self, scenario):
        self.law = PiLaw(scenario)

    def act(self, env):
        io = env.unwrapped._io
        step = self.law.update(env.unwrapped.measurement).displacement_t[:2]
        tangent = travel_tangent(io.normal_t, io.direction)
        return np.array([step @ -io.normal_t, step @ tangent]) / io.step_m

def test_the_pi_law_steering_the_direct_env_closes_the_loop_with_the_force_held(fig08_ideal):
    env = ContourTrackingEnv(fig08_ideal)
    env.reset(seed=0)
    law = EnvPi(fig08_ideal)
    terminated = truncated = False
    info = {}
    while not (terminated or truncated):
        _, _, terminated, truncated, info = env.step(law.act(env))
    assert terminated and not truncated and env._rig.ended == "loop closed"
    assert info["progress_m"] >= 0.95 * fig08_ideal.perimeter_m
    result = env.score()
    assert result.completed and result.metrics["path"]["max_error_mm"] < 0.05
    assert result.metrics["force"]["rms_error_n"] < 0.1

def test_the_env_pickles_and_runs_in_a_spawned_vector_env(fig08):
    env = ResidualContourTrackingEnv(fig08, base="pi", randomize=LEARNING_SWEEP)
    copy = pickle.loads(pickle.dumps(env))
    assert rollout(copy, 4, steps=30, actions=lambda e: np.zeros(2))[-1].tolist() == rollout(
        env, 4, steps=30, actions=lambda e: np.zeros(2)
    )[-1].tolist()
    vector = gymnasium.vector.AsyncVectorEnv(
        [lambda: ResidualContourTrackingEnv(fig08, base="pi")] * 2, context="spawn"
    )
    try:
        observations, _ = vector.reset(seed=0)
        assert observations.shape == (2, 14)
        observations, rewards, *_ = vector.step(np.zeros((2, 2)))
        assert np.all(np.isfinite(rewards))
    finally:
        vector.close()

def test_bad_actions_and_settings_raise(fig08_ideal):
    env = ContourTrackingEnv(fig08_ideal)
    with pytest.raises(RuntimeError, match="reset"):
        env.step([0.0, 0.0])
    env.reset(seed=1)
    with pytest.raises(ValueError, match="finite"):
        env.step([np.nan, 0.0])
    with pytest.raises(ValueError, match=r"shape \(2,\)"):
        env.step([0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="max_step_m"):
        ContourTrackingEnv(fig08_ideal, max_step_m=-1.0)
    with pytest.raises(ValueError, match="residual must be one of"):
        ContourTrackingEnv(fig08_ideal, residual="admittance")
    with pytest.raises(ValueError, match="loss_penalty"):
        ContourTrackingEnv(fig08_ideal, loss_penalty=float("nan"))
