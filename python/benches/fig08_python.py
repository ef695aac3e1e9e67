"""What a Python controller costs: fig08_path (rapier world, 3848 periods of 10 physics steps)
run in one process, one way per invocation, for a whole-process timer to pair:

    python3 python/benches/fig08_python.py builtin    # the Rust controller, no Python per period
    python3 python/benches/fig08_python.py forward    # a trivial Python controller: the same
                                                      # Rust law called through Python each period
    python3 python/benches/fig08_python.py pi         # the PI law written in Python
    python3 python/benches/fig08_python.py serial2    # two seeds of `builtin`, one after the other
    python3 python/benches/fig08_python.py threads2   # the same two in two threads

`forward` runs the very loop `builtin` runs (the same commands, bit for bit: python/tests/test_controller.py holds it to that),
so the two differ only by the Python call each period. `threads2` against `serial2` shows the
world stepping with the interpreter released.
"""

from __future__ import annotations

import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import scorbot_sim
from scorbot_sim.pi_law import PiLaw

FIG08 = Path(__file__).resolve().parents[2] / "scenarios" / "fig08_path.toml"


class Forward:
    """A trivial Python controller: hands each measurement to the scenario's own law."""

    def __init__(self, scenario):
        self.inner = scorbot_sim.BuiltinController(scenario)
        self.name = self.inner.name
        self.period_s = self.inner.period_s
        self.setpoint_n = self.inner.setpoint_n

    def update(self, m):
        return self.inner.update(m)


def main(mode: str) -> None:
    scenario = scorbot_sim.Scenario.load(FIG08)
    if mode == "builtin":
        result = scorbot_sim.run(scenario)
    elif mode == "forward":
        result = scorbot_sim.run(scenario, Forward(scenario))
    elif mode == "pi":
        result = scorbot_sim.run(scenario, PiLaw(scenario))
    elif mode in ("serial2", "threads2"):
        seeds = [scenario.with_changes({"seed": s}) for s in (1, 2)]
        if mode == "serial2":
            results = [scorbot_sim.run(s) for s in seeds]
        else:
            with ThreadPoolExecutor(2) as pool:
                results = list(pool.map(scorbot_sim.run, seeds))
        result = results[-1]
    else:
        sys.exit(f"unknown mode {mode!r}: builtin, forward, pi, serial2 or threads2")
    if not result.completed:
        sys.exit(f"{mode}: the run did not complete: {result.stop_reason}")
    print(f"{mode}: {result.metrics['control_periods']} periods, sim {result.metrics['sim_time_s']} s")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "builtin")
