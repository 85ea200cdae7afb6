"""What the ``siege-mj`` sub-commands share: argument types (argparse reports their errors), the
options several commands have (written once here, so their names and help agree), and the
conversion of the task options to a :class:`siege_mj.config.TaskConfig`."""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

from siege_mj.config import BACKENDS, Bound
from siege_mj.task import scenarios

if TYPE_CHECKING:
    from siege_mj.config import ParamsFile, TaskConfig

SCENARIOS_METAVAR = "|".join((*scenarios.names(), "FILE.json"))
PARAMS_HELP = "physics parameters, table [physics]"
CONFIG_HELP = "task configuration, table [task]"
TRUST_CHECKPOINT_HELP = (
    "load SB3 .zip checkpoints: SB3 unpickles objects from the zip, and a crafted pickle runs "
    "code, so pass this only for zips you trust, such as your own run folder's best_model.zip "
    "(shipped policies and NAME.policy.pt files need no flag)"
)
RANDOMIZE_HELP = (
    "domain randomization: per-episode wheel friction, rolling friction, servo gain, torque limit, "
    "mass and latency draws, and pose measurement noise (ranges: [task.randomization] of the config)"
)


class UsageError(Exception):
    """Bad input from the user: printed as 'siege-mj CMD: error: ...' with exit status 2."""


# -- argument types --------------------------------------------------------------------------


def non_negative_int(text: str) -> int:
    """A whole number >= 0."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {value}")
    return value


# Caps on the sizes a command is given, checked as the arguments are parsed (before anything is
# allocated), each with its reason (docs/decisions.md, "Caps on the command line").
SEED_LIMIT = 2**128 - 1  # numpy's SeedSequence pools 128 bits: a longer seed adds no new starts
SEED_WHY = "numpy's SeedSequence keeps 128 bits of a seed"
# SB3's set_random_seed seeds numpy's legacy global generator and Python's random, which take 32 bits
TRAIN_SEED_LIMIT = 2**32 - 1
TRAIN_SEED_WHY = "stable-baselines3's set_random_seed seeds numpy's legacy generator: 32 bits"
# Per-episode records stay in memory until the JSON is written (a billion asked for 5.5 GB and
# died after 21 s); a million MuJoCo episodes already take days on a laptop's cores
EPISODES_LIMIT = 1_000_000
EPISODES_WHY = "per-episode results are kept in memory; a million episodes take days"
WORLDS_LIMIT = 1024  # as [train] n_envs: one batch's arrays grow with it, no CPU needs more
WORLDS_WHY = "batched worlds in one process, as [train] n_envs"
THREADS_LIMIT = 1024  # as [train] torch_threads; mujoco.batch takes a C int
THREADS_WHY = "CPU threads, as [train] torch_threads"


def bounded_int(low: int, high: int, why: str) -> Callable[[str], int]:
    """An argparse type: a whole number in [low, high]; the error gives the range and ``why``."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"expected a whole number, got {text[:40]!r}"
            ) from None
        if not low <= value <= high:
            shown = (
                str(value)
                if len(str(value)) <= 40
                else f"{str(value)[:20]}... ({len(str(value))} digits)"
            )
            raise argparse.ArgumentTypeError(
                f"must be in [{low}, {high if high < 10**6 else _power(high)}] ({why}), got {shown}"
            )
        return value

    parse.__name__ = "whole number"  # argparse's "invalid <name> value" when parse raises otherwise
    return parse


def _power(value: int) -> str:
    """``2**128 - 1`` for the caps that are powers of two minus one, else the number."""
    bits = (value + 1).bit_length() - 1
    return f"2**{bits} - 1" if value + 1 == 1 << bits else f"{value:,}".replace(",", "_")


def seed(text: str) -> int:
    """An episode seed: a whole number in [0, 2**128 - 1] (numpy's generators refuse negatives;
    beyond 64 bits a seed still plays its own episode: :func:`siege_mj.task.worlds.episode_seeds`)."""
    return _SEED(text)


def train_seed(text: str) -> int:
    """A training seed: a whole number in [0, 2**32 - 1] (SB3's ``set_random_seed``)."""
    return _TRAIN_SEED(text)


