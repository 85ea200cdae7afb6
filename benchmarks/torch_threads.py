"""Wall and CPU time of evaluating a torch policy at 1 and 2 torch threads, alone and beside a
busy core.

Why ``make test``'s workers set ``OMP_NUM_THREADS`` (tests/conftest.py): torch's OpenMP threads
spin while they wait, so beside another busy process two of them cost far more than one.

    python benchmarks/torch_threads.py > results/perf/torch_threads.txt
"""

from __future__ import annotations

import argparse
import multiprocessing
import time

import torch

from siege_mj.config import TaskConfig
from siege_mj.evaluation.runner import evaluate


def spin(seconds: float) -> None:
    end = time.perf_counter() + seconds
    while time.perf_counter() < end:
        pass


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--policy", default="team_ppo")
    parser.add_argument("--n-pursuers", type=int, default=6)
    args = parser.parse_args()
    task = TaskConfig(scenarios="random", n_pursuers=args.n_pursuers)
    print(
        f"{args.policy} at n = {args.n_pursuers}, {args.episodes} MuJoCo episodes "
        "(1 simulation thread), seconds"
    )
    print(f"{'torch threads':>13} {'beside':<10} {'wall':>6} {'cpu':>6} {'success':>8}")
    for busy in (False, True):
        for threads in (1, 2):
            torch.set_num_threads(threads)
            other = multiprocessing.Process(target=spin, args=(600.0,)) if busy else None
            if other is not None:
                other.start()
            wall, cpu = time.perf_counter(), time.process_time()
            result = evaluate(
                args.policy, task, "mujoco", range(args.episodes), nthread=1, progress=False
            )
            wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
            if other is not None:
                other.terminate()
                other.join()
            success = result.summary["success_rate"]
            print(
                f"{threads:>13} {'busy core' if busy else 'nothing':<10} {wall:6.1f} {cpu:6.1f} "
                f"{success:8.0%}"
            )


if __name__ == "__main__":
    main()
