"""Training throughput: env steps/s of the registered algorithms on the MuJoCo env, side by side,
with one env (``n_envs`` = 1, the shipped runs) and with batched worlds (``n_envs`` > 1).

Each algorithm learns the same number of steps after its random warm-up (learning_starts), with
the hyperparameters of its baselines/*.toml file and ``n_envs`` changed; the script prints env
steps/s for each, the ratio of attn_sac to plain SAC and the speed-up of each ``n_envs`` over 1.
``n_envs`` > 1 keeps the config's updates per env step (``run.sb3_update_schedule``);
``--per-vec-step`` also times SB3's plain reading of the config (train_freq and gradient_steps per
vec-env step: ``n_envs`` times fewer updates per env step) for comparison. Rounds alternate the
cases because the machine is noisy.

    python benchmarks/bench_train.py [--steps 3000] [--rounds 2] [--threads 1] [--n-envs 1,8]
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time

import torch

from siege_mj import algorithms
from siege_mj.config import load_train_config
from siege_mj.training.run import build_model, make_vec_env, sb3_update_schedule


def steps_per_second(
    algo: str, steps: int, threads: int, n_envs: int = 1, per_vec_step: bool = False
) -> float:
    """Env steps/s of ``algo`` learning ``steps`` steps on ``n_envs`` MuJoCo worlds after its
    warm-up; ``per_vec_step``: SB3 gets the config's train_freq/gradient_steps unchanged."""
    train, task = load_train_config(algorithms.get(algo).baseline_config)
    train = dataclasses.replace(
        train, learning_starts=1000, demo_transitions=0, n_envs=n_envs, torch_threads=threads
    )
    torch.set_num_threads(threads)
    vec_env = make_vec_env(train, task, seed=0, run_dir=None)
    if per_vec_step:
        model = algorithms.get(algo).build(train, task, vec_env, 0, None)
    else:
        model = build_model(train, task, vec_env, seed=0, tensorboard_dir=None)
    model.learn(total_timesteps=train.hp.learning_starts)  # warm-up: random actions, no updates
    start_steps = model.num_timesteps
    start = time.perf_counter()
    model.learn(total_timesteps=steps, reset_num_timesteps=False)
    return (model.num_timesteps - start_steps) / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=3000)
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--threads", type=int, default=1, help="torch (and MuJoCo) threads")
    parser.add_argument(
        "--algos", default=",".join(algorithms.names()), help="registered algorithms (default: all)"
    )
    parser.add_argument("--n-envs", default="1", help="comma-separated world counts, e.g. 1,8")
    parser.add_argument(
        "--per-vec-step",
        action="store_true",
        help="also time n_envs > 1 with SB3's per-vec-step train_freq/gradient_steps",
    )
    args = parser.parse_args()
    counts = [int(n) for n in args.n_envs.split(",")]
    cases = [(algo, n, False) for algo in args.algos.split(",") for n in counts]
    if args.per_vec_step:
        cases += [(algo, n, True) for algo, n, _ in cases if n > 1]
    results: dict[tuple[str, int, bool], list[float]] = {case: [] for case in cases}
    for _ in range(args.rounds):
        for case in results:
            results[case].append(steps_per_second(case[0], args.steps, args.threads, *case[1:]))
    print(
        f"env steps/s while learning (MuJoCo env, {args.steps} steps after a 1000-step warm-up, "
        f"median of {args.rounds}, {args.threads} torch/MuJoCo thread(s)):"
    )
    medians = {case: statistics.median(v) for case, v in results.items()}
    for (algo, n, raw), value in medians.items():
        train = dataclasses.replace(
            load_train_config(algorithms.get(algo).baseline_config)[0], n_envs=n
        )
        freq, grad = (
            (train.hp.train_freq, train.hp.gradient_steps) if raw else sb3_update_schedule(train)
        )
        schedule = f"SB3 train_freq {freq} x {n} env steps, {grad} gradient step(s)"
        speedup = value / medians[(algo, 1, False)] if (algo, 1, False) in medians else None
        print(
            f"  {algo:9s} n_envs={n:<4d} {value:7.1f}"
            + (f"  x{speedup:.2f}" if speedup is not None and n > 1 else "       ")
            + f"   [{schedule}]   (rounds: {', '.join(f'{v:.0f}' for v in results[(algo, n, raw)])})"
        )
    if ("attn_sac", 1, False) in medians and ("sac", 1, False) in medians:
        ratio = medians[("sac", 1, False)] / medians[("attn_sac", 1, False)]
        print(f"attn_sac costs {ratio:.2f}x plain SAC per env step (n_envs = 1)")


if __name__ == "__main__":
    main()