_SEED = bounded_int(0, SEED_LIMIT, SEED_WHY)
_TRAIN_SEED = bounded_int(0, TRAIN_SEED_LIMIT, TRAIN_SEED_WHY)
episodes = bounded_int(1, EPISODES_LIMIT, EPISODES_WHY)
episodes_or_none = bounded_int(0, EPISODES_LIMIT, EPISODES_WHY)
worlds = bounded_int(1, WORLDS_LIMIT, WORLDS_WHY)
threads = bounded_int(1, THREADS_LIMIT, THREADS_WHY)


def positive_int(text: str) -> int:
    """A whole number >= 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def finite_float(text: str, low: float, high: float, *, low_open: bool = False) -> float:
    """A finite number in [low, high] (in (low, high] when ``low_open``); argparse's error."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    above = value > low if low_open else value >= low
    if not (math.isfinite(value) and above and value <= high):
        interval = f"{'(' if low_open else '['}{low:g}, {high:g}]"
        raise argparse.ArgumentTypeError(f"must be a finite number in {interval}, got {text!r}")
    return value


def suffix_path(*suffixes: str) -> Callable[[str], str]:
    """An argparse type: a path ending in one of ``suffixes`` (case-insensitive)."""

    def parse(text: str) -> str:
        if not text.lower().endswith(suffixes):
            raise argparse.ArgumentTypeError(f"must end in {' or '.join(suffixes)}, got {text!r}")
        return text

    return parse


def comma_numbers(text: str, option: str, bound: Bound | None = None) -> list[float]:
    """``"0.3,0.5"`` -> [0.3, 0.5]: finite numbers >= 0 (and within ``bound``, the range of the
    config field they set); ValueError names ``--option``.

    Called by the handler rather than as an argparse ``type``, so that the error is the one-line
    'siege-mj CMD: error: ...' of :func:`siege_mj.cli.main`.
    """
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise ValueError(f"--{option}: expected comma-separated numbers, got {text!r}") from None
    if not values or not all(math.isfinite(v) and v >= 0 for v in values):
        raise ValueError(f"--{option}: expected finite numbers >= 0, got {text!r}")
    for value in values:
        if bound is not None and not bound.contains(value):
            raise ValueError(f"--{option}: {value:g} is not in {bound.describe()} ({bound.why})")
    return values


def comma_list(text: str) -> list[str]:
    """``"a, b,,c"`` -> ["a", "b", "c"]: the non-empty comma-separated items, stripped."""
    return [item.strip() for item in text.split(",") if item.strip()]


def same_file(a: str | os.PathLike[str], b: str | os.PathLike[str]) -> bool:
    """Whether two paths name one file: the same inode if both exist (links, ``./`` and ``..``
    included), else the same absolute path."""
    try:
        return os.path.samefile(a, b)
    except OSError:
        return os.path.abspath(a) == os.path.abspath(b)


def check_outputs(
    outputs: dict[str, str | os.PathLike[str] | None],
    inputs: dict[str, str | os.PathLike[str] | None],
) -> None:
    """Raise :class:`UsageError` where an output (``{"--out": path}``) is one of the command's
    inputs (``{"LOG.csv": path, "--initial": path}``): writing it would destroy what is read."""
    for out_name, out in outputs.items():
        for in_name, source in inputs.items():
            if out is not None and source is not None and same_file(out, source):
                raise UsageError(
                    f"{out_name} {out} is the input {in_name} {source}: the command would write "
                    f"over its own input; choose another {out_name}"
                )


# -- shared options --------------------------------------------------------------------------


def add_backend(
    parser: argparse.ArgumentParser,
    help: str | None = None,
    choices: Sequence[str] = BACKENDS,
) -> None:
    """``--backend`` (default mujoco) with the simulators of :data:`siege_mj.config.BACKENDS`."""
    parser.add_argument("--backend", choices=tuple(choices), default="mujoco", help=help)


