"""Ctrl-C stops a run at the next period and raises KeyboardInterrupt, not a result and not a
ControllerError: in `run` with the scenario's own law (Rust, asking the interpreter for
signals every period) and with a Python law, and through `Rig` and the environment (Python
code every period). Sweeps: test_sweep.py. The interrupt is `_thread.interrupt_main()`, what
the interpreter does on SIGINT."""

from __future__ import annotations

import _thread
import threading
import time

import numpy as np
import pytest

import scorbot_sim
from scorbot_sim.env import ResidualContourTrackingEnv
from conftest import PressesCtrlC


@pytest.fixture(scope="module")
def slow(fig08) -> scorbot_sim.Scenario:
    """Fig. 8 at 2 mm/s: 200 s simulated, many seconds of wall time."""
    return fig08.with_changes({"controller.feed.max_speed_mm_s": 2.0, "run.max_duration_s": 400.0})


def test_ctrl_c_stops_the_scenarios_own_law_at_once(slow):
    timer = threading.Timer(0.5, _thread.interrupt_main)
    started = time.monotonic()
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        scorbot_sim.run(slow)
    # The whole run takes far longer; an interrupt that waited for its end would be late by
    # many seconds, one period is a fraction of a millisecond.
    assert time.monotonic() - started < 5.0


def test_ctrl_c_in_a_python_law_is_a_keyboard_interrupt_not_a_controller_error(slow):
    law = PressesCtrlC(slow)
    with pytest.raises(KeyboardInterrupt):
        scorbot_sim.run(slow, law)
    assert law.periods == 100, "the run stopped at the period it was interrupted in"


def test_ctrl_c_stops_a_rig_and_an_env(slow, fig08):
    law = PressesCtrlC(slow)
    with pytest.raises(KeyboardInterrupt):
        with scorbot_sim.Rig(slow) as rig:
            while rig.ended is None:
                rig.write(law.update(rig.read()))
    assert law.periods == 100
    env = ResidualContourTrackingEnv(fig08, base="pi")
    env.reset(seed=0)
    steps = 0
    with pytest.raises(KeyboardInterrupt):
        while True:
            steps += 1
            if steps == 100:
                _thread.interrupt_main()
            env.step(np.zeros(2))
    assert steps == 100
