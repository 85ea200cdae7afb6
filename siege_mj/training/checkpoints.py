"""Atomic, verified training checkpoints: ``checkpoints/step_<N>/`` with ``model.zip``,
``replay_buffer.pkl`` and ``state.json`` (counters, wall time, evaluation history, checksums),
written into a temporary folder and renamed, so a checkpoint is either complete or absent."""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path
from typing import Any

from siege_mj.files import sha256_file

KEEP_CHECKPOINTS = 2


class CheckpointError(RuntimeError):
    """A checkpoint is missing, truncated or corrupt."""


def write_checkpoint(run_dir: Path, model: Any, state: dict[str, Any]) -> Path:
    """Write model, replay buffer and state into ``checkpoints/step_<N>`` atomically."""
    step = int(model.num_timesteps)
    root = run_dir / "checkpoints"
    final = root / f"step_{step:09d}"
    tmp = root / f".tmp_step_{step:09d}"
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    model.save(tmp / "model.zip")
    model.save_replay_buffer(tmp / "replay_buffer.pkl")
    state = {**state, "num_timesteps": step}
    state["sha256"] = {name: sha256_file(tmp / name) for name in ("model.zip", "replay_buffer.pkl")}
    (tmp / "state.json").write_text(json.dumps(state, indent=1))
    if final.exists():
        shutil.rmtree(final)
    os.replace(tmp, final)
    for old in sorted(root.glob("step_*"))[:-KEEP_CHECKPOINTS]:
        shutil.rmtree(old, ignore_errors=True)
    return final


def verify_checkpoint(path: Path) -> dict[str, Any]:
    """The checkpoint's state, after checking that its files exist and match their checksums."""
    try:
        state = json.loads((path / "state.json").read_text())
    except (OSError, json.JSONDecodeError) as err:
        raise CheckpointError(f"{path}: state.json is missing or unreadable ({err})") from None
    for name, digest in state.get("sha256", {}).items():
        file = path / name
        if not file.exists():
            raise CheckpointError(f"{path}: {name} is missing")
        if sha256_file(file) != digest:
            raise CheckpointError(f"{path}: {name} is truncated or corrupt (checksum mismatch)")
    return state


def latest_valid_checkpoint(run_dir: Path, warn: Any = print) -> tuple[Path, dict[str, Any]] | None:
    """The newest checkpoint that verifies; a corrupt newer one is reported through ``warn``."""
    for path in sorted((run_dir / "checkpoints").glob("step_*"), reverse=True):
        try:
            return path, verify_checkpoint(path)
        except CheckpointError as err:
            warn(f"warning: skipping checkpoint: {err}")
    return None
