"""The learned law's plumbing: python/examples/train.py trains a few hundred steps and saves a
policy that `PolicyLaw.load` reads and `run` and `run_sweep` drive like any law. Needs the
optional `rl` extra (Stable-Baselines3, torch): the core package and the test command do
not, so without it the training smoke test is skipped, saying so; the checks of a saved
policy's settings file run either way."""

from __future__ import annotations

import functools
import json
import subprocess
import sys

import pytest

import scorbot_sim
from conftest import ROOT
from scorbot_sim.policy_law import PolicyLaw

TRAIN = ROOT / "python" / "examples" / "train.py"


def test_a_policy_without_its_settings_or_with_bad_ones_is_refused_naming_the_file(tmp_path, fig08):
    model = tmp_path / "policy.zip"
    model.write_bytes(b"")
    with pytest.raises(FileNotFoundError, match=r"policy\.json: missing"):
        PolicyLaw.load(fig08, model)
    (tmp_path / "policy.json").write_text('{"algorithm": "DQN"}')
    with pytest.raises(ValueError, match=r"policy\.json: algorithm: 'DQN'"):
        PolicyLaw.load(fig08, model)
    (tmp_path / "policy.json").write_text('{"algorithm": "PPO", "environment": {"speed": 1}}')
    with pytest.raises(ValueError, match=r"policy\.json: environment: unknown key 'speed'"):
        PolicyLaw.load(fig08, model)
    (tmp_path / "policy.json").write_text("{")
    with pytest.raises(ValueError, match=r"policy\.json: line 1"):
        PolicyLaw.load(fig08, model)


def test_a_trained_policy_is_saved_loaded_and_run_as_a_law(tmp_path, cli, fig08):
    pytest.importorskip("stable_baselines3", reason='the rl extra: pip install "./python[rl]"')
    out = tmp_path / "train"
    done = subprocess.run(
        [sys.executable, str(TRAIN), "--out", str(out), "--timesteps", "300"],
        capture_output=True, text=True,
    )
    assert done.returncode == 0, done.stderr
    settings = json.loads((out / "policy.json").read_text())
    assert settings["algorithm"] == "PPO" and settings["environment"]["residual"] == "fuzzy"
    evaluation = json.loads((out / "evaluation.json").read_text())
    assert set(evaluation) == {"untrained", "trained"}
    scenario = fig08.with_changes({"controller.feed.max_speed_mm_s": 30.0})
    law = PolicyLaw.load(scenario, out / "policy.zip")
    result = scorbot_sim.run(scenario, law)
    assert result.completed
    # What train.py reported is what `run` gives the saved policy.
    trained = evaluation["trained"]["fig08_path"]
    assert result.metrics["force"]["rms_error_n"] == trained["force_rms_error_n"]
    assert result.metrics["controller"] == law.name

    from test_sweep import plan

    directory = plan(tmp_path, cli, count=2)
    factory = functools.partial(PolicyLaw.load, path=out / "policy.zip")
    status = scorbot_sim.run_sweep(directory, factory, workers=1)
    assert status["done"] == 2 and status["failed"] == []
    kept = json.loads((directory / "results" / "0.json").read_text())
    assert kept["controller"].startswith("python scorbot_sim.policy_law.PolicyLaw.load (sha256 ")


BASELINE = ROOT / "python" / "examples" / "baseline"


def test_the_shipped_baseline_gives_the_figures_the_docs_quote():
    pytest.importorskip("stable_baselines3", reason='the rl extra: pip install "./python[rl]"')
    sys.path.insert(0, str(TRAIN.parent))
    from train import training_scenarios

    evaluation = json.loads((BASELINE / "evaluation.json").read_text())
    for name, scenario in training_scenarios():
        result = scorbot_sim.run(scenario, PolicyLaw.load(scenario, BASELINE / "policy.zip"))
        quoted = evaluation["trained"][name]
        assert result.metrics["force"]["rms_error_n"] == quoted["force_rms_error_n"], name
        assert result.metrics["sim_time_s"] == quoted["sim_time_s"], name
