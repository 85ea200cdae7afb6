"""When a run's own evaluations first reached a success rate: steps and wall time (issue 15's
"time to 90 %"), from ``eval_history.json`` files of runs that continue one another.

Each ``--runs FILE[@STEP]`` is one stage; a later stage starts from the earlier one's model at
STEP (default: its last evaluation), so the steps and wall time of the earlier stage's last
evaluation at or before STEP are added to the later stage's. For each stage it prints the first evaluation whose mean success over the team
sizes, and the first whose worst team size, reached ``--target``.

    python benchmarks/time_to_target.py --runs results/teams/team_ppo_eval_history.json@6605280
        --runs results/teams/team_ppo_stage2_eval_history.json [--target 0.9]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def first_reaching(history: list[dict], key: str, target: float) -> dict | None:
    """The first evaluation of ``history`` whose ``key`` is at least ``target``, or None."""
    return next((point for point in history if point[key] >= target - 1e-9), None)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--runs", action="append", required=True, help="eval_history.json")
    parser.add_argument("--target", type=float, default=0.9)
    args = parser.parse_args()
    steps_before = wall_before = 0.0
    print(f"first evaluation at >= {args.target:.0%} (steps and minutes since the first stage)\n")
    print("| stage | evaluations | measure | step | wall min | success by n |")
    print("|:---|---:|:---|---:|---:|:---|")
    for stage in args.runs:
        path, _, until = stage.partition("@")
        history = json.loads(Path(path).read_text())
        for key, name in (("success_rate", "mean over n"), ("worst_success_rate", "worst n")):
            point = first_reaching(history, key, args.target)
            if point is None:
                cells = f"{name} | not reached | | best {max(p[key] for p in history):.1%}"
            else:
                sizes = " / ".join(f"{s['success_rate']:.0%}" for s in point["team_sizes"].values())
                cells = (
                    f"{name} | {steps_before + point['step']:,.0f} | "
                    f"{(wall_before + point['wall_s']) / 60:.1f} | {sizes}"
                )
            print(f"| {Path(path).name} | {len(history)} | {cells} |")
        end = history[-1]
        if until:
            matches = [p for p in history if p["step"] <= int(until)]
            if not matches:
                parser.error(f"{path} has no evaluation at or before step {until}")
            end = matches[-1]
        steps_before += end["step"]
        wall_before += end["wall_s"]


if __name__ == "__main__":
    main()
