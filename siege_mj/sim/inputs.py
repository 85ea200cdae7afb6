"""Checks of what callers hand the backends: commands, poses and world indices.

Shared by the single backends (``backends.py``) and the batched ones (``batched.py``,
``vector_kinematic.py``), so every backend refuses bad input with the same message.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def check_commands(commands: np.ndarray, n_vehicles: int) -> np.ndarray:
    """(m, 2) finite [v, ω] commands as floats; an error names the vehicle and the value."""
    commands = np.asarray(commands, dtype=float)
    if commands.shape != (n_vehicles, 2):
        raise ValueError(f"commands must have shape ({n_vehicles}, 2), got {commands.shape}")
    if not np.isfinite(commands).all():
        row, col = np.argwhere(~np.isfinite(commands))[0]
        raise ValueError(
            f"command for vehicle {row} ({'v' if col == 0 else 'w'}) is {commands[row, col]}"
        )
    return commands


def check_poses(poses: np.ndarray, n_vehicles: int) -> np.ndarray:
    """(m, 3) finite [x, y, yaw] poses as floats."""
    poses = np.asarray(poses, dtype=float)
    if poses.shape != (n_vehicles, 3) or not np.all(np.isfinite(poses)):
        raise ValueError(
            f"poses must be a finite ({n_vehicles}, 3) array of x, y, yaw; got {poses!r}"
        )
    return poses


def world_indices(worlds: Sequence[int] | np.ndarray, n_worlds: int) -> np.ndarray:
    """Distinct world indices in [0, n_worlds) as a 1-D intp array (a scalar is one world)."""
    worlds = np.asarray(worlds)
    if worlds.dtype == bool:
        # Read as 0/1 indices, a mask would reset the wrong worlds without a word.
        raise ValueError("worlds must be indices, not a mask: pass np.flatnonzero(mask)")
    worlds = worlds.reshape(-1)
    if worlds.size == 0:
        return np.zeros(0, dtype=np.intp)
    if not np.issubdtype(worlds.dtype, np.integer):
        raise ValueError(f"worlds must be integer world indices, got {worlds!r}")
    if worlds.min() < 0 or worlds.max() >= n_worlds:
        raise ValueError(f"worlds must be in [0, {n_worlds}), got {worlds.tolist()}")
    if np.unique(worlds).size != worlds.size:
        raise ValueError(f"worlds must be unique, got {worlds.tolist()}")
    return worlds.astype(np.intp)
