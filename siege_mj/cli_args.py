"""Argument types shared by the ``siege-mj`` sub-commands (argparse reports their errors)."""

from __future__ import annotations

import argparse
import dataclasses
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from siege_mj.config import TaskConfig


def non_negative_int(text: str) -> int:
    """A whole number >= 0."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {value}")
    return value


def positive_int(text: str) -> int:
    """A whole number >= 1."""
    value = non_negative_int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def task_from_args(args: argparse.Namespace) -> TaskConfig:
    """The TaskConfig of ``--config`` (default: the defaults) with ``--scenarios``, ``--params`` and
    ``--randomize`` applied, for the commands that have those options."""
    from siege_mj.config import TaskConfig, load_params_file, load_task_config

    task = load_task_config(args.config) if getattr(args, "config", None) else TaskConfig()
    if getattr(args, "params", None):  # [physics], and [vehicle] when the file has one
        task = load_params_file(args.params).apply(task)
    changes: dict[str, Any] = {}
    if getattr(args, "scenarios", None) is not None:
        changes["scenarios"] = str(args.scenarios)
    if getattr(args, "randomize", False):
        changes["randomization"] = dataclasses.replace(task.randomization, enabled=True)
    return dataclasses.replace(task, **changes) if changes else task
