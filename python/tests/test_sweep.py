"""A planned sweep run with a Python controller on every core: results that the CLI's
`sweep status` and `sweep report` read as their own, resumable, with a failing controller
counted as a variant that could not run."""

from __future__ import annotations

import json
import subprocess

import pytest

import scorbot_sim
from conftest import ROOT, PressesCtrlC, run_cli
from scorbot_sim.pi_law import PiLaw

SWEEP = """
name = "py_sweep"
base = "{base}"
count = {count}
seed = 11

[[perturbation]]
key = "plant.friction"
set = {{ uniform = [0.0, 0.2] }}

[[perturbation]]
key = "tool.calibrated_radius_mm"
relative_to = "tool.radius_mm"
offset = {{ uniform = [-0.01, 0.01] }}
"""


def plan(tmp_path, cli, count, base="ideal"):
    scenario = scorbot_sim.Scenario.load(ROOT / "scenarios" / "fig08_path.toml")
    base_file = tmp_path / "base.toml"
    text = scenario.with_changes({"plant.kind": base, "run.max_duration_s": 60.0}).to_toml()
    base_file.write_text(text)
    sweep_file = tmp_path / "sweep.toml"
    sweep_file.write_text(SWEEP.format(base=base_file, count=count))
    run_cli(cli, "sweep", "plan", str(sweep_file), "--out", str(tmp_path / "sweep"))
    return tmp_path / "sweep"


class Failing:
    """Raises on its first update, in variant 1 only."""

    def __init__(self, scenario):
        self.law = PiLaw(scenario)
        self.fails = scenario.name.endswith("_1")
        self.name = self.law.name

    def update(self, m):
        if self.fails:
            raise RuntimeError("variant 1's law broke")
        return self.law.update(m)


def test_a_python_sweep_is_one_the_cli_reads_as_its_own(tmp_path, cli):
    directory = plan(tmp_path, cli, count=4)
    status = scorbot_sim.run_sweep(directory, Failing, workers=2)
    assert status == {"count": 4, "done": 3, "passed": 3, "failed": [1], "missing": []}
    cli_status = run_cli(cli, "sweep", "status", str(directory), check=False)
    assert "4 variants; done 3 (passed 3, did not pass 0), could not run 1, missing 0" in cli_status.stdout
    result = json.loads((directory / "results" / "1.json").read_text())
    assert "variant 1's law broke" in result["error"]
    for index in (0, 2, 3):
        done = json.loads((directory / "results" / f"{index}.json").read_text())
        assert done["completed"] and done["error"] is None, done
    run_cli(cli, "sweep", "report", str(directory))
    assert (directory / "report.md").exists()


def test_a_sweep_resumes_where_it_stopped(tmp_path, cli):
    directory = plan(tmp_path, cli, count=3)
    first, ran = scorbot_sim._core.sweep_run_one(str(directory), 0, PiLaw)
    assert ran
    again, ran = scorbot_sim._core.sweep_run_one(str(directory), 0, PiLaw)
    assert not ran and again == first
    status = scorbot_sim.run_sweep(directory, PiLaw, workers=1)
    assert status["done"] == 3 and status["missing"] == [] and status["failed"] == []


def test_a_folder_that_is_no_sweep_is_a_scenario_error(tmp_path):
    with pytest.raises(scorbot_sim.ScenarioError, match="sweep.json: cannot read"):
        scorbot_sim.run_sweep(tmp_path, PiLaw)


def test_variants_three_to_a_world_are_their_runs_alone(tmp_path, cli):
    (tmp_path / "one").mkdir()
    (tmp_path / "batched").mkdir()
    one = plan(tmp_path / "one", cli, count=4, base="rapier")
    batched = plan(tmp_path / "batched", cli, count=4, base="rapier")
    for index in range(4):
        scorbot_sim._core.sweep_run_one(str(one), index, PiLaw)
    status = scorbot_sim.run_sweep(batched, PiLaw, workers=1, batch=3)
    assert status["done"] == 4 and status["missing"] == []
    for index in range(4):
        alone = json.loads((one / "results" / f"{index}.json").read_text())
        shared = json.loads((batched / "results" / f"{index}.json").read_text())
        for result in (alone, shared):
            result["metrics"].pop("wall_time_s")
        assert shared == alone, index


def test_a_batch_out_of_range_is_a_value_error(tmp_path, cli):
    directory = plan(tmp_path, cli, count=1)
    with pytest.raises(ValueError, match="batch must be from 1 to 3, not 4"):
        scorbot_sim.run_sweep(directory, PiLaw, workers=1, batch=4)


