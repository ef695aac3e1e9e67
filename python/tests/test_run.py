"""Runs from Python against the CLI's: the same metrics, key for key, and the same trace,
cell for cell, for every scenario of the repository."""

from __future__ import annotations

import math

import numpy as np
import pytest

import scorbot_sim
from conftest import SCENARIOS, cell_value, load_json, read_trace_csv, run_cli

#: The only figures that differ between two identical runs: how long the machine took.
WALL_CLOCK = {"wall_time_s", "real_time_factor"}


def without_wall_clock(value):
    if isinstance(value, dict):
        return {k: without_wall_clock(v) for k, v in value.items() if k not in WALL_CLOCK}
    if isinstance(value, list):
        return [without_wall_clock(v) for v in value]
    return value


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.stem)
def test_metrics_and_trace_equal_the_clis(tmp_path, cli, path):
    run_cli(cli, "run", str(path), "--out", str(tmp_path / "cli"), "--no-rrd", check=False)
    expected = load_json(tmp_path / "cli" / "metrics.json")
    result = scorbot_sim.run(scorbot_sim.Scenario.load(path))
    assert without_wall_clock(result.metrics) == without_wall_clock(expected)
    assert result.completed == expected["completed"]
    written = read_trace_csv(tmp_path / "cli" / "trace.csv")
    assert list(result.trace) == list(written), "the same columns in the same order"
    for name, cells in written.items():
        column = result.trace[name]
        assert len(column) == len(cells), name
        if column.dtype.kind == "U":
            assert column.tolist() == cells, name
        elif column.dtype.kind == "i":
            assert column.tolist() == [int(c) for c in cells], name
        else:
            values = np.array([cell_value(c) for c in cells])
            assert np.array_equal(column, values, equal_nan=True), name


def test_outputs_are_the_files_run_writes(tmp_path, fig08_ideal, cli):
    result = scorbot_sim.run(fig08_ideal, out=tmp_path / "py", recording=True)
    names = sorted(p.name for p in map(__import__("pathlib").Path, result.files))
    assert names == sorted(["trace.csv", "metrics.json", "path.png", "force.png", "recording.rrd"])
    on_disk = load_json(tmp_path / "py" / "metrics.json")
    assert without_wall_clock(on_disk) == without_wall_clock(result.metrics)
    # The recording is one rerun accepts.
    verify = __import__("subprocess").run(
        ["rerun", "rrd", "verify", str(tmp_path / "py" / "recording.rrd")], capture_output=True, text=True
    )
    assert verify.returncode == 0, verify.stderr


def test_without_a_recording_there_is_none(tmp_path, fig08_ideal):
    result = scorbot_sim.run(fig08_ideal, out=tmp_path, recording=False)
    assert not (tmp_path / "recording.rrd").exists()
    assert (tmp_path / "trace.csv").exists() and len(result.files) == 4


def test_runs_in_threads_give_the_runs_alone(fig08):
    """The world steps with the interpreter released; each thread's run is its own."""
    from concurrent.futures import ThreadPoolExecutor

    scenarios = [fig08.with_changes({"seed": s}) for s in (1, 2)]
    alone = [without_wall_clock(scorbot_sim.run(s).metrics) for s in scenarios]
    with ThreadPoolExecutor(2) as pool:
        together = [without_wall_clock(r.metrics) for r in pool.map(scorbot_sim.run, scenarios)]
    assert together == alone
    assert alone[0] != alone[1], "the seed changes the sensor noise"
    assert math.isfinite(alone[0]["force"]["rms_error_n"])
