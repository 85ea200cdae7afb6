"""The ``siege-mj`` command line.

Heavy modules are imported inside each command, so ``--help`` is fast.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from siege_mj.cli_args import positive_int, task_from_args
from siege_mj.config import ConfigError, PhysicsParams, load_physics_params
from siege_mj.training.checkpoints import CheckpointError  # imports neither torch nor SB3

EPILOG = "Run 'siege-mj COMMAND --help' for a command's options. Units are SI throughout."

# Commands defined in their own modules: each module has ``add_parser(subparsers)``, which adds
# its sub-parser with ``set_defaults(handler=...)``, and keeps heavy imports inside the handler.
COMMAND_MODULES: tuple[str, ...] = (
    "siege_mj.reporting.video",
    "siege_mj.sim2real.calibrate",
    "siege_mj.sim2real.gap",
    "siege_mj.reporting.bench",
    "siege_mj.reporting.demo",
)


RANDOMIZE_HELP = (
    "domain randomization: per-episode wheel friction, rolling friction, servo gain, torque limit, "
    "mass and latency draws, and pose measurement noise (ranges: [task.randomization] of the config)"
)


class UsageError(Exception):
    """Bad input from the user: printed as 'siege-mj: error: ...' with exit status 2."""


def _physics(path: str | None) -> PhysicsParams:
    return load_physics_params(path) if path else PhysicsParams()


def cmd_replay(args: argparse.Namespace) -> None:
    from siege_mj.sim2real.logio import read_log, write_log
    from siege_mj.sim2real.replay import replay_log

    commands = read_log(args.commands, min_rows_per_vehicle=1)
    trajectory = replay_log(commands, backend=args.backend, physics=_physics(args.params))
    write_log(args.out, trajectory)
    n_rows = sum(len(track.t) for track in trajectory.tracks.values())
    print(
        f"replayed {len(trajectory.vehicles)} vehicle(s) ({', '.join(trajectory.vehicles)}) "
        f"on the {args.backend} backend: {n_rows} rows -> {args.out}"
    )


def cmd_eval(args: argparse.Namespace) -> None:
    from siege_mj.evaluation.policies import resolve_policy
    from siege_mj.evaluation.runner import evaluate
    from siege_mj.task.scenarios import ScenarioSource

    task = task_from_args(args)
    ScenarioSource(task)  # a malformed scenario file fails here, before a policy is loaded
    policy = resolve_policy(args.policy, task)
    seeds = range(args.seed, args.seed + args.episodes)
    result = evaluate(
        policy, task, args.backend, seeds, progress=not args.no_progress, policy_name=args.policy
    )
    print(result.format_summary())
    if args.json:
        result.write_json(args.json)
        print(f"wrote {args.json}")


def cmd_train(args: argparse.Namespace) -> None:
    import dataclasses

    from siege_mj import algorithms
    from siege_mj.config import load_train_config
    from siege_mj.training.run import TrainingRun, baseline_config_path

    try:
        algorithms.get(args.algo)
    except algorithms.UnknownAlgorithmError as err:
        raise UsageError(str(err)) from None
    config_path = Path(args.config) if args.config else baseline_config_path(args.algo)
    train, task = load_train_config(config_path)
    if train.algo != args.algo:
        raise UsageError(f"{config_path} configures algo {train.algo!r}, not {args.algo!r}")
    if args.steps is not None:
        train = dataclasses.replace(train, total_steps=args.steps)
    if args.params:
        task = dataclasses.replace(task, physics=load_physics_params(args.params))
    if args.randomize:
        task = dataclasses.replace(
            task, randomization=dataclasses.replace(task.randomization, enabled=True)
        )
    out = (
        Path(args.out) if args.out else Path.home() / "siege-runs" / f"{args.algo}_seed{args.seed}"
    )
    print(f"training {args.algo} ({config_path}) for {train.total_steps} steps -> {out}")
    TrainingRun(train, task, out, seed=args.seed, progress=not args.no_progress).run(
        resume=args.resume
    )


def _or_list(names: Sequence[str]) -> str:
    """``a, b or c``."""
    return names[0] if len(names) == 1 else f"{', '.join(names[:-1])} or {names[-1]}"


def build_parser() -> argparse.ArgumentParser:
    """The full argument parser (one sub-parser per command)."""
    parser = argparse.ArgumentParser(
        prog="siege-mj",
        description="MuJoCo benchmark for cooperative capture of an evading two-wheel UGV.",
        epilog=EPILOG,
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    replay = sub.add_parser(
        "replay",
        help="drive vehicles open-loop from logged commands",
        description=(
            "Simulate the vehicles named in COMMANDS.csv (columns t,vehicle,x,y,yaw,cmd_v,cmd_w). "
            "Each vehicle starts at the pose of its first row; its (cmd_v, cmd_w) is held until "
            "its next row; later poses are ignored. Commands are clipped to the vehicle's envelope "
            "(v in [0, 0.5] m/s, |w| <= 1 rad/s). Writes the simulated poses at the command times "
            "in the same format."
        ),
    )
    replay.add_argument("commands", metavar="COMMANDS.csv", type=Path)
    replay.add_argument("--backend", choices=("mujoco", "kinematic"), default="mujoco")
    replay.add_argument(
        "--params",
        metavar="FILE.toml",
        help="physics parameters, table [physics] (default: nominal)",
    )
    replay.add_argument("--out", metavar="TRAJ.csv", type=Path, required=True)
    replay.set_defaults(handler=cmd_replay)

    evaluate = sub.add_parser(
        "eval",
        help="evaluate a policy over seeded episodes",
        description=(
            "Play one episode per seed S, S+1, ..., S+N-1 and report the success rate (with "
            "its 95% Wilson interval), mean capture time over successes, mean formation time "
            "(first time the encirclement angles hold) over episodes where it formed, mean path "
            "length per pursuer, and the collision / too-far / escape / timeout rates. Episode "
            "seed s is the same start for every policy, so results on the same seeds are "
            "directly comparable."
        ),
    )
    evaluate.add_argument(
        "policy",
        metavar="POLICY",
        help="'traditional' (the rule-based encirclement controller), a shipped policy name, or "
        "the path of a checkpoint: a training run's stable-baselines3 .zip or a NAME.policy.pt",
    )
    evaluate.add_argument(
        "--episodes",
        type=positive_int,
        default=100,
        metavar="N",
        help="episodes to play (default: 100)",
    )
    evaluate.add_argument(
        "--seed",
        type=int,
        default=0,
        metavar="S",
        help="seed of the first episode; episode i uses S+i (default: 0)",
    )
    evaluate.add_argument(
        "--scenarios",
        metavar="paper|random|wide|FILE.json",
        help="start conditions: 'paper' (Fig. 8, every episode), 'random' (seeded draws around "
        "it), 'wide' (half 'random', half pursuers all around the target) or a scenario file, "
        "indexed by seed modulo its length (default: the --config's, else random)",
    )
    evaluate.add_argument(
        "--backend",
        choices=("mujoco", "kinematic"),
        default="mujoco",
        help="'mujoco' (contact physics) or 'kinematic' (the paper's eq. 1) (default: mujoco)",
    )
    evaluate.add_argument(
        "--params",
        metavar="FILE.toml",
        help="physics parameters, table [physics]; overrides the --config's physics "
        "(default: nominal)",
    )
    evaluate.add_argument(
        "--config",
        metavar="TASK.toml",
        help="task configuration, table [task] (n_pursuers, observation, reward, evader, "
        "capture, ...) (default: the defaults of DESIGN.md)",
    )
    evaluate.add_argument(
        "--json",
        metavar="OUT",
        type=Path,
        help="write the results (summary, per-episode, config) as JSON",
    )
    evaluate.add_argument(
        "--no-progress",
        action="store_true",
        help="no progress bar (it is also hidden when not on a terminal)",
    )
    evaluate.add_argument("--randomize", action="store_true", help=RANDOMIZE_HELP)
    evaluate.set_defaults(handler=cmd_eval)

    from siege_mj import algorithms  # the registry; SB3 and torch load only when training

    algo_names = algorithms.names()
    train = sub.add_parser(
        "train",
        help=f"train {_or_list(algo_names)} (stable-baselines3) with checkpoints and --resume",
        description=(
            "Train ALGO on the siege task. The configuration (tables [train] and [task]) defaults "
            "to baselines/ALGO.toml. The run folder gets config.toml, TensorBoard scalars (tb/), "
            "periodic evaluations (eval_history.json), atomic checkpoints with the replay buffer "
            "(checkpoints/), best_model.zip and final_model.zip. Ctrl-C writes a checkpoint; "
            "--resume continues from the newest valid one with the same counters and schedules."
        ),
    )
    train.add_argument(
        "algo",
        metavar="ALGO",
        help="; ".join(f"{n}: {algorithms.get(n).summary}" for n in algo_names),
    )
    train.add_argument(
        "--config",
        metavar="FILE.toml",
        help="[train] and [task] tables (default: baselines/ALGO.toml)",
    )
    train.add_argument(
        "--steps", type=positive_int, help="total environment steps (overrides the config)"
    )
    train.add_argument("--seed", type=int, default=0, help="training seed (default 0)")
    train.add_argument("--params", metavar="FILE.toml", help="physics parameters, table [physics]")
    train.add_argument("--out", metavar="DIR", help="run folder (default ~/siege-runs/ALGO_seedS)")
    train.add_argument(
        "--resume",
        action="store_true",
        help="continue the run in --out from its newest valid checkpoint",
    )
    train.add_argument("--no-progress", action="store_true", help="no progress bar")
    train.add_argument("--randomize", action="store_true", help=RANDOMIZE_HELP)
    train.set_defaults(handler=cmd_train)

    for module_name in COMMAND_MODULES:
        importlib.import_module(module_name).add_parser(sub)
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


if __name__ == "__main__":
    sys.exit(main())
