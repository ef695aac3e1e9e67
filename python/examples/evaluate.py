"""Judges a trained policy where the classical laws are judged, so its rows stand beside
theirs in docs/laws.md and the README.

    python3 python/examples/evaluate.py runs/train/policy.zip --out runs/learned

- **The feed ladder of ``bench-laws``**: the policy on its default set (``fig08_path`` both
  ways round, ``user_contour_example``, ``fig08_friction``) at 5, 10, 20, 30, 40 and 50 mm/s,
  each cell judged by ``bench-laws``'s constraints (completed, force RMS ≤ 0.1 N, max |e|
  ≤ 2 N, no contact loss, path away from sharp corners ≤ 0.05 mm); its highest feed is the
  highest at which every scenario meets them.
- **The tunings' judging at 30 mm/s**: the training set (fig08 both ways) and the held-out
  scenarios (the new contour, the wall with μ = 0.3), the path bound 0.02 mm as ``tune``
  judges.
- **The real arm** at 10 mm/s, as ``bench-laws --delays``: the delay margin (commands 0, 5,
  10, … 100 ms late, rung by rung until a rung fails the ladder's constraints) and the worst
  force RMS on the paper's arm as it is (``drive.preset = "scorbot_er7_pc"``).
- **The robustness sweep**: the first ``--variants`` (default 100) variants of
  ``sweeps/fig08_robustness.toml``, planned by ``scorbot-sim sweep plan``, run with the
  policy and with its base law alone, judged by the sweep's own pass criterion and put side
  by side by ``scorbot-sim sweep compare``.

Writes ``report.json`` (every cell) and ``report.md`` (the tables) into ``--out``. Needs the
``rl`` extra and the CLI binary (``SCORBOT_SIM_BIN``, default ``target/release/scorbot-sim``).
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import subprocess
import sys
import tempfile
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import scorbot_sim
from scorbot_sim.policy_law import PolicyLaw

ROOT = Path(__file__).resolve().parents[2]
FEEDS_MM_S = (5.0, 10.0, 20.0, 30.0, 40.0, 50.0)
DELAYS_MS = tuple(5.0 * k for k in range(21))
#: bench-laws's default set, by name: (scenario file, changes).
LADDER_SET = (
    ("fig08_path", "fig08_path.toml", {}),
    ("fig08_path_cw", "fig08_path.toml", {"controller.direction": "clockwise"}),
    ("user_contour_example", "user_contour_example.toml", {}),
    ("fig08_friction", "fig08_friction.toml", {}),
)
TRAINED = ("fig08_path", "fig08_path_cw")
HELD_OUT = ("user_contour_example", "fig08_friction")
FORCE_RMS_N, MAX_ERROR_N, PATH_AWAY_MM, TUNING_PATH_AWAY_MM = 0.1, 2.0, 0.05, 0.02
ROBUSTNESS = ROOT / "sweeps" / "fig08_robustness.toml"


def scenario(name: str, changes: dict) -> scorbot_sim.Scenario:
    file, base_changes = next((f, c) for n, f, c in LADDER_SET if n == name)
    loaded = scorbot_sim.Scenario.load(ROOT / "scenarios" / file)
    # Each cell one run, its comparison run left out, as bench-laws runs it.
    return loaded.with_changes({**base_changes, "report.compare_laws": False, **changes})


def run_cell(policy: str, name: str, changes: dict) -> dict:
    """One cell: the policy on scenario ``name`` with ``changes``, scored."""
    cell = scenario(name, changes)
    try:
        result = scorbot_sim.run(cell, PolicyLaw.load(cell, policy))
    except scorbot_sim.ControllerError as error:
        result = error.result
    m = result.metrics
    return {
        "scenario": name,
        "changes": changes,
        "completed": result.completed,
        "stop_reason": result.stop_reason,
        "force_rms_error_n": m["force"]["rms_error_n"],
        "force_max_abs_error_n": m["force"]["max_abs_error_n"],
        "path_away_max_mm": m["path"]["max_error_away_from_sharp_corners_mm"],
        "contact_losses": m["contact_loss"]["count"],
        "sim_time_s": m["sim_time_s"],
    }


def force_met(cell: dict) -> bool:
    return (
        cell["completed"]
        and cell["force_rms_error_n"] <= FORCE_RMS_N
        and cell["force_max_abs_error_n"] <= MAX_ERROR_N
        and cell["contact_losses"] == 0
    )


def meets(cell: dict, path_bound_mm: float = PATH_AWAY_MM) -> bool:
    return force_met(cell) and cell["path_away_max_mm"] <= path_bound_mm


def cells(pool, policy: str, jobs: list[tuple[str, dict]]) -> list[dict]:
    futures = [pool.submit(run_cell, policy, name, changes) for name, changes in jobs]
    return [future.result() for future in futures]


def ladder(pool, policy: str) -> list[dict]:
    feed = "controller.feed.max_speed_mm_s"
    jobs = [(name, {feed: f}) for f in FEEDS_MM_S for name, _, _ in LADDER_SET]
    return cells(pool, policy, jobs)


def delay_axis(pool, policy: str) -> tuple[float | None, list[dict]]:
    """The delay margin at 10 mm/s and every rung's cells, rung by rung until one fails."""
    margin, rungs = None, []
    for delay in DELAYS_MS:
        changes = {"controller.feed.max_speed_mm_s": 10.0, "drive.command_delay_ms": delay}
        rung = cells(pool, policy, [(name, changes) for name, _, _ in LADDER_SET])
        rungs += rung
        if not all(meets(c) for c in rung):
            break
        margin = delay
    return margin, rungs