class Mended:
    """The law of `Failing`, mended: no variant raises."""

    def __init__(self, scenario):
        self.law = PiLaw(scenario)
        self.name = self.law.name

    def update(self, m):
        return self.law.update(m)


def test_a_variant_that_could_not_run_runs_again_when_asked(tmp_path, cli):
    # A variant whose controller raised is kept as one that could not run: run_sweep and
    # `sweep run-one` leave it so, `retry_failed` (and the CLI's --retry-failed) run it again,
    # and `sweep status` says how.
    directory = plan(tmp_path, cli, count=3)
    assert scorbot_sim.run_sweep(directory, Failing, workers=1)["failed"] == [1]
    assert scorbot_sim.run_sweep(directory, Mended, workers=1)["failed"] == [1]
    advice = run_cli(cli, "sweep", "status", str(directory), check=False).stdout
    assert "--retry-failed" in advice and "SCORBOT_SIM_RETRY_FAILED=1" in advice, advice
    status = scorbot_sim.run_sweep(directory, Mended, workers=1, retry_failed=True)
    assert status == {"count": 3, "done": 3, "passed": 3, "failed": [], "missing": []}
    result = json.loads((directory / "results" / "1.json").read_text())
    assert result["error"] is None and result["completed"]


def test_ctrl_c_stops_a_sweep_keeps_no_result_and_the_variants_run_again(tmp_path, cli):
    directory = plan(tmp_path, cli, count=3)
    with pytest.raises(KeyboardInterrupt):
        scorbot_sim.run_sweep(directory, PressesCtrlC, workers=1, batch=3)
    # Interrupted, not failed: no result kept, so each variant runs on the next call.
    assert scorbot_sim.sweep_status(directory) == {
        "count": 3, "done": 0, "passed": 0, "failed": [], "missing": [0, 1, 2]
    }
    status = scorbot_sim.run_sweep(directory, Mended, workers=1)
    assert status["done"] == 3 and status["failed"] == []


def test_results_and_reports_name_the_controller_and_replay_with_it(tmp_path, cli):
    (tmp_path / "python").mkdir()
    (tmp_path / "builtin").mkdir()
    by_python = plan(tmp_path / "python", cli, count=2)
    by_builtin = plan(tmp_path / "builtin", cli, count=2)
    scorbot_sim.run_sweep(by_python, PiLaw, workers=1)
    run_cli(cli, "sweep", "run", str(by_builtin))
    name, replay = scorbot_sim.sweeping.controller_origin(PiLaw)
    assert name.startswith("python scorbot_sim.pi_law.PiLaw (sha256 ")
    assert "scorbot_sim.pi_law.PiLaw(scenario)" in replay
    result = json.loads((by_python / "results" / "0.json").read_text())
    assert result["controller"] == name and result["replay_with"] == replay
    builtin = json.loads((by_builtin / "results" / "0.json").read_text())
    assert builtin["controller"] == "fuzzy" and builtin["replay_with"] is None
    # The report names it and replays each worst variant with it, not with the built-in law.
    run_cli(cli, "sweep", "report", str(by_python))
    report = (by_python / "report.md").read_text()
    assert f"controller: {name}" in report
    variant = by_python / "scenarios" / "0.toml"
    assert replay.replace("{scenario}", str(variant)) in report
    assert f"run {variant} --spawn" not in report
    # The replay line replays it: the same run, its force RMS to the last digit.
    replayed = subprocess.run(
        replay.replace("{scenario}", str(variant)), shell=True, cwd=tmp_path, capture_output=True, text=True
    )
    assert replayed.returncode == 0, replayed.stderr
    metrics = json.loads((tmp_path / "runs" / "replay" / "metrics.json").read_text())
    assert metrics["force"]["rms_error_n"] == result["metrics"]["force_rms_error_n"]
    # Two sweeps of one file tell apart in a comparison: by folder and by controller.
    table = run_cli(cli, "sweep", "compare", str(by_python), str(by_builtin)).stdout
    rows = [line for line in table.splitlines() if line.startswith("| py_sweep")]
    assert len(rows) == 2 and str(by_python) in rows[0] and name in rows[0]
    assert str(by_builtin) in rows[1] and "| fuzzy |" in rows[1]


def test_a_factory_with_parameters_is_named_by_its_digest():
    import functools

    pi = functools.partial(PiLaw)
    other = functools.partial(Mended)
    assert scorbot_sim.sweeping.controller_origin(pi)[0] != scorbot_sim.sweeping.controller_origin(other)[0]
    assert "rebuild the factory" in scorbot_sim.sweeping.controller_origin(pi)[1]