def add_task_options(
    parser: argparse.ArgumentParser,
    *,
    scenarios: bool = True,
    scenarios_default: str | None = None,
    scenarios_help: str | None = None,
    backend_help: str | None = None,
    params_help: str = PARAMS_HELP,
    config_help: str = CONFIG_HELP,
) -> None:
    """``--scenarios`` (unless ``scenarios`` is false), ``--backend``, ``--params FILE.toml`` and
    ``--config TASK.toml``, in that order, then ``--task NAME``: the options :func:`task_from_args`
    reads."""
    if scenarios:
        add_scenarios(parser, scenarios_help, scenarios_default)
    add_backend(parser, help=backend_help)
    add_params(parser, params_help)
    add_physics_profile(parser)
    parser.add_argument("--config", metavar="TASK.toml", help=config_help)
    add_task_name(parser)


def add_task_name(parser: argparse.ArgumentParser) -> None:
    """``--task NAME``: a named task of the suite (``siege-mj tasks``) instead of a config."""
    from siege_mj.task.suite import TASKS

    parser.add_argument(
        "--task",
        metavar="NAME",
        help=f"a named task of the suite ({', '.join(TASKS)}; siege-mj tasks lists them): its "
        "starts, team size and physics, instead of --config, --scenarios and --params",
    )


def add_scenarios(
    parser: argparse.ArgumentParser,
    help: str | None,
    default: str | None = None,
    metavar: str | None = SCENARIOS_METAVAR,
) -> None:
    """``--scenarios``: the start conditions of :class:`siege_mj.task.scenarios.ScenarioSource`."""
    parser.add_argument("--scenarios", default=default, metavar=metavar, help=help)


def add_params(parser: argparse.ArgumentParser, help: str = PARAMS_HELP) -> None:
    """``--params FILE.toml``: a physics file (table [physics], optionally [vehicle])."""
    parser.add_argument("--params", metavar="FILE.toml", help=help)


def add_physics_profile(parser: argparse.ArgumentParser) -> None:
    """``--physics-profile NAME``: :data:`siege_mj.config.PHYSICS_PROFILES` over the task's physics."""
    from siege_mj.config import PHYSICS_PROFILES

    parser.add_argument(
        "--physics-profile",
        choices=tuple(PHYSICS_PROFILES),
        metavar="NAME",
        help="simulation settings: reference (the shipped results' physics, the default) or fast "
        "(half the physics substeps, no sensors, a looser solver tolerance and no rolling "
        "friction: about 2x the env-steps/s of MuJoCo; what it keeps is measured in "
        "results/physics/fast_profile.txt)",
    )


def with_physics_profile(args: argparse.Namespace, task: TaskConfig) -> TaskConfig:
    """``task`` on ``--physics-profile``'s settings, where given (a parameter file's own setting
    that the profile fixes is an error naming it)."""
    profile = getattr(args, "physics_profile", None)
    if profile is None:
        return task
    return dataclasses.replace(task, physics=dataclasses.replace(task.physics, profile=profile))


VEHICLE_HELP = (
    "a named robot: its geometry, envelope and mass (assets/vehicles/NAME.toml, every number's "
    "source given there); with a parameter file too, that file's [physics] on this robot"
)


def add_vehicle(parser: argparse.ArgumentParser, help: str = VEHICLE_HELP) -> None:
    """``--vehicle NAME``: one of :data:`siege_mj.resources.VEHICLES` (default: the paper's UGV)."""
    from siege_mj.resources import VEHICLES

    parser.add_argument(
        "--vehicle", metavar="NAME", choices=VEHICLES, help=f"{help}: {', '.join(VEHICLES)}"
    )


def params_from_args(args: argparse.Namespace, option: str = "params") -> ParamsFile | None:
    """The parameter file of ``--OPTION FILE.toml`` and ``--vehicle NAME`` together, or None.

    ``--vehicle`` alone is the named robot's file; a parameter file alone is itself; both: the
    file's [physics] with the robot's [vehicle], refused where the file's own [vehicle] differs.
    """
    from siege_mj.config import ParamsFile, load_params_file
    from siege_mj.resources import vehicle_path

    path = getattr(args, option, None)
    name = getattr(args, "vehicle", None)
    given = load_params_file(path) if path else None
    if name is None:
        return given
    named = load_params_file(vehicle_path(name))
    if given is None:
        return named
    if given.vehicle is not None and given.vehicle != named.vehicle:
        raise UsageError(
            f"--{option} {path} has a [vehicle] table other than --vehicle {name}'s: give one of "
            "them (or a file without [vehicle])"
        )
    return ParamsFile(given.physics, named.vehicle, given.calibration)