def robustness(policy: str, cli: Path, out: Path, count: int, base: str) -> str:
    """The first ``count`` variants of the robustness sweep with the policy and with its base
    law alone; ``sweep compare``'s table of the two."""
    directories = []
    for label, factory in (
        ("learned", functools.partial(PolicyLaw.load, path=policy)),
        (f"base_{base}", None),
    ):
        directory = out / f"robustness_{label}"
        subprocess.run([str(cli), "sweep", "plan", str(ROBUSTNESS), "--out", str(directory)], check=True, capture_output=True)
        indices = list(range(count))
        if factory is None:
            for index in indices:
                subprocess.run([str(cli), "sweep", "run-one", str(directory), "--index", str(index)], check=True, capture_output=True)
        else:
            shares = [indices[k::2] for k in range(2)]
            with ProcessPoolExecutor(2) as pool:
                for future in [pool.submit(scorbot_sim._core.sweep_run_batch, str(directory), s, factory) for s in shares]:
                    future.result()
        subprocess.run([str(cli), "sweep", "report", str(directory)], capture_output=True)
        directories.append(str(directory))
    return subprocess.run([str(cli), "sweep", "compare", *directories], check=True, capture_output=True, text=True).stdout


def row(cell: dict) -> str:
    return (
        f"| {cell['scenario']} | {cell['force_rms_error_n']:.4f} | {cell['force_max_abs_error_n']:.3f} | "
        f"{cell['path_away_max_mm']:.4f} | {cell['contact_losses']} | {cell['sim_time_s']:.2f} | "
        f"{'yes' if meets(cell) else 'no'} |"
    )


