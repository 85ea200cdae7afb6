"""BenchMARL's MAPPO on siege_mj.integrations.benchmarl's task, a few iterations on CPU (run by
scripts/client_checks.sh in its BenchMARL venv).

The experiment is BenchMARL's own (its YAML defaults for MAPPO, the MLP and the experiment), cut
to a few small iterations; a BenchMARL callback counts what each iteration collected and trained:
frames, ended episodes, their capture rate and mean return, and the losses.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import math
import sys
import tempfile
import time
from typing import Any

from benchmarl.algorithms import MappoConfig
from benchmarl.experiment import Experiment, ExperimentConfig
from benchmarl.experiment.callback import Callback
from benchmarl.models.mlp import MlpConfig

from siege_mj.integrations.benchmarl import SiegeTask
from siege_mj.integrations.torchrl_marl import GROUP, episode_outcomes


class Measure(Callback):
    """What each iteration collected (on_batch_collected) and trained (on_train_end)."""

    def __init__(self) -> None:
        super().__init__()
        self.iterations: list[dict[str, Any]] = []

    def on_batch_collected(self, batch: Any) -> None:
        done = batch.get(("next", "done")).squeeze(-1)
        returns = batch.get(("next", GROUP, "episode_reward"))[done]  # (episodes, agents, 1)
        self.iterations.append(
            {
                "frames": batch.numel(),
                **episode_outcomes(batch),
                "mean_episode_return_per_pursuer": float(returns.mean()) if done.any() else None,
            }
        )

    def on_train_end(self, training_td: Any, group: str) -> None:
        losses = {
            key: float(training_td.get(key).mean())
            for key in training_td.keys()  # noqa: SIM118 (iterating a TensorDict walks its batch)
            if isinstance(key, str) and key.startswith("loss_")
        }
        self.iterations[-1]["losses"] = losses


def main() -> int:
    """Train; exit 1 unless every iteration ran, ended episodes and gave finite losses."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, default=3)
    parser.add_argument("--task", default="RANDOM3", help="a SiegeTask member")
    args = parser.parse_args()

    task = SiegeTask[args.task].get_task()
    # The kinematic twin and 100-step episodes: several episodes end in each small iteration.
    task.config.update(backend="kinematic", max_cycles=100)
    experiment_config = ExperimentConfig.get_from_yaml()
    frames = 1000
    experiment_config.max_n_iters = args.iterations
    experiment_config.max_n_frames = None
    experiment_config.on_policy_collected_frames_per_batch = frames
    experiment_config.on_policy_n_envs_per_worker = 5
    experiment_config.on_policy_n_minibatch_iters = 2
    experiment_config.on_policy_minibatch_size = 250
    experiment_config.evaluation = True
    experiment_config.evaluation_interval = frames * args.iterations
    experiment_config.evaluation_episodes = 2
    experiment_config.render = False
    experiment_config.loggers = []
    experiment_config.create_json = True
    measure = Measure()
    with tempfile.TemporaryDirectory() as folder:
        experiment_config.save_folder = folder
        experiment = Experiment(
            task=task,
            algorithm_config=MappoConfig.get_from_yaml(),
            model_config=MlpConfig.get_from_yaml(),
            critic_model_config=MlpConfig.get_from_yaml(),
            seed=0,
            config=experiment_config,
            callbacks=[measure],
        )
        start = time.perf_counter()
        experiment.run()
        seconds = time.perf_counter() - start
    print(f"torchvision installed: {importlib.util.find_spec('torchvision') is not None}")
    print(f"task: {task}")
    print(f"group_map: {experiment.group_map}")
    print(f"critic reads the global state: {experiment.state_spec is not None}")
    for k, row in enumerate(measure.iterations):
        print(f"iteration {k}: {json.dumps(row)}")
    print(
        json.dumps(
            {
                "iterations": experiment.n_iters_performed,
                "total_frames": experiment.total_frames,
                "episodes": sum(row.get("episodes", 0) for row in measure.iterations),
                "run_seconds": round(seconds, 1),
            }
        )
    )
    losses = [v for row in measure.iterations for v in row.get("losses", {}).values()]
    ok = (
        experiment.n_iters_performed == args.iterations == len(measure.iterations)
        and experiment.total_frames == frames * args.iterations
        and all("episodes" in row for row in measure.iterations)
        and bool(losses)
        and all(math.isfinite(v) for v in losses)
    )
    print("benchmarl check:", "ok" if ok else "FAILED")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
