"""Shared fixtures: the repository's scenarios and the CLI binary the Python results are
held against (``SCORBOT_SIM_BIN``, default ``target/release/scorbot-sim``, which
``cargo test --release`` builds); and a law that presses Ctrl-C."""

from __future__ import annotations

import csv
import json
import math
import os
import subprocess
from pathlib import Path

import _thread

import pytest

import scorbot_sim
from scorbot_sim.pi_law import PiLaw

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = sorted((ROOT / "scenarios").glob("*.toml"))


@pytest.fixture(scope="session")
def cli() -> Path:
    binary = Path(os.environ.get("SCORBOT_SIM_BIN", ROOT / "target" / "release" / "scorbot-sim"))
    if not binary.exists():
        pytest.fail(f"{binary} is missing: build it with cargo build --release (or set SCORBOT_SIM_BIN)")
    return binary


def run_cli(cli: Path, *args: str, check: bool = True) -> subprocess.CompletedProcess:
    """Runs the CLI, returning what it printed; fails the test on a non-zero exit when
    ``check``."""
    done = subprocess.run([str(cli), *args], capture_output=True, text=True, cwd=ROOT)
    if check and done.returncode != 0:
        pytest.fail(f"scorbot-sim {' '.join(args)} exited {done.returncode}: {done.stderr}")
    return done


def read_trace_csv(path: Path) -> dict[str, list[str]]:
    """trace.csv's columns as the text each cell holds."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    return {name: [row[i] for row in body] for i, name in enumerate(header)}


def cell_value(text: str) -> float:
    """A numeric trace cell as the float it reads as, NaN for an empty cell."""
    return math.nan if text == "" else float(text)


def load_json(path: Path) -> dict:
    with open(path) as f:
        return json.load(f)


@pytest.fixture(scope="session")
def fig08() -> scorbot_sim.Scenario:
    return scorbot_sim.Scenario.load(ROOT / "scenarios" / "fig08_path.toml")


@pytest.fixture(scope="session")
def fig08_ideal(fig08) -> scorbot_sim.Scenario:
    return fig08.with_changes({"plant.kind": "ideal"})


class PressesCtrlC:
    """The PI law that presses Ctrl-C (``_thread.interrupt_main()``, what the interpreter does
    on SIGINT) at its 100th period, and would run on after it."""

    def __init__(self, scenario):
        self.law = PiLaw(scenario)
        self.periods = 0

    def update(self, m):
        self.periods += 1
        if self.periods == 100:
            _thread.interrupt_main()
        return self.law.update(m)