def markdown(report: dict) -> str:
    lines = [f"# The learned law: {report['policy']}", "", "## The feed ladder", ""]
    lines += ["| feed mm/s | meets on all four | worst force RMS N | worst max \\|e\\| N | worst path away max mm | fig08_path loop time s |", "|---|---|---|---|---|---|"]
    for feed in FEEDS_MM_S:
        rung = [c for c in report["ladder"] if c["changes"]["controller.feed.max_speed_mm_s"] == feed]
        failing = [c["scenario"] for c in rung if not meets(c)]
        loop = next(c["sim_time_s"] for c in rung if c["scenario"] == "fig08_path")
        lines.append(
            f"| {feed:g} | {'yes' if not failing else 'no: ' + ', '.join(failing)} | "
            f"{max(c['force_rms_error_n'] for c in rung):.4f} | {max(c['force_max_abs_error_n'] for c in rung):.3f} | "
            f"{max(c['path_away_max_mm'] for c in rung):.4f} | {loop:.2f} |"
        )
    lines += ["", f"Highest feed meeting the constraints: {report['highest_feed_mm_s']} mm/s.", ""]
    lines += ["## Every cell", "", "| scenario | force RMS N | max \\|e\\| N | path away max mm | contact losses | loop time s | meets |", "|---|---|---|---|---|---|---|"]
    lines += [row(c) for c in report["ladder"]]
    judged = report["tuning_judging_30"]
    lines += ["", "## The tunings' judging at 30 mm/s (path ≤ 0.02 mm)", ""]
    for group in ("trained", "held_out"):
        lines.append(f"- {group.replace('_', ' ')}: " + "; ".join(
            f"{c['scenario']} {'meets' if meets(c, TUNING_PATH_AWAY_MM) else 'fails'} (force RMS {c['force_rms_error_n']:.4f} N, path away {c['path_away_max_mm']:.4f} mm)"
            for c in judged[group]))
    lines += ["", "## The real arm at 10 mm/s", ""]
    lines.append(f"- delay margin: {report['delay_margin_ms']} ms (rungs run: {sorted({c['changes']['drive.command_delay_ms'] for c in report['delay_rungs']})})")
    preset = report["preset_arm"]
    lines.append(f"- the paper's arm (drive.preset): worst force RMS {max(c['force_rms_error_n'] for c in preset):.3f} N, worst path away {max(c['path_away_max_mm'] for c in preset):.3f} mm, force constraints met: {all(force_met(c) for c in preset)}")
    lines += ["", "## The robustness sweep", "", report["robustness"]]
    return "\n".join(lines) + "\n"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("policy", type=Path)
    parser.add_argument("--out", type=Path, default=ROOT / "runs" / "learned")
    parser.add_argument("--variants", type=int, default=100)
    options = parser.parse_args()
    cli = Path(os.environ.get("SCORBOT_SIM_BIN", ROOT / "target" / "release" / "scorbot-sim"))
    policy = str(options.policy.resolve())
    settings = json.loads(options.policy.with_suffix(".json").read_text())
    base = settings["environment"]["residual"] or "none"
    options.out.mkdir(parents=True, exist_ok=True)
    with ProcessPoolExecutor(2) as pool:
        steps = ladder(pool, policy)
        feed = "controller.feed.max_speed_mm_s"
        highest = max((f for f in FEEDS_MM_S if all(meets(c) for c in steps if c["changes"][feed] == f)), default=None)
        at_30 = [c for c in steps if c["changes"][feed] == 30.0]
        margin, rungs = delay_axis(pool, policy)
        preset = cells(pool, policy, [(n, {feed: 10.0, "drive.preset": "scorbot_er7_pc"}) for n, _, _ in LADDER_SET])
    report = {
        "policy": settings.get("name", options.policy.stem),
        "ladder": steps,
        "highest_feed_mm_s": highest,
        "tuning_judging_30": {
            "trained": [c for c in at_30 if c["scenario"] in TRAINED],
            "held_out": [c for c in at_30 if c["scenario"] in HELD_OUT],
        },
        "delay_margin_ms": margin,
        "delay_rungs": rungs,
        "preset_arm": preset,
        "robustness": robustness(policy, cli, options.out, options.variants, base) if base != "none" else "",
    }
    for name, text in (("report.json", json.dumps(report, indent=2) + "\n"), ("report.md", markdown(report))):
        with tempfile.NamedTemporaryFile("w", dir=options.out, delete=False, suffix=".tmp") as f:
            f.write(text)
        os.replace(f.name, options.out / name)
    print(markdown(report))
    return 0


if __name__ == "__main__":
    sys.exit(main())
