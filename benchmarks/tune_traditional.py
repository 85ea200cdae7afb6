"""Evaluate (and hand-tune) the Traditional encirclement controller.

Usage (from the repository root, venv active)::

    python benchmarks/tune_traditional.py --backend kinematic --episodes 100
    python benchmarks/tune_traditional.py --backend mujoco --episodes 100 --set shrink_speed_mps=0.1
    python benchmarks/tune_traditional.py --backend both --scenarios paper --episodes 1

Prints the success rate (95% Wilson interval), mean capture time (successes), mean formation
time, mean path length per pursuer and the outcome counts; ``--json FILE`` writes them with the
per-episode rows.
"""

from __future__ import annotations

import argparse
import collections
import json
import math
import sys
import time

import numpy as np

from siege_mj.config import TaskConfig, task_overrides
from siege_mj.control.traditional import TraditionalController
from siege_mj.task.task import OUTCOMES, SiegeTask


def wilson(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """95% Wilson score interval of a binomial proportion."""
    if n == 0:
        return (0.0, 1.0)
    p = successes / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return (centre - half, centre + half)


def run_episode(task: SiegeTask, ctrl: TraditionalController, seed: int) -> dict:
    task.reset(seed)
    ctrl.reset()
    while True:
        result = task.step(ctrl.commands(task.state()))
        if result.terminated or result.truncated:
            return result.info["episode"]


def evaluate(
    backend: str,
    seeds: range,
    scenarios: str = "random",
    n_pursuers: int = 3,
    **gains: object,
) -> dict:
    """Run the controller on ``seeds`` and summarise (docs/design.md section 1's metric definitions)."""
    config = task_overrides(TaskConfig(), {"scenarios": scenarios, "n_pursuers": n_pursuers})
    task = SiegeTask(config, backend)
    ctrl = TraditionalController(config, **gains)
    episodes = [run_episode(task, ctrl, seed) for seed in seeds]
    counts = collections.Counter(e["outcome"] for e in episodes)
    wins = [e for e in episodes if e["success"]]
    formed = [e["formation_time_s"] for e in episodes if e["formation_time_s"] is not None]
    return {
        "backend": backend,
        "episodes": len(episodes),
        "success_rate": len(wins) / len(episodes),
        "success_rate_ci95": wilson(len(wins), len(episodes)),
        "capture_time_s": float(np.mean([e["capture_time_s"] for e in wins])) if wins else None,
        "formation_time_s": float(np.mean(formed)) if formed else None,
        "formation_episodes": len(formed),
        "path_length_m": float(np.mean([np.mean(e["path_length_m"]) for e in episodes])),
        "path_length_success_m": float(np.mean([np.mean(e["path_length_m"]) for e in wins]))
        if wins
        else None,
        "outcomes": {name: counts.get(name, 0) for name in OUTCOMES},
        "per_episode": episodes,
    }


def _parse_value(text: str) -> object:
    if text.lower() == "none":
        return None
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--backend", choices=["kinematic", "mujoco", "both"], default="kinematic")
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--start-seed", type=int, default=0)
    parser.add_argument("--scenarios", default="random")
    parser.add_argument("--n-pursuers", type=int, default=3)
    parser.add_argument("--set", action="append", default=[], metavar="GAIN=VALUE")
    parser.add_argument("--json", help="write the summaries (with per-episode rows) here")
    parser.add_argument("--failures", action="store_true", help="list the seeds that failed")
    args = parser.parse_args(argv)
    gains = {}
    for item in args.set:
        key, _, value = item.partition("=")
        gains[key.strip()] = _parse_value(value.strip())
    backends = ["kinematic", "mujoco"] if args.backend == "both" else [args.backend]
    seeds = range(args.start_seed, args.start_seed + args.episodes)
    summaries = []
    for backend in backends:
        start = time.perf_counter()
        s = evaluate(backend, seeds, args.scenarios, args.n_pursuers, **gains)
        elapsed = time.perf_counter() - start
        lo, hi = s["success_rate_ci95"]

        def fmt(x: float | None) -> str:
            return "n/a" if x is None else f"{x:.2f}"

        print(
            f"{backend:9s} n={s['episodes']} success={s['success_rate']:.0%} [{lo:.0%}, {hi:.0%}] "
            f"capture_time={fmt(s['capture_time_s'])}s "
            f"formation_time={fmt(s['formation_time_s'])}s ({s['formation_episodes']} eps) "
            f"path={s['path_length_m']:.2f}m (successes {fmt(s['path_length_success_m'])}m) "
            f"outcomes={s['outcomes']} ({elapsed:.0f}s)"
        )
        if args.failures:
            failed = [(e["seed"], e["outcome"]) for e in s["per_episode"] if not e["success"]]
            print("  failures:", failed)
        summaries.append(s)
    if args.json:
        with open(args.json, "w") as handle:
            json.dump({"gains": gains, "summaries": summaries}, handle, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
