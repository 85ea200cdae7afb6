"""Atomic, verified training checkpoints under ``checkpoints/``: ``model.zip``, ``replay_buffer.pkl``
(off-policy algorithms),
``run_state.pkl`` (random generators and the envs' running episodes,
:mod:`siege_mj.training.resume_state`) and ``state.json`` (counters, wall time, evaluation history,
checksums), written into a temporary folder and renamed, so a checkpoint is either complete or
absent.

Folders sort in the run's order: ``pre_<phase>_<k>`` for the phases before RL (demonstrations,
behaviour cloning, critic warm-up), then ``step_<N>`` for RL step N.
"""

from __future__ import annotations

import json
import os
import pickle
import shutil
from pathlib import Path
from typing import Any

from siege_mj.files import sha256_file

KEEP_CHECKPOINTS = 2
REQUIRED_FILES = ("model.zip", "replay_buffer.pkl")
REQUIRED_KEYS = (
    "num_timesteps",
    "sha256",
    "wall_s",
    "eval_history",
    "best_success",
    "last_eval_step",
)


class CheckpointError(RuntimeError):
    """A checkpoint is missing, truncated or corrupt."""


def checkpoint_folders(run_dir: Path) -> list[Path]:
    """Every checkpoint folder of the run, oldest first (valid or not; temporary ones excluded)."""
    root = run_dir / "checkpoints"
    return sorted([*root.glob("pre_*"), *root.glob("step_*")], key=lambda p: p.name)


def write_checkpoint(
    run_dir: Path,
    model: Any,
    state: dict[str, Any],
    name: str | None = None,
    run_state: dict[str, Any] | None = None,
) -> Path:
    """Write model, replay buffer, ``run_state`` and ``state`` into ``checkpoints/<name>``
    (default ``step_<N>``) atomically, then prune to the newest ``KEEP_CHECKPOINTS`` valid ones."""
    step = int(model.num_timesteps)
    root = run_dir / "checkpoints"
    name = name or f"step_{step:09d}"
    final = root / name
    tmp = root / f".tmp_{name}"
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    model.save(tmp / "model.zip")
    files = list(REQUIRED_FILES)
    if hasattr(model, "save_replay_buffer"):
        model.save_replay_buffer(tmp / "replay_buffer.pkl")
    else:  # on-policy (PPO): nothing to replay
        files.remove("replay_buffer.pkl")
        state = {**state, "replay_buffer": False}
    if run_state is not None:
        with open(tmp / "run_state.pkl", "wb") as handle:
            pickle.dump(run_state, handle, protocol=pickle.HIGHEST_PROTOCOL)
        files.append("run_state.pkl")
    state = {**state, "num_timesteps": step}
    state["sha256"] = {file: sha256_file(tmp / file) for file in files}
    (tmp / "state.json").write_text(json.dumps(state, indent=1))
    if final.exists():
        shutil.rmtree(final)
    os.replace(tmp, final)
    prune(run_dir, final)
    return final


def prune(run_dir: Path, newest: Path) -> None:
    """Delete valid checkpoints older than the newest ``KEEP_CHECKPOINTS`` valid ones.

    Only folders that verify count and only those are deleted: an empty or corrupt folder is left
    alone (``latest_valid_checkpoint`` skips it) and can never make a good checkpoint go.
    """
    kept = 0
    for path in reversed(checkpoint_folders(run_dir)):
        if path.name > newest.name:
            continue  # newer than what was just written (an abandoned timeline): not ours to judge
        try:
            verify_checkpoint(path)
        except CheckpointError:
            continue
        kept += 1
        if kept > KEEP_CHECKPOINTS:
            shutil.rmtree(path, ignore_errors=True)


def verify_checkpoint(path: Path) -> dict[str, Any]:
    """The checkpoint's state, after checking that its files exist and match their checksums."""
    state_file = path / "state.json"
    try:
        state = json.loads(state_file.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise CheckpointError(f"{state_file} is missing or unreadable ({err})") from None
    if not isinstance(state, dict):
        raise CheckpointError(f"{state_file}: expected a JSON object, got {type(state).__name__}")
    missing = [key for key in REQUIRED_KEYS if key not in state]
    if missing:
        raise CheckpointError(f"{state_file}: missing key(s) {', '.join(missing)}")
    digests = state["sha256"]
    required = ("model.zip",) if state.get("replay_buffer") is False else REQUIRED_FILES
    if not isinstance(digests, dict) or any(name not in digests for name in required):
        raise CheckpointError(f"{state_file}: 'sha256' must list {', '.join(required)}")
    for name, digest in digests.items():
        file = path / name
        if not file.exists():
            raise CheckpointError(f"{path}: {name} is missing")
        if sha256_file(file) != digest:
            raise CheckpointError(f"{path}: {name} is truncated or corrupt (checksum mismatch)")
    return state


def load_run_state(path: Path) -> dict[str, Any] | None:
    """``run_state.pkl`` of a verified checkpoint (None for checkpoints written before it existed).

    A pickle, like SB3's replay buffer: only load run folders you made yourself."""
    file = path / "run_state.pkl"
    if not file.exists():
        return None
    with open(file, "rb") as handle:
        return pickle.load(handle)


def latest_valid_checkpoint(run_dir: Path, warn: Any = print) -> tuple[Path, dict[str, Any]] | None:
    """The newest checkpoint that verifies; a corrupt newer one is reported through ``warn``."""
    for path in reversed(checkpoint_folders(run_dir)):
        try:
            return path, verify_checkpoint(path)
        except CheckpointError as err:
            warn(f"warning: skipping checkpoint: {err}")
    return None
