"""Trains a learned law with Stable-Baselines3 and saves it where ``PolicyLaw.load`` reads it.

    pip install "./python[rl]"
    python3 python/examples/train.py --out runs/train                  # PPO, residual on the paper's law
    python3 python/examples/train.py --out runs/smoke --timesteps 512  # a smoke run

The training set is the shipped tunings' (``tunings/*_fig08_30.toml``): the paper's Fig. 8 part
both ways round at 30 mm/s. Each runs in two environments: one as the tunings run it, and
one whose every episode is a fresh variant of ``sweeps/fig08_learning.toml`` for domain
randomisation (the robustness sweep's perturbations: the part's placement ±2 mm and ±2°, the
believed radius ±0.05 mm and stiffness ±20 %, the sensor noise ×0.5–2, friction μ 0–0.5,
with the friction-aware normal on). ``--no-randomize`` leaves the randomised two out;
``--residual none`` trains the policy to steer alone.

Writes into ``--out``: ``policy.zip`` (the model) and ``policy.json`` (the algorithm, the
environment's settings ``PolicyLaw.load`` needs, the training's own settings),
``progress.csv`` (each finished episode: the timestep it ended at, its return, its length)
and ``evaluation.json``: the deterministic policy's run of each evaluation scenario (fig08
both ways at 30 mm/s, no randomisation), untrained and trained, scored as ``run`` scores a
run (force RMS, max |e|, path error, loop time).
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import scorbot_sim
from scorbot_sim.env import ContourTrackingEnv
from scorbot_sim.policy_law import PolicyLaw

ROOT = Path(__file__).resolve().parents[2]
#: The tunings' training set: the paper's part both ways round at their feed.
FEED_MM_S = 30.0
TRAINING = (
    ("fig08_path", {}),
    ("fig08_path_cw", {"controller.direction": "clockwise"}),
)
RANDOMIZE = ROOT / "sweeps" / "fig08_learning.toml"


def training_scenarios() -> list[tuple[str, scorbot_sim.Scenario]]:
    """The training set's scenarios, by name."""
    base = scorbot_sim.Scenario.load(ROOT / "scenarios" / "fig08_path.toml")
    return [
        (name, base.with_changes({"controller.feed.max_speed_mm_s": FEED_MM_S, **changes}))
        for name, changes in TRAINING
    ]


