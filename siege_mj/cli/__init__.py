"""The ``siege-mj`` command line: argument parsing only.

One module per command, each with ``add_parser(subparsers)``, which adds the command's sub-parser
with ``set_defaults(handler=...)``; the handler turns the arguments into calls of the package that
does the work (docs/architecture.md). Heavy modules are imported inside the handlers, so ``--help``
is fast.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from types import ModuleType

from siege_mj.cli import bench, calibrate, demo, evaluate, gap, render, replay, train
from siege_mj.cli.args import UsageError
from siege_mj.config import ConfigError
from siege_mj.training.checkpoints import CheckpointError  # imports neither torch nor SB3

EPILOG = "Run 'siege-mj COMMAND --help' for a command's options. Units are SI throughout."

# In the order `siege-mj --help` lists them.
COMMANDS: tuple[ModuleType, ...] = (replay, evaluate, train, render, calibrate, gap, bench, demo)


def build_parser() -> argparse.ArgumentParser:
    """The full argument parser (one sub-parser per command)."""
    parser = argparse.ArgumentParser(
        prog="siege-mj",
        description="MuJoCo benchmark for cooperative capture of an evading two-wheel UGV.",
        epilog=EPILOG,
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for command in COMMANDS:
        command.add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``siege-mj`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    handler: Callable[[argparse.Namespace], None] = args.handler
    try:
        handler(args)
    except (ConfigError, UsageError, ValueError, FileNotFoundError, CheckpointError) as err:
        print(f"siege-mj {args.command}: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"siege-mj {args.command}: interrupted", file=sys.stderr)
        return 130
    return 0
