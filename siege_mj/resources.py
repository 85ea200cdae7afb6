"""Where the package's data lives: the MJCF assets and the shipped policy checkpoints."""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path


def asset_path(name: str) -> Path:
    """Path of a shipped MJCF file (``ugv.xml`` or ``arena.xml``), also inside an installed wheel."""
    return Path(str(resources.files("siege_mj") / "assets" / "mjcf" / name))


def checkpoint_dir() -> Path:
    """Folder of the shipped policy checkpoints; ``SIEGE_MJ_CHECKPOINTS`` overrides it."""
    default = Path(__file__).resolve().parents[1] / "baselines" / "checkpoints"
    return Path(os.environ.get("SIEGE_MJ_CHECKPOINTS", default))