def add_no_progress(parser: argparse.ArgumentParser, help: str | None = "no progress bars") -> None:
    """``--no-progress``."""
    parser.add_argument("--no-progress", action="store_true", help=help)


def add_randomize(parser: argparse.ArgumentParser, help: str = RANDOMIZE_HELP) -> None:
    """``--randomize``: domain randomization as configured in [task.randomization]."""
    parser.add_argument("--randomize", action="store_true", help=help)


def add_worlds(parser: argparse.ArgumentParser) -> None:
    """``--worlds N`` and ``--threads N``: how many episodes run at once as batched worlds."""
    from siege_mj.evaluation.runner import DEFAULT_WORLDS

    parser.add_argument(
        "--worlds",
        type=worlds,
        default=DEFAULT_WORLDS,
        metavar="N",
        help="episodes played at once as batched worlds (one mujoco.batch.Batch, or one numpy "
        "array for the kinematic twin); a world that finishes takes the next seed. The results "
        f"do not depend on it; 1 plays one episode at a time (default: {DEFAULT_WORLDS})",
    )
    parser.add_argument(
        "--threads",
        type=threads,
        default=None,
        metavar="N",
        help="threads of the batched MuJoCo simulation (default: SIEGE_MJ_THREADS, else every "
        "core this process may use)",
    )


def add_trust_checkpoint(parser: argparse.ArgumentParser) -> None:
    """``--trust-checkpoint``: let the command load SB3 zips (``trust=True``,
    :func:`siege_mj.evaluation.policies.require_trust`)."""
    parser.add_argument(
        "--trust-checkpoint", action="store_true", dest="trust", help=TRUST_CHECKPOINT_HELP
    )


def task_from_args(args: argparse.Namespace) -> TaskConfig:
    """The TaskConfig of ``--config`` (default: the defaults) with ``--scenarios``, ``--params`` and
    ``--randomize`` applied, for the commands that have those options."""
    from siege_mj.config import TaskConfig, load_task_config

    if getattr(args, "task", None) is not None:
        return with_physics_profile(args, _named_task(args))
    task = load_task_config(args.config) if getattr(args, "config", None) else TaskConfig()
    if getattr(args, "config", None):
        check_components(task, args.config)
    params = params_from_args(args)  # [physics], and [vehicle] when the file or --vehicle has one
    if params is not None:
        task = params.apply(task)
    changes: dict[str, Any] = {}
    if getattr(args, "scenarios", None) is not None:
        changes["scenarios"] = str(args.scenarios)
    if getattr(args, "randomize", False):
        changes["randomization"] = dataclasses.replace(task.randomization, enabled=True)
    return with_physics_profile(args, dataclasses.replace(task, **changes) if changes else task)


def check_components(task: TaskConfig, path: object) -> None:
    """Raise ConfigError, naming ``path``, unless ``task`` names registered components (they are
    checked when a task is built, which for ``train`` is after its run folder exists)."""
    from siege_mj.config import ConfigError
    from siege_mj.task import components

    try:
        components.check(task)
    except ConfigError as err:
        raise ConfigError(f"{path}: [task] {err}") from None


def _named_task(args: argparse.Namespace) -> TaskConfig:
    """``--task NAME``'s TaskConfig, refused beside an option that would change it, or on a
    backend the task does not run on."""
    from siege_mj.task.suite import get

    named = get(args.task)
    changing = {
        "--config": getattr(args, "config", None),
        "--scenarios": getattr(args, "scenarios", None),
        "--params": getattr(args, "params", None),
        "--vehicle": getattr(args, "vehicle", None),
        "--randomize": getattr(args, "randomize", False) or None,
    }
    for option, value in changing.items():
        if value is not None:
            raise UsageError(
                f"--task {named.name} fixes the task; leave out {option} (for a variant of it, "
                "write a --config TASK.toml)"
            )
    if getattr(args, "backend", None) is not None:
        named.check_backend(args.backend)
    return named.task
