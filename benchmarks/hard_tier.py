"""The hard tier's witness and headroom: every hard task of the suite, its feasibility witness and
the shipped policies, on the task's 100 test seeds.

A hard task needs its witness at >= 90 % (feasible) and the best shipped policy at <= 70 %
(headroom, before any training on the task). Policies that cannot play a task's team size are
listed as such.

    python benchmarks/hard_tier.py --backend kinematic > results/suite/hard_tier_kinematic.txt
    python benchmarks/hard_tier.py --backend mujoco > results/suite/hard_tier_mujoco.txt
"""

from __future__ import annotations

import argparse
import json
import time

from siege_mj.evaluation.policies import PolicyError
from siege_mj.evaluation.runner import evaluate
from siege_mj.task import suite

POLICIES = (
    "traditional",
    "traditional_team",
    "team_bc",
    "team_ppo",
    "attn_sac",
    "sac",
    "td3",
)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--backend", choices=("kinematic", "mujoco"), default="kinematic")
    parser.add_argument("--json", help="also write the rates to this JSON file")
    args = parser.parse_args()
    print(f"hard tier on the {args.backend} backend: success on each task's test seeds [95 % CI]")
    table: dict[str, dict[str, object]] = {}
    for name in suite.names("hard"):
        named = suite.get(name)
        rows: dict[str, object] = {}
        start = time.perf_counter()
        for policy in (named.witness, *POLICIES):
            try:
                result = evaluate(
                    policy, named.task, args.backend, named.test_seeds, progress=False
                )
            except PolicyError as err:
                rows[policy] = f"cannot play: {err}"
                continue
            summary = result.summary
            rows[policy] = {
                "success_rate": summary["success_rate"],
                "success_rate_ci95": summary["success_rate_ci95"],
            }
        shipped = [
            r["success_rate"] for p, r in rows.items() if p != named.witness and isinstance(r, dict)
        ]
        witness = rows[named.witness]
        ok_witness = isinstance(witness, dict) and witness["success_rate"] >= 0.9
        ok_headroom = max(shipped) <= 0.7
        print(
            f"\n{name} (n = {named.n_pursuers}; witness {named.witness}: "
            f"{'feasible' if ok_witness else 'NOT SHOWN FEASIBLE'}; best shipped "
            f"{max(shipped):.0%}: {'headroom' if ok_headroom else 'NO HEADROOM'}; "
            f"{time.perf_counter() - start:.0f} s)"
        )
        for policy, row in rows.items():
            if isinstance(row, dict):
                low, high = row["success_rate_ci95"]
                print(f"  {policy:<18} {row['success_rate']:6.0%}  [{low:.0%}, {high:.0%}]")
            else:
                print(f"  {policy:<18} {row}")
        table[name] = rows
    if args.json:
        with open(args.json, "w") as file:
            json.dump({"backend": args.backend, "tasks": table}, file, indent=1)


if __name__ == "__main__":
    main()
