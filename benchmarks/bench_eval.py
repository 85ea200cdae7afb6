"""Wall time of a 100-episode evaluation in MuJoCo (issue 5's target: <= 30 s on the 2-core machine).

Times exactly ``evaluate("traditional", TaskConfig(scenarios="random"), "mujoco", range(100),
progress=False)`` (the one-env loop of ``siege-mj eval``), then the same for every shipped learned
policy (``baselines/checkpoints/*.policy.pt``) and every checkpoint path given on the command line;
learned policies that are not shipped are skipped. The machine's load average is printed beside the
numbers, because they scale with it.

    python benchmarks/bench_eval.py [CHECKPOINT ...] [--episodes 100] [--backend mujoco]
"""

from __future__ import annotations

import argparse
import os
import time

from siege_mj.config import TaskConfig
from siege_mj.evaluation.policies import SHIPPED_POLICIES, resolve_policy
from siege_mj.evaluation.runner import evaluate

TARGET_S = 30.0


def time_eval(policy_name: str, episodes: int, backend: str) -> tuple[float, dict]:
    task = TaskConfig(scenarios="random")
    policy = resolve_policy(policy_name, task)  # loading a checkpoint is not evaluation time
    started = time.perf_counter()
    result = evaluate(
        policy, task, backend, range(episodes), progress=False, policy_name=policy_name
    )
    return time.perf_counter() - started, result.summary


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "checkpoints", nargs="*", help="extra checkpoints (SB3 .zip or .policy.pt) to time"
    )
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--backend", choices=("mujoco", "kinematic"), default="mujoco")
    args = parser.parse_args()

    load = os.getloadavg()
    print(
        f"{os.cpu_count()} CPU(s), load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} "
        f"(1/5/15 min); {args.episodes} episodes, random scenarios, {args.backend} backend"
    )
    names = ["traditional", *sorted(SHIPPED_POLICIES), *args.checkpoints]
    if not SHIPPED_POLICIES:
        print(
            "no shipped learned policy (baselines/checkpoints/*.policy.pt): none timed but the paths given"
        )
    for name in names:
        wall, summary = time_eval(name, args.episodes, args.backend)
        steps = summary["episodes"]
        verdict = "ok" if wall <= TARGET_S * args.episodes / 100 else "SLOWER THAN TARGET"
        print(
            f"{name}: {wall:.1f} s for {steps} episodes ({wall / steps * 1000:.0f} ms/episode), "
            f"success {summary['success_rate']:.0%}  [{verdict}: target {TARGET_S:.0f} s per 100]"
        )
    print(f"load average now {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
