"""The hard tier's learned baselines: each training seed's policy on its task's test seeds, and the
mean and IQM over seeds with rliable's stratified-bootstrap intervals, beside the shipped policy
they started from and the witness.

The policies are baselines/hard/checkpoints/[ALGO_]TASK_seedS.agent.pt (team_ppo's without the
prefix, ``mappo_`` for mappo's), each the best.agent.pt of

    siege-mj train team_ppo --config baselines/hard/team_ppo_noisy.toml --task TASK --seed S \\
      --out ~/siege-runs/hard/TASK_seedS
    siege-mj train mappo --config baselines/mappo.toml --task TASK --seed S \\
      --out ~/siege-runs/hard/mappo_TASK_seedS

(model selection ran on the eval seeds, 1,000,000 on, never on the test seeds). A task or
algorithm is reported once it has its seeds; ``--tasks`` picks tasks.

    python benchmarks/hard_baselines.py --backend kinematic > results/suite/hard_baselines_kinematic.txt
    python benchmarks/hard_baselines.py --backend mujoco > results/suite/hard_baselines_mujoco.txt
"""

from __future__ import annotations

import argparse
import re
from collections import defaultdict
from pathlib import Path

import numpy as np

from siege_mj.evaluation.aggregate import iqm_and_mean
from siege_mj.evaluation.runner import evaluate
from siege_mj.task import suite

CHECKPOINTS = Path(__file__).resolve().parents[1] / "baselines" / "hard" / "checkpoints"
NAME = re.compile(r"(?:(mappo)_)?(\w+?)_seed(\d+)\.agent\.pt")


def rate(policy: str, named: suite.NamedTask, backend: str) -> float:
    """``policy``'s success on ``named``'s test seeds."""
    result = evaluate(policy, named.task, backend, named.test_seeds, progress=False)
    return float(result.summary["success_rate"])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--backend", choices=("kinematic", "mujoco"), default="kinematic")
    parser.add_argument("--tasks", help="comma-separated task names (default: every one trained)")
    args = parser.parse_args()
    runs: dict[str, dict[str, list[Path]]] = defaultdict(lambda: defaultdict(list))
    for path in sorted(CHECKPOINTS.glob("*_seed*.agent.pt")):
        match = NAME.fullmatch(path.name)
        if match:
            runs[match[2]][match[1] or "team_ppo"].append(path)
    chosen = args.tasks.split(",") if args.tasks else list(runs)
    print(f"hard-tier baselines on the {args.backend} backend: success on the test seeds")
    for task_name in [name for name in suite.names("hard") if name in chosen]:
        named = suite.get(task_name)
        print(f"\n{task_name} (training seeds from the shipped team_ppo)")
        for reference in (named.witness, "team_ppo"):
            print(f"  {reference:<40} {rate(reference, named, args.backend):6.0%}")
        for algo, paths in runs[task_name].items():
            rates = []
            for path in paths:
                rates.append(rate(str(path), named, args.backend))
                print(f"  {algo} {path.name:<{39 - len(algo)}} {rates[-1]:6.0%}")
            stats = iqm_and_mean({algo: np.array(rates)[:, None]})[algo]
            low, high = stats["mean_ci95"]
            print(f"  {algo}: mean over {len(rates)} seeds {stats['mean']:.0%} "
                  f"[{low:.0%}, {high:.0%}]", end="")  # fmt: skip
            low, high = stats["iqm_ci95"]
            print(f"; IQM {stats['iqm']:.0%} [{low:.0%}, {high:.0%}] (rliable, 95 %)")


if __name__ == "__main__":
    main()
