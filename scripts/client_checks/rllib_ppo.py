"""RLlib PPO on siege-mj with one remote env runner (run by scripts/client_checks.sh in its RLlib venv).

The env is named by its module-prefixed id, so the driver never imports siege_mj and the runner
process imports it itself (the remote-runner row of issue 30). RLlib makes the runner's envs with
``gym.make_vec(id, num_envs, vectorization_mode=..., **env_config)``; the check runs
``gym_env_vectorize_mode="vector_entry_point"`` (our batched worlds) with
``autoreset_mode=NEXT_STEP`` through ``env_config``, the mode RLlib assumes, and then with
SAME_STEP, the vector env's default, for comparison. Each episode's length as RLlib counts it
(``len`` over its chunks, what its ``episode_len_mean`` averages) is compared with the env's own
count of the steps it played (``siege_steps``, in the info of the episode's last step).
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ENV_ID = "siege_mj:siege_mj/SiegeKinematic-v1"


def episode_recorder(path: str) -> Any:
    """An ``on_episode_end`` callback appending each episode's lengths to the file ``path`` (it runs
    in the env runner's process: a file is how its records reach the driver)."""

    def on_episode_end(*, episode: Any, prev_episode_chunks: Any = None, **_: Any) -> None:
        chunks = [*(prev_episode_chunks or []), episode]
        first, last = chunks[0].get_infos(0), episode.get_infos(-1)
        final = last.get("final_info", last)  # same-step mode: the step's info is the reset's
        record = {
            "rllib_length": sum(len(chunk) for chunk in chunks),
            "env_steps": int(final["siege_steps"]),
            "first_info_steps": int(first["siege_steps"]),
            "success": bool(final["is_success"]),
            "return": float(sum(chunk.get_return() for chunk in chunks)),
        }
        with open(path, "a") as out:
            out.write(json.dumps(record) + "\n")

    return on_episode_end


def train(mode: str, iterations: int, records: Path) -> dict[str, Any]:
    """PPO for ``iterations`` iterations with ``autoreset_mode=mode``; what it measured."""
    from ray.rllib.algorithms.ppo import PPOConfig

    config = (
        PPOConfig()
        .environment(ENV_ID, env_config={"autoreset_mode": mode, "max_steps": 40})
        .env_runners(
            num_env_runners=1,
            num_envs_per_env_runner=4,
            gym_env_vectorize_mode="vector_entry_point",
            rollout_fragment_length=100,
        )
        .training(train_batch_size_per_learner=400, minibatch_size=100, num_epochs=2)
        .callbacks(on_episode_end=episode_recorder(str(records)))
        .debugging(seed=0)
    )
    algo = config.build_algo()
    start = time.perf_counter()
    results = [algo.train() for _ in range(iterations)]
    seconds = time.perf_counter() - start
    algo.stop()
    runners = results[-1]["env_runners"]
    episodes = [json.loads(line) for line in records.read_text().splitlines()]
    short = [e for e in episodes if e["rllib_length"] != e["env_steps"]]
    return {
        "autoreset_mode": mode,
        "iterations": len(results),
        "env_steps_sampled": int(runners["num_env_steps_sampled_lifetime"]),
        "episodes": len(episodes),
        "episodes_whose_rllib_length_differs_from_env_steps": len(short),
        "differences": sorted({e["rllib_length"] - e["env_steps"] for e in episodes}),
        "episodes_whose_first_info_is_not_the_reset": sum(
            e["first_info_steps"] != 0 for e in episodes
        ),
        "mean_length_rllib": sum(e["rllib_length"] for e in episodes) / max(len(episodes), 1),
        "mean_length_env": sum(e["env_steps"] for e in episodes) / max(len(episodes), 1),
        "rllib_episode_len_mean_last_iteration": float(runners["episode_len_mean"]),
        "rllib_episode_return_mean_last_iteration": float(runners["episode_return_mean"]),
        "success_rate": sum(e["success"] for e in episodes) / max(len(episodes), 1),
        "train_seconds": round(seconds, 1),
    }


def main() -> int:
    """Both modes; exit 1 unless NEXT_STEP's lengths all match and the driver never imported us."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, default=3)
    args = parser.parse_args()
    import ray

    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, logging_level=logging.ERROR)
    measured = {}
    with tempfile.TemporaryDirectory() as folder:
        for mode in ("NextStep", "SameStep"):
            measured[mode] = train(mode, args.iterations, Path(folder) / f"{mode}.jsonl")
            print(json.dumps(measured[mode]), flush=True)
    ray.shutdown()
    driver_imported = "siege_mj" in sys.modules
    print(json.dumps({"driver_imported_siege_mj": driver_imported}))
    nxt = measured["NextStep"]
    ok = (
        not driver_imported
        and nxt["iterations"] == args.iterations
        and nxt["episodes"] > 0
        and nxt["episodes_whose_rllib_length_differs_from_env_steps"] == 0
    )
    print("rllib check:", "ok" if ok else "FAILED")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
