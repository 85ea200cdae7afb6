"""``siege-mj train``: one algorithm of the registry (siege_mj/algorithms/), run by
siege_mj/training/run.py with checkpoints and ``--resume``."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from siege_mj.cli.args import (
    UsageError,
    add_no_progress,
    add_params,
    add_physics_profile,
    add_randomize,
    check_components,
    positive_int,
    train_seed,
    with_physics_profile,
)


def _or_list(names: Sequence[str]) -> str:
    """``a, b or c``."""
    return names[0] if len(names) == 1 else f"{', '.join(names[:-1])} or {names[-1]}"


def add_parser(subparsers: Any) -> None:
    """The ``train`` sub-command (its choices come from the registry)."""
    from siege_mj import algorithms  # the registry; SB3 and torch load only when training

    algo_names = algorithms.names()
    p = subparsers.add_parser(
        "train",
        help=f"train {_or_list(algo_names)} (stable-baselines3) with checkpoints and --resume",
        description=(
            "Train ALGO on the siege task. The configuration (tables [train] and [task]) defaults "
            "to baselines/ALGO.toml. The run folder gets config.toml, TensorBoard scalars (tb/), "
            "periodic evaluations (eval_history.json), atomic checkpoints with the replay buffer "
            "(checkpoints/), best_model.zip and final_model.zip. Ctrl-C or SIGTERM stops at the next "
            "exactly reproducible point and writes a checkpoint (twice: abort without one); "
            "--resume continues from the newest valid one bit for bit, and a larger --steps "
            "extends a finished run. The team algorithms (team_ppo, team_sac) train one shared "
            "per-agent actor on worlds of [train] team_sizes at once and also write it as "
            "best.agent.pt / final.agent.pt, which eval and bench run at any n; their --resume "
            "continues from the checkpoint with new episodes, not bit for bit."
        ),
    )
    p.add_argument(
        "algo",
        metavar="ALGO",
        help="; ".join(f"{n}: {algorithms.get(n).summary}" for n in algo_names),
    )
    p.add_argument(
        "--config",
        metavar="FILE.toml",
        help="[train] and [task] tables (default: baselines/ALGO.toml)",
    )
    p.add_argument(
        "--steps", type=positive_int, help="total environment steps (overrides the config)"
    )
    p.add_argument(
        "--checkpoint-every",
        type=positive_int,
        metavar="N",
        help="checkpoint every N environment steps (overrides [train] checkpoint_every_steps)",
    )
    p.add_argument(
        "--seed",
        type=train_seed,
        default=0,
        help="training seed, in [0, 2**32 - 1] (stable-baselines3's set_random_seed; default 0)",
    )
    add_params(p)
    add_physics_profile(p)
    p.add_argument("--out", metavar="DIR", help="run folder (default ~/siege-runs/ALGO_seedS)")
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue the run in --out from its newest valid checkpoint",
    )
    add_no_progress(p, "no progress bar")
    add_randomize(p)
    p.add_argument(
        "--task",
        metavar="NAME",
        help="train on a named task of the suite (siege-mj tasks): its starts, team size and "
        "physics replace the config's [task]; the config's reward and observation, the "
        "learner's choices, stay",
    )
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> None:
    """Train ALGO with its configuration and the command line's overrides."""
    import dataclasses

    from siege_mj import algorithms
    from siege_mj.config import load_params_file, load_train_config
    from siege_mj.training.registry import training_run
    from siege_mj.training.run import baseline_config_path

    try:
        algorithms.get(args.algo)
    except algorithms.UnknownAlgorithmError as err:
        raise UsageError(str(err)) from None
    config_path = Path(args.config) if args.config else baseline_config_path(args.algo)
    train, task = load_train_config(config_path)
    check_components(task, config_path)
    if train.algo != args.algo:
        raise UsageError(f"{config_path} configures algo {train.algo!r}, not {args.algo!r}")
    if args.steps is not None:
        train = dataclasses.replace(train, total_steps=args.steps)
    if args.checkpoint_every is not None:
        train = dataclasses.replace(train, checkpoint_every_steps=args.checkpoint_every)
    if args.task is not None:
        train, task = _on_named_task(args, train, task)
    if args.params:  # [physics], and [vehicle] when the file has one
        task = load_params_file(args.params).apply(task)
    task = with_physics_profile(args, task)
    if args.randomize:
        task = dataclasses.replace(
            task, randomization=dataclasses.replace(task.randomization, enabled=True)
        )
    from siege_mj.task.scenarios import ScenarioSource

    for n in algorithms.team_sizes(train, task):  # starts that cannot hold the team (a
        ScenarioSource(dataclasses.replace(task, n_pursuers=n))  # vehicle too large): before --out
    out = (
        Path(args.out) if args.out else Path.home() / "siege-runs" / f"{args.algo}_seed{args.seed}"
    )
    print(f"training {args.algo} ({config_path}) for {train.total_steps} steps -> {out}")
    training_run(train, task, out, seed=args.seed, progress=not args.no_progress).run(
        resume=args.resume
    )


def _on_named_task(args: argparse.Namespace, train: Any, task: Any) -> tuple[Any, Any]:
    """The config moved onto ``--task``'s task: its TaskConfig with the config's reward and
    observation; a team algorithm trains at the task's team size."""
    import dataclasses

    from siege_mj.task.suite import get

    named = get(args.task)
    for option, value in (("--params", args.params), ("--randomize", args.randomize or None)):
        if value is not None:
            raise UsageError(f"--task {named.name} fixes the task; leave out {option}")
    named.check_backend(train.backend)
    task = dataclasses.replace(named.task, reward=task.reward, observation=task.observation)
    if getattr(train.hp, "team_sizes", ()):
        train = dataclasses.replace(train, team_sizes=(named.n_pursuers,))
    return train, task
