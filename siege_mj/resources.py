"""Where the package's data lives: the MJCF assets, the named robots and the shipped policies.

Both live at the top of the repository (``assets/``, ``baselines/checkpoints/``) and are installed
as the data packages ``siege_mj.assets`` and ``siege_mj.checkpoints`` (the ``package-dir`` mapping in
``pyproject.toml``), so the same lookup works from a wheel and from the editable install.
"""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path


def _data_folder(package: str, source_folder: str) -> Path:
    try:
        return Path(str(resources.files(package)))
    except ModuleNotFoundError:  # a source checkout put on sys.path without being installed
        return Path(__file__).resolve().parents[1] / source_folder


def asset_path(name: str) -> Path:
    """Path of a shipped MJCF file (``ugv.xml`` or ``arena.xml``), also inside an installed wheel."""
    return _data_folder("siege_mj.assets", "assets") / "mjcf" / name


def example_path(name: str) -> Path:
    """Path of a shipped example file (``commands.csv``: the command file ``make demo`` replays)."""
    return _data_folder("siege_mj.assets", "assets") / "examples" / name


VEHICLES = ("paper_ugv", "create", "gritsbot_x")
"""The named robots of ``--vehicle NAME``: ``assets/vehicles/NAME.toml``, each a ``[vehicle]`` and a
``[physics]`` table (geometry, envelope and mass) with the source of every number."""


def vehicle_path(name: str) -> Path:
    """Path of a named robot's TOML (:data:`VEHICLES`); ValueError listing the names otherwise."""
    if name not in VEHICLES:
        raise ValueError(f"unknown vehicle {name!r}: expected one of {', '.join(VEHICLES)}")
    return _data_folder("siege_mj.assets", "assets") / "vehicles" / f"{name}.toml"


def checkpoint_dir() -> Path:
    """Folder of the shipped policy checkpoints; ``SIEGE_MJ_CHECKPOINTS`` overrides it."""
    override = os.environ.get("SIEGE_MJ_CHECKPOINTS")
    if override:
        return Path(override)
    return _data_folder("siege_mj.checkpoints", "baselines/checkpoints")
