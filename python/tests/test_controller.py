"""A controller written in Python on the rig: the PI law closes Fig. 8, the independent numpy
fuzzy law reproduces the Rust controller, and every way a controller can fail the rig is a
clear Python exception with the run kept."""

from __future__ import annotations

import math

import numpy as np
import pytest

import scorbot_sim
from scorbot_sim.pi_law import PiLaw


def test_a_python_pi_law_closes_fig08(tmp_path, fig08):
    result = scorbot_sim.run(fig08, PiLaw(fig08), out=tmp_path)
    m = result.metrics
    assert result.completed, result.stop_reason
    assert m["controller"] == "pi_python"
    assert m["contact_loss"]["count"] == 0
    # The paper's bar for the force (0.55 kgf within a sensor count or two) and the path.
    assert m["force"]["rms_error_n"] < 0.1
    assert m["path"]["max_error_mm"] < 0.05
    assert set(np.unique(result.trace["law"])) == {"pi_python"}


class Hold:
    """Holds still: a controller that never finishes."""

    def __init__(self, scenario, fault=None):
        self.period_s = scenario.period_s
        self.fault = fault
        self.calls = 0

    def update(self, m):
        self.calls += 1
        if self.calls < 5:
            return scorbot_sim.Command(np.zeros(3), "approach")
        if self.fault == "raise":
            raise ZeroDivisionError("the law divided by zero")
        if self.fault == "nan":
            return scorbot_sim.Command([math.nan, 0.0, 0.0], "approach")
        if self.fault == "fast":
            return scorbot_sim.Command([0.1, 0.0, 0.0], "approach")
        if self.fault == "duration":
            return scorbot_sim.Command(np.zeros(3), "approach", duration_s=0.5)
        if self.fault == "shape":
            return scorbot_sim.Command(np.zeros((1, 3)), "approach")
        if self.fault == "not_a_command":
            return np.zeros(3)
        if self.fault == "phase":
            return type("Answer", (), {"displacement_t": np.zeros(3), "phase": "flying"})()
        return scorbot_sim.Command(np.zeros(3), "approach")


@pytest.mark.parametrize(
    "fault, message, cause",
    [
        ("raise", r"update raised ZeroDivisionError: the law divided by zero", ZeroDivisionError),
        ("nan", r"its command at t = 0\.040 s is not finite", None),
        ("fast", r"faster than the rig's limit of 1000 mm/s", None),
        ("duration", r"spans 0\.5 s; every command must span the controller's period, 0\.01 s", None),
        ("shape", r"displacement_t must be 3 numbers \(shape \(3,\)\), got \(1, 3\)", ValueError),
        ("not_a_command", r"must return a scorbot_sim.Command .* not ndarray", TypeError),
        ("phase", r'phase "flying" is not one of', ValueError),
    ],
)
def test_a_controller_that_fails_the_rig_raises_with_the_run_kept(tmp_path, fig08_ideal, fault, message, cause):
    with pytest.raises(scorbot_sim.ControllerError, match=message) as raised:
        scorbot_sim.run(fig08_ideal, Hold(fig08_ideal, fault), out=tmp_path)
    error = raised.value
    assert (type(error.__cause__) is cause) if cause else error.__cause__ is None
    result = error.result
    assert not result.completed
    assert len(result.trace["time_s"]) == 4, "the four periods before the fault are kept"
    assert (tmp_path / "trace.csv").exists() and (tmp_path / "metrics.json").exists()
    assert result.metrics["stop_reason"].startswith("controller: ")


def test_a_controller_that_never_finishes_meets_the_time_limit(fig08_ideal):
    short = fig08_ideal.with_changes({"run.max_duration_s": 0.5})
    result = scorbot_sim.run(short, Hold(short))
    assert not result.completed
    assert result.stop_reason == "time limit of 0.5 s reached"
    assert len(result.trace["time_s"]) == 50


def test_an_object_without_update_is_refused(fig08_ideal):
    with pytest.raises(TypeError, match="needs an update"):
        scorbot_sim.run(fig08_ideal, object())


def test_the_numpy_fuzzy_law_reproduces_the_rust_controller_on_the_ideal_plant(fig08_ideal):
    from scorbot_sim.fuzzy_law import FuzzyLaw

    rust = scorbot_sim.run(fig08_ideal).trace
    python = scorbot_sim.run(fig08_ideal, FuzzyLaw(fig08_ideal.keys())).trace
    assert len(python["time_s"]) == len(rust["time_s"])
    assert python["end"][-1] == rust["end"][-1] == "loop closed"
    # On the ideal plant the tool moves exactly as commanded: equal tool paths are equal
    # commands, period by period.
    for axis in ("tool_x_m", "tool_y_m"):
        assert np.max(np.abs(np.diff(python[axis]) - np.diff(rust[axis]))) <= 1e-9
        assert np.max(np.abs(python[axis] - rust[axis])) <= 1e-9


def within_check_band(value: float, baseline: float, floor: float) -> bool:
    """`scorbot-sim check`'s band for a metric: 3 % of the baseline, or the metric's floor."""
    return abs(value - baseline) <= max(0.03 * abs(baseline), floor)


def test_the_numpy_fuzzy_law_scores_like_the_rust_controller_on_the_rapier_world(fig08):
    from scorbot_sim.fuzzy_law import FuzzyLaw

    rust = scorbot_sim.run(fig08).metrics
    python = scorbot_sim.run(fig08, FuzzyLaw(fig08.keys())).metrics
    assert python["completed"] and rust["completed"]
    bands = [
        (("force", "rms_error_n"), 0.002),
        (("force", "max_abs_error_n"), 0.01),
        (("force", "mean_n"), 0.01),
        (("walls", "rms_error_n"), 0.002),
        (("path", "rms_error_mm"), 0.001),
        (("path", "max_error_mm"), 0.002),
        (("sim_time_s",), 0.05),
    ]
    for keys, floor in bands:
        value, baseline = python, rust
        for key in keys:
            value, baseline = value[key], baseline[key]
        assert within_check_band(value, baseline, floor), (keys, value, baseline)


class Forward:
    """A Python controller that hands each measurement to the scenario's own Rust law."""

    def __init__(self, scenario):
        self.inner = scorbot_sim.BuiltinController(scenario)
        self.name = self.inner.name

    def update(self, m):
        return self.inner.update(m)


def test_the_rust_law_called_through_python_is_the_rust_law_bit_for_bit(fig08):
    """The Python controller path adds nothing: the same law through it gives the same run."""
    from test_run import without_wall_clock

    direct = scorbot_sim.run(fig08)
    through = scorbot_sim.run(fig08, Forward(fig08))
    assert without_wall_clock(through.metrics) == without_wall_clock(direct.metrics)
    for name, column in direct.trace.items():
        assert np.array_equal(through.trace[name], column, equal_nan=column.dtype.kind == "f"), name