def arguments() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=ROOT / "runs" / "train")
    parser.add_argument("--algorithm", choices=("PPO", "SAC"), default="PPO")
    parser.add_argument("--residual", choices=("fuzzy", "pi", "none"), default="fuzzy")
    parser.add_argument("--timesteps", type=int, default=1_500_000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--no-randomize", action="store_true", help="train without domain randomisation")
    options = parser.parse_args()
    if options.timesteps < 1:
        parser.error(f"--timesteps must be at least 1, not {options.timesteps}")
    return options


class Progress:
    """Keeps each finished episode's end timestep, return and length (from ``Monitor``)."""

    def __init__(self) -> None:
        from stable_baselines3.common.callbacks import BaseCallback

        rows = self.rows = []

        class Callback(BaseCallback):
            def _on_step(self) -> bool:
                for info in self.locals.get("infos", []):
                    episode = info.get("episode")
                    if episode is not None:
                        rows.append((self.num_timesteps, float(episode["r"]), int(episode["l"])))
                        if len(rows) % 100 == 0:
                            recent = np.mean([row[1] for row in rows[-100:]])
                            print(f"{self.num_timesteps} timesteps: mean return of the last 100 episodes {recent:.1f}", flush=True)
                return True

        self.callback = Callback()


def evaluate(model, environment: dict) -> dict:
    """The deterministic policy's run of each training scenario, unrandomised, scored."""
    scored = {}
    for name, scenario in training_scenarios():
        law = PolicyLaw(scenario, model, **environment)
        try:
            result = scorbot_sim.run(scenario, law)
        except scorbot_sim.ControllerError as error:
            result = error.result
        metrics = result.metrics
        scored[name] = {
            "completed": result.completed,
            "stop_reason": result.stop_reason,
            "force_rms_error_n": metrics["force"]["rms_error_n"],
            "force_max_abs_error_n": metrics["force"]["max_abs_error_n"],
            "path_max_away_mm": metrics["path"]["max_error_away_from_sharp_corners_mm"],
            "sim_time_s": metrics["sim_time_s"],
        }
    return scored


def write_atomically(path: Path, text: str) -> None:
    """Writes ``text`` to ``path`` whole: a temporary file beside it, then a rename."""
    with tempfile.NamedTemporaryFile("w", dir=path.parent, delete=False, suffix=".tmp") as f:
        f.write(text)
    os.replace(f.name, path)


def main() -> int:
    options = arguments()
    import torch
    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv

    torch.set_num_threads(1)
    residual = None if options.residual == "none" else options.residual
    environment = {"residual": residual, "max_step_m": 0.5e-3, "residual_bound_m": 0.02e-3}
    randomize = None if options.no_randomize else RANDOMIZE

    def factory(scenario, domain):
        return lambda: Monitor(ContourTrackingEnv(scenario, randomize=domain, **environment))

    domains = [None] if randomize is None else [None, randomize]
    vec = DummyVecEnv(
        [factory(scenario, domain) for _, scenario in training_scenarios() for domain in domains]
    )
    vec.seed(options.seed)
    if options.algorithm == "PPO":
        # The exploration starts small (σ = e⁻² ≈ 0.14 of the bound), so that the untrained
        # policy, whose mean starts at zero, is its base law and learning starts from there:
        # with SB3's σ = 1 a first baseline learned for 2 M steps and still returned less than
        # no correction at all.
        model = PPO(
            "MlpPolicy", vec, n_steps=1024, batch_size=256, learning_rate=3e-4, gamma=0.99,
            policy_kwargs={"log_std_init": -2.0}, seed=options.seed, device="cpu", verbose=0,
        )
    else:
        model = SAC(
            "MlpPolicy", vec, learning_rate=3e-4, buffer_size=200_000, gamma=0.99,
            seed=options.seed, device="cpu", verbose=0,
        )
    options.out.mkdir(parents=True, exist_ok=True)
    untrained = evaluate(model, environment)
    progress = Progress()
    started = time.monotonic()
    model.learn(total_timesteps=options.timesteps, callback=progress.callback)
    wall_s = time.monotonic() - started
    trained = evaluate(model, environment)

    model.save(options.out / "policy.zip")
    settings = {
        "name": f"{options.algorithm.lower()} residual {residual}" if residual else options.algorithm.lower(),
        "algorithm": options.algorithm,
        "environment": environment,
        "training": {
            "timesteps": model.num_timesteps,
            "seed": options.seed,
            "scenarios": [name for name, _ in TRAINING],
            "feed_mm_s": FEED_MM_S,
            "randomize": None if randomize is None else str(randomize.relative_to(ROOT)),
            "wall_time_s": wall_s,
        },
    }
    write_atomically(options.out / "policy.json", json.dumps(settings, indent=2) + "\n")
    with tempfile.NamedTemporaryFile("w", dir=options.out, delete=False, newline="", suffix=".tmp") as f:
        writer = csv.writer(f)
        writer.writerow(["timestep", "return", "length"])
        writer.writerows(progress.rows)
    os.replace(f.name, options.out / "progress.csv")
    evaluation = {"untrained": untrained, "trained": trained}
    write_atomically(options.out / "evaluation.json", json.dumps(evaluation, indent=2) + "\n")

    returns = [row[1] for row in progress.rows]
    tenth = max(len(returns) // 10, 1)
    print(f"{model.num_timesteps} timesteps in {wall_s:.0f} s, {len(returns)} episodes")
    if returns:
        print(f"mean return: first tenth {np.mean(returns[:tenth]):.1f}, last tenth {np.mean(returns[-tenth:]):.1f}")
    for name in trained:
        before, after = untrained[name]["force_rms_error_n"], trained[name]["force_rms_error_n"]
        print(f"{name}: force RMS untrained {before:.4f} N, trained {after:.4f} N")
    print(f"saved {options.out / 'policy.zip'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
