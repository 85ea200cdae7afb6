"""The ``siege-mj`` command line: argument parsing only.

One module per command, each with ``add_parser(subparsers)``, which adds the command's sub-parser
with ``set_defaults(handler=...)``; the handler turns the arguments into calls of the package that
does the work (docs/architecture.md). Heavy modules are imported inside the handlers, so ``--help``
is fast.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable, Sequence
from types import ModuleType

from siege_mj.cli import (
    bench,
    calibrate,
    demo,
    evaluate,
    excite,
    gap,
    importer,
    perf,
    predict,
    render,
    replay,
    sweep,
    tasks,
    train,
    view,
)
from siege_mj.cli.args import UsageError
from siege_mj.config import ConfigError
from siege_mj.sim.errors import MissingExtraError, PhysicsDivergenceError
from siege_mj.training.checkpoints import CheckpointError  # imports neither torch nor SB3

EPILOG = "Run 'siege-mj COMMAND --help' for a command's options. Units are SI throughout."

# In the order `siege-mj --help` lists them.
COMMANDS: tuple[ModuleType, ...] = (
    tasks,
    replay,
    evaluate,
    train,
    render,
    view,
    importer,
    excite,
    calibrate,
    predict,
    gap,
    bench,
    sweep,
    perf,
    demo,
)


def build_parser() -> argparse.ArgumentParser:
    """The full argument parser (one sub-parser per command)."""
    parser = argparse.ArgumentParser(
        prog="siege-mj",
        description="MuJoCo benchmark for cooperative capture of an evading two-wheel UGV.",
        epilog=EPILOG,
    )
    parser.add_argument(
        "--debug",
        action="store_true",
        help="show the traceback of an error instead of a one-line message",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for command in COMMANDS:
        command.add_parser(sub)
    return parser


def os_error_message(err: OSError) -> str:
    """``PATH: what was wrong`` (``strerror``), the one line an ``OSError`` becomes."""
    if err.filename is None or not err.strerror:
        return str(err)
    path = _name(err.filename)
    if err.filename2 is not None:  # rename and link name both ends
        path += f" -> {_name(err.filename2)}"
    return f"{path}: {err.strerror}"


def _name(filename: object) -> str:
    # OSError.filename is what the failing call was given: a path, bytes or a file descriptor.
    return (
        os.fsdecode(filename) if isinstance(filename, str | bytes | os.PathLike) else str(filename)
    )


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``siege-mj`` console script.

    Bad input and file-system errors become one line on stderr and exit status 2; ``--debug``
    lets them raise, with their traceback.
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    handler: Callable[[argparse.Namespace], None] = args.handler
    try:
        handler(args)
    except (
        ConfigError,
        UsageError,
        ValueError,
        OSError,
        CheckpointError,
        PhysicsDivergenceError,
        MissingExtraError,
    ) as err:
        if args.debug:
            raise
        message = os_error_message(err) if isinstance(err, OSError) else str(err)
        if isinstance(err, PhysicsDivergenceError):
            message += (
                "; check the physics parameters (--params, [task.physics], [task.randomization]) "
                "and the poses and commands given (logs, scenario files)"
            )
        print(f"siege-mj {args.command}: error: {message}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"siege-mj {args.command}: interrupted", file=sys.stderr)
        return 130
    return 0
