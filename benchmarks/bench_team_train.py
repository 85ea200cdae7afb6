"""Training throughput of the team algorithms, side by side in one process (issue 15's cost table).

Each of ``--algos`` trains from its ``baselines/ALGO.toml`` (periodic evaluation and checkpoints
pushed past the budget) for ``--steps`` of its own steps in a temporary folder, and the script
prints world steps/s and agent steps/s (a world of n pursuers makes n agent steps; team_ppo counts
agent steps, team_sac world steps). Run it on a quiet machine: the two share nothing but the CPU.

    python benchmarks/bench_team_train.py [--algos team_ppo,team_sac] [--ppo-steps 200000]
        [--sac-steps 4000]
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
import time
from pathlib import Path

from siege_mj.config import load_train_config
from siege_mj.training.registry import training_run
from siege_mj.training.run import baseline_config_path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--algos", default="team_ppo,team_sac")
    parser.add_argument("--ppo-steps", type=int, default=200_000, help="agent steps")
    parser.add_argument("--sac-steps", type=int, default=4_000, help="world steps")
    args = parser.parse_args()
    print("| algorithm | steps counted | steps | wall s | world steps/s | agent steps/s |")
    print("|:---|:---|---:|---:|---:|---:|")
    for algo in args.algos.split(","):
        train, task = load_train_config(baseline_config_path(algo))
        steps = args.ppo_steps if algo == "team_ppo" else args.sac_steps
        sizes = train.hp.team_sizes or (task.n_pursuers,)
        mean_n = sum(sizes) / len(sizes)  # every size has n_envs worlds
        train = dataclasses.replace(
            train,
            total_steps=steps,
            eval_every_steps=10 * steps,
            checkpoint_every_steps=10 * steps,
        )
        with tempfile.TemporaryDirectory() as folder:
            run = training_run(train, task, Path(folder) / "run", 0, False, lambda _: None)
            started = time.perf_counter()
            model = run.run(False)
            wall = time.perf_counter() - started
        done = int(model.num_timesteps)
        agent = done if algo == "team_ppo" else done * mean_n
        print(
            f"| {algo} | {'agent' if algo == 'team_ppo' else 'world'} | {done} | {wall:.0f} | "
            f"{agent / mean_n / wall:,.0f} | {agent / wall:,.0f} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
