"""Tiny training runs of every algorithm, and a hash of each run's final weights: a refactor of the
training code that changes no run leaves every line of this output as it was.

Eight runs on the kinematic twin, seed 0, each a few hundred to 1,200 steps: team_ppo, mappo (on
NoisySensing), sac with every off-policy aid on (demonstrations, behaviour cloning, critic warm-up,
the BC term, a curriculum), sac on 4 batched worlds, td3, attn_sac, team_sac, and sac pre-trained
on the twin then moved to MuJoCo. Each line: the run, the first 16 hex digits of the sha256 of its
final weights (every tensor in name order), its evaluation history.

python benchmarks/tiny_run_hashes.py RUN_FOLDER > results/layout/tiny_run_hashes.txt
"""

from __future__ import annotations

import argparse
import hashlib
import json
from pathlib import Path
from typing import Any

from siege_mj.config import TaskConfig, TrainConfig

TEAM = {
    "backend": "kinematic", "total_steps": 1200, "n_envs": 2, "team_sizes": (3,), "n_steps": 32,
    "batch_size": 96, "net_arch": (64,), "ent_coef": 0.0, "eval_every_steps": 600,
    "eval_episodes": 2, "checkpoint_every_steps": 600, "torch_threads": 1,
}  # fmt: skip
OFF = {
    "backend": "kinematic", "total_steps": 900, "learning_starts": 200, "batch_size": 64,
    "buffer_size": 5000, "net_arch": (32, 32), "eval_every_steps": 450, "eval_episodes": 2,
    "checkpoint_every_steps": 300, "torch_threads": 1,
}  # fmt: skip
AIDS = {
    "demo_transitions": 300, "bc_pretrain_steps": 50, "critic_warmup_steps": 30, "bc_weight": 0.5,
    "curriculum_steps": 2000,
}  # fmt: skip
# (name, algo, named task or None for the defaults, [train] settings)
RUNS: tuple[tuple[str, str, str | None, dict[str, Any]], ...] = (
    ("team_ppo", "team_ppo", None, TEAM),
    ("mappo", "mappo", "NoisySensing", TEAM),
    ("sac", "sac", None, {**OFF, **AIDS}),
    ("sac_n4", "sac", None, {**OFF, "n_envs": 4}),
    ("td3", "td3", None, OFF),
    ("attn_sac", "attn_sac", None, {**OFF, "net_arch": (32,)}),
    ("team_sac", "team_sac", None, {**OFF, "n_envs": 2, "team_sizes": (3,)}),
    (
        "sac_pk",
        "sac",
        None,
        {**OFF, "pretrain_kinematic_steps": 300, "backend": "mujoco", "total_steps": 600},
    ),
)


def weights_hash(run_dir: Path, algo: str) -> str:
    """sha256 (16 hex digits) of the final weights: the shared actor, or the SB3 policy."""
    import torch

    from siege_mj import algorithms

    if (run_dir / "final.agent.pt").exists():
        state = torch.load(run_dir / "final.agent.pt")
    else:
        model = algorithms.get(algo).model_class().load(run_dir / "final_model.zip", device="cpu")
        state = model.policy.state_dict()
    data = b"".join(state[k].numpy().tobytes() for k in sorted(state) if hasattr(state[k], "numpy"))
    return hashlib.sha256(data).hexdigest()[:16]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path, help="a new folder for the run folders")
    args = parser.parse_args(argv)
    from siege_mj.task import suite
    from siege_mj.training.registry import training_run

    for name, algo, task_name, settings in RUNS:
        task = suite.get(task_name).task if task_name else TaskConfig()
        run_dir = args.out / name
        training_run(
            TrainConfig(algo=algo, **settings), task, run_dir, 0, False, lambda _: None
        ).run(False)
        history = json.loads((run_dir / "eval_history.json").read_text())
        successes = [point["success_rate"] for point in history]
        print(f"{name} {weights_hash(run_dir, algo)} eval {successes}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
