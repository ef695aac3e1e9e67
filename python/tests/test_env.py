"""The Gymnasium environment: it passes Gymnasium's own checker, seeds reproduce episodes,
and a law driven through it tracks the contour to the end of the loop. Gymnasium is a test
requirement (scripts/install-test-tools installs it): without it these tests fail loudly
instead of skipping, as the Rust tests do when a tool is missing."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from scorbot_sim.env import ContourTrackingEnv
from scorbot_sim.pi_law import PiLaw


def test_gymnasiums_checker_passes(fig08_ideal):
    check_env(ContourTrackingEnv(fig08_ideal), skip_render_check=True)


def rollout(env, seed, steps=150):
    observation, _ = env.reset(seed=seed)
    rng = np.random.default_rng(0)
    seen = [observation]
    for _ in range(steps):
        action = rng.uniform(-1e-4, 1e-4, 2) + [0.0, -2e-4]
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


class EnvLaw:
    """The Python PI law acting through the environment: the action is the displacement it
    commands (its in-plane part), the observation's force its reading."""

    def __init__(self, scenario):
        self.law = PiLaw(scenario)
        # The environment decides when the loop is closed, by the ground truth.
        self.law._closed = lambda position: False

    def act(self, env):
        m = env.unwrapped._measurement
        return self.law.update(m).displacement_t[:2]


def test_the_pi_law_through_the_env_closes_the_loop_with_the_force_held(fig08_ideal):
    env = ContourTrackingEnv(fig08_ideal)
    env.reset(seed=0)
    law = EnvLaw(fig08_ideal)
    rewards, terminated, truncated, info = [], False, False, {}
    while not (terminated or truncated):
        _, reward, terminated, truncated, info = env.step(law.act(env))
        rewards.append(reward)
    assert terminated and not truncated
    assert info["progress_m"] >= fig08_ideal.perimeter_m
    assert abs(info["force_error_n"]) < 0.1
    result = env.score()
    assert result.completed and result.metrics["path"]["max_error_mm"] < 0.05
    # Once in steady contact the reward is near its best, 0.
    assert np.median(rewards[len(rewards) // 2 :]) > -1e-3


def test_bad_actions_raise(fig08_ideal):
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
