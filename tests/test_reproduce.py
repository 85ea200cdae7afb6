"""`siege-mj train` reproduces itself: two fresh processes with the same config, seed and one
torch thread write bit-identical weights (attn_sac on MuJoCo with every learning aid of the
shipped config, and team_ppo from a committed start), and another seed does not.

This is what docs/decisions.md ("Reproduction: what trains bit for bit") claims for a short run on
one machine; it says why the shipped checkpoints themselves are not reproduced by today's code.
"""

from __future__ import annotations

import hashlib
import io
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

pytest.importorskip("stable_baselines3")

import torch

ROOT = Path(__file__).resolve().parent.parent

# The shipped attn_sac config's structure (noisy demonstrations, cloning, critic warm-up, the BC
# term, wide starts, the relative observation, periodic evaluation and checkpoints), tiny.
ATTN_SAC = """
[train]
algo = "attn_sac"
total_steps = 160
backend = "mujoco"
buffer_size = 1000
batch_size = 16
ent_coef = 0.01
learning_starts = 40
net_arch = [32, 32]
demo_transitions = 80
demo_action_noise_std = 0.3
bc_pretrain_steps = 10
critic_warmup_steps = 10
bc_weight = 50.0
eval_every_steps = 80
eval_episodes = 1
checkpoint_every_steps = 80
torch_threads = 1

[task]
scenarios = "wide"
observation = "relative"

[task.reward]
kind = "shaped"
"""

# team_ppo as its stages run: mixed team sizes on batched kinematic worlds, from a committed
# clone, a value warm-up first, then PPO.
TEAM_PPO = f"""
[train]
algo = "team_ppo"
total_steps = 1536
backend = "kinematic"
n_envs = 2
team_sizes = [3, 4]
learning_rate = 0.0001
n_steps = 32
batch_size = 112
n_epochs = 2
ent_coef = 0.0
net_arch = [64]
log_std_init = -1.2
init_policy = "{ROOT / "baselines" / "init" / "team_bc_clip.agent.pt"}"
vf_warmup_steps = 224
eval_every_steps = 700
eval_episodes = 2
checkpoint_every_steps = 700
torch_threads = 1

[task]
scenarios = "wide"
"""


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def zip_weights(path: Path) -> str:
    """sha256 over every tensor of the SB3 zip's policy (actor, critics, target critics)."""
    with zipfile.ZipFile(path) as archive:
        state = torch.load(io.BytesIO(archive.read("policy.pth")), weights_only=True)
    digest = hashlib.sha256()
    for key in sorted(state):
        digest.update(key.encode())
        digest.update(state[key].contiguous().numpy().tobytes())
    return digest.hexdigest()


@pytest.mark.slow
def test_fresh_processes_train_bit_identical_weights(tmp_path: Path) -> None:
    (tmp_path / "attn_sac.toml").write_text(ATTN_SAC)
    (tmp_path / "team_ppo.toml").write_text(TEAM_PPO)
    runs = {
        "attn_a": ("attn_sac", "0"),
        "attn_b": ("attn_sac", "0"),
        "attn_seed1": ("attn_sac", "1"),
        "team_a": ("team_ppo", "0"),
        "team_b": ("team_ppo", "0"),
    }
    env = dict(os.environ, MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))

    def command(name: str, algo: str, seed: str) -> list[str]:
        config = str(tmp_path / f"{algo}.toml")
        out = str(tmp_path / name)
        train = [sys.executable, "-m", "siege_mj.cli", "train", algo, "--config", config]
        return [*train, "--seed", seed, "--out", out, "--no-progress"]

    started = {
        name: subprocess.Popen(
            command(name, algo, seed),
            cwd=tmp_path,
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        )
        for name, (algo, seed) in runs.items()
    }
    for name, process in started.items():
        output, _ = process.communicate(timeout=600)
        assert process.returncode == 0, f"{name}:\n{output}"
    out = {name: tmp_path / name for name in runs}
    for kind in ("best.policy.pt", "final.policy.pt"):
        assert sha256(out["attn_a"] / kind) == sha256(out["attn_b"] / kind), kind
    assert zip_weights(out["attn_a"] / "final_model.zip") == zip_weights(
        out["attn_b"] / "final_model.zip"
    )
    assert zip_weights(out["attn_a"] / "final_model.zip") != zip_weights(
        out["attn_seed1"] / "final_model.zip"
    )
    for kind in ("best.agent.pt", "final.agent.pt"):
        assert sha256(out["team_a"] / kind) == sha256(out["team_b"] / kind), kind
    assert zip_weights(out["team_a"] / "final_model.zip") == zip_weights(
        out["team_b"] / "final_model.zip"
    )
