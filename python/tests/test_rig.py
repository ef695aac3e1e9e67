"""The rig step by step: the same run as the rig's own loop, the ground truth apart, and
every misuse a clear exception."""

from __future__ import annotations

import math

import numpy as np
import pytest

import scorbot_sim
from scorbot_sim.pi_law import PiLaw
from test_run import without_wall_clock


def drive(rig: scorbot_sim.Rig, law) -> None:
    while rig.ended is None:
        try:
            m = rig.read()
        except scorbot_sim.RigError:
            break
        rig.write(law.update(m))


@pytest.mark.parametrize("plant", ["ideal", "rapier"])
def test_stepping_by_hand_is_the_run_loop(fig08, plant):
    scenario = fig08.with_changes({"plant.kind": plant})
    looped = scorbot_sim.run(scenario, PiLaw(scenario))
    with scorbot_sim.Rig(scenario, law="pi_python") as rig:
        drive(rig, PiLaw(scenario))
        assert rig.completed and rig.ended == "loop closed"
        stepped = rig.score()
    assert without_wall_clock(stepped.metrics) == without_wall_clock(looped.metrics)
    for name, column in looped.trace.items():
        assert np.array_equal(stepped.trace[name], column, equal_nan=column.dtype.kind == "f"), name


def test_measurements_and_truth_are_in_the_task_frame(fig08_ideal):
    rig = scorbot_sim.Rig(fig08_ideal)
    m = rig.read()
    assert m.time_s == 0.0
    assert m.tool_centre_t.shape == (3,) and m.force_t.shape == (3,)
    assert np.allclose(m.tool_centre_t[:2], fig08_ideal.start_t[:2]), "the ideal plant is planar"
    assert np.array_equal(m.pose_t_s, np.eye(4)), "the ideal plant's sensor is aligned with T"
    truth = rig.truth()
    assert np.array_equal(truth["contact_force_t"], np.zeros(3))
    assert truth["wall_gap_m"] > 0, "the tool starts clear of the wall"
    # Pressed into the wall by 0.1 mm along the search direction, the ideal plant pushes
    # back with k·x (the paper's Eq. 7), from the wall into the pocket.
    search = fig08_ideal.controller_settings()["search_direction_t"]
    assert np.allclose(truth["wall_normal_t"], -search), "the start faces a straight wall"
    gap = truth["wall_gap_m"] + 1e-4
    steps = math.ceil(gap / 1e-4)
    for _ in range(steps):
        rig.write(scorbot_sim.Command(np.append(search * gap / steps, 0.0), "approach"))
    m = rig.read()
    truth = rig.truth()
    k = fig08_ideal.stiffness_n_per_m
    assert np.allclose(m.force_t[:2], -search * k * 1e-4, rtol=1e-6)
    assert np.allclose(truth["contact_force_t"], m.force_t)
    # The probe touches the wall one radius from its centre, along the wall's normal.
    touch = truth["probe_centre_t"][:2] - truth["wall_normal_t"] * fig08_ideal.tool_radius_m
    assert np.allclose(truth["wall_point_t"], touch, atol=1e-12)
    assert abs(truth["wall_gap_m"]) < 1e-12, "the ideal plant holds the probe on the wall"
    assert math.isclose(m.time_s, steps * fig08_ideal.period_s)


def test_the_trace_states_every_command_written(fig08_ideal):
    # What was asked of the arm each period, as written: what fitting the rig to a real cell
    # replays.
    rig = scorbot_sim.Rig(fig08_ideal)
    written = [np.array([1e-5 * i, -2e-5, 3e-6 * (i % 3)]) for i in range(12)]
    for displacement in written:
        rig.read()
        rig.write(scorbot_sim.Command(displacement, "approach"))
    trace = rig.score().trace
    commands = np.column_stack([trace["command_x_m"], trace["command_y_m"], trace["command_z_m"]])
    assert np.array_equal(commands, np.array(written))


def test_a_score_mid_run_says_not_finished(fig08_ideal):
    rig = scorbot_sim.Rig(fig08_ideal)
    for _ in range(10):
        rig.read()
        rig.write(scorbot_sim.Command(np.zeros(3), "approach"))
    result = rig.score()
    assert not result.completed
    assert result.stop_reason == "not finished: scored at t = 0.100 s"
    assert len(result.trace["time_s"]) == 10


def test_a_command_the_rig_cannot_apply_ends_the_run(fig08_ideal):
    rig = scorbot_sim.Rig(fig08_ideal)
    rig.read()
    with pytest.raises(scorbot_sim.CommandError, match="is not finite"):
        rig.write(scorbot_sim.Command([math.inf, 0, 0], "approach"))
    with pytest.raises(scorbot_sim.RigError, match=r"the run has ended \(controller: its command"):
        rig.read()
    with pytest.raises(scorbot_sim.RigError, match="the run has ended"):
        rig.write(scorbot_sim.Command(np.zeros(3), "approach"))


def test_a_malformed_command_ends_nothing(fig08_ideal):
    rig = scorbot_sim.Rig(fig08_ideal)
    with pytest.raises(ValueError, match=r"shape \(3,\)"):
        rig.write(scorbot_sim.Command([0.0, 0.0], "approach"))
    with pytest.raises(TypeError, match="must return a scorbot_sim.Command"):
        rig.write([0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="is not one of"):
        scorbot_sim.Command(np.zeros(3), "hovering")
    rig.write(scorbot_sim.Command(np.zeros(3), "approach"))
    assert rig.periods == 1 and rig.ended is None


def test_a_finishing_phase_ends_the_run_and_a_closed_rig_refuses(fig08_ideal):
    rig = scorbot_sim.Rig(fig08_ideal)
    rig.write(scorbot_sim.Command(np.zeros(3), "stopped", stop_reason="operator pressed stop"))
    assert rig.ended == "operator pressed stop" and not rig.completed
    assert rig.score().metrics["stop_reason"] == "operator pressed stop"
    rig.close()
    for call in (rig.read, rig.score, lambda: rig.ended, lambda: rig.period_s):
        with pytest.raises(scorbot_sim.RigError, match="the rig is closed"):
            call()


def test_rigs_in_threads_step_side_by_side(fig08):
    """Two rapier rigs driven from two threads give the runs each gives alone."""
    from concurrent.futures import ThreadPoolExecutor

    def one(seed):
        scenario = fig08.with_changes({"seed": seed, "run.max_duration_s": 2.0})
        rig = scorbot_sim.Rig(scenario)
        drive(rig, PiLaw(scenario))
        return rig.score().trace["force_x_n"]

    alone = [one(s) for s in (3, 4)]
    with ThreadPoolExecutor(2) as pool:
        together = list(pool.map(one, (3, 4)))
    for a, b in zip(alone, together):
        assert np.array_equal(a, b)


def test_one_rig_in_two_threads_is_a_rig_error(fig08):
    """A call on a rig while another thread's call on it is under way (the world stepping
    with the interpreter released) raises RigError saying so, and the rig goes on."""
    import threading

    scenario = fig08.with_changes({"run.max_duration_s": 3.0})
    rig = scorbot_sim.Rig(scenario)
    law = PiLaw(scenario)
    done = threading.Event()
    refused = []

    def poll():
        while not done.is_set():
            try:
                rig.periods
            except scorbot_sim.RigError as error:
                refused.append(str(error))

    poller = threading.Thread(target=poll)
    poller.start()
    try:
        for _ in range(100):
            rig.write(law.update(rig.read()))
    finally:
        done.set()
        poller.join()
    assert refused, "the poller never met the stepping thread"
    assert all("in use by another thread" in message for message in refused)
    assert rig.periods == 100
