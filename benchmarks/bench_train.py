"""Training throughput: env steps/s of attn_sac, sac and td3 on the MuJoCo env, side by side.

Each algorithm learns the same number of steps after its random warm-up (learning_starts), with
the hyperparameters of its baselines/*.toml file; the script prints env steps/s for each and the
ratio of attn_sac to plain SAC. Rounds alternate the algorithms because the machine is noisy.

    python benchmarks/bench_train.py [--steps 3000] [--rounds 2] [--threads 1]
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time

import torch

from siege_mj import algorithms
from siege_mj.config import load_train_config
from siege_mj.training.run import build_model, make_vec_env


def steps_per_second(algo: str, steps: int, threads: int) -> float:
    train, task = load_train_config(algorithms.get(algo).baseline_config)
    train = dataclasses.replace(train, learning_starts=1000, demo_transitions=0)
    torch.set_num_threads(threads)
    model = build_model(
        train, task, make_vec_env(train, task, seed=0, run_dir=None), seed=0, tensorboard_dir=None
    )
    model.learn(total_timesteps=train.learning_starts)  # warm-up: random actions, no updates
    start = time.perf_counter()
    model.learn(total_timesteps=steps, reset_num_timesteps=False)
    return steps / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=3000)
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--threads", type=int, default=1, help="torch threads for the learner")
    parser.add_argument(
        "--algos", default=",".join(algorithms.names()), help="registered algorithms (default: all)"
    )
    args = parser.parse_args()
    results: dict[str, list[float]] = {algo: [] for algo in args.algos.split(",")}
    for _ in range(args.rounds):
        for algo in results:
            results[algo].append(steps_per_second(algo, args.steps, args.threads))
    print(
        f"env steps/s while learning (MuJoCo env, {args.steps} steps, median of {args.rounds}, {args.threads} torch thread(s)):"
    )
    medians = {algo: statistics.median(v) for algo, v in results.items()}
    for algo, value in medians.items():
        print(
            f"  {algo:9s} {value:7.1f}   (rounds: {', '.join(f'{v:.0f}' for v in results[algo])})"
        )
    if {"attn_sac", "sac"} <= set(medians):
        print(f"attn_sac costs {medians['sac'] / medians['attn_sac']:.2f}x plain SAC per env step")


if __name__ == "__main__":
    main()
