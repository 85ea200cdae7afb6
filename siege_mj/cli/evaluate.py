"""``siege-mj eval``: a policy over seeded episodes (siege_mj/evaluation/runner.py)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from siege_mj.cli.args import (
    PARAMS_HELP,
    add_no_progress,
    add_randomize,
    add_task_options,
    add_trust_checkpoint,
    add_worlds,
    check_outputs,
    episodes,
    seed,
    task_from_args,
)


def add_parser(subparsers: Any) -> None:
    """The ``eval`` sub-command."""
    p = subparsers.add_parser(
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
    p.add_argument(
        "policy",
        metavar="POLICY",
        help="'traditional' (the rule-based encirclement controller), a shipped policy name, or "
        "the path of a checkpoint: a training run's stable-baselines3 .zip or a NAME.policy.pt",
    )
    p.add_argument(
        "--episodes",
        type=episodes,
        default=100,
        metavar="N",
        help="episodes to play (default: 100)",
    )
    p.add_argument(
        "--seed",
        type=seed,
        default=0,
        metavar="S",
        help="seed of the first episode; episode i uses S+i (default: 0)",
    )
    add_task_options(
        p,
        scenarios_help="start conditions: 'paper' (Fig. 8, every episode), 'random' (seeded draws "
        "around it), 'wide' (half 'random', half pursuers all around the target) or a scenario "
        "file, indexed by seed modulo its length (default: the --config's, else random)",
        backend_help="'mujoco' (contact physics) or 'kinematic' (the paper's eq. 1) "
        "(default: mujoco)",
        params_help=f"{PARAMS_HELP}; overrides the --config's physics (default: nominal)",
        config_help="task configuration, table [task] (n_pursuers, observation, reward, evader, "
        "capture, ...) (default: the defaults of docs/design.md)",
    )
    p.add_argument(
        "--json",
        metavar="OUT",
        type=Path,
        help="write the results (summary, per-episode, config) as JSON",
    )
    add_no_progress(p, "no progress bar (it is also hidden when not on a terminal)")
    add_randomize(p)
    add_worlds(p)
    add_trust_checkpoint(p)
    p.set_defaults(handler=run)


def _sidecar(policy: str) -> str | None:
    """The JSON beside a ``.policy.pt`` or ``.agent.pt`` file (None for other policies)."""
    for weights, metadata in ((".policy.pt", ".policy.json"), (".agent.pt", ".agent.json")):
        if policy.endswith(weights):
            return policy.removesuffix(weights) + metadata
    return None


def run(args: argparse.Namespace) -> None:
    """Evaluate POLICY and print (and optionally write) the results."""
    from siege_mj.evaluation.policies import resolve_policy
    from siege_mj.evaluation.runner import evaluate
    from siege_mj.task.scenarios import ScenarioSource

    check_outputs(
        {"--json": args.json},
        {
            "POLICY": args.policy,
            "POLICY's JSON": _sidecar(args.policy),
            "--config": args.config,
            "--params": args.params,
            "--scenarios": args.scenarios,
        },
    )
    task = task_from_args(args)
    ScenarioSource(task)  # a malformed scenario file fails here, before a policy is loaded
    policy = resolve_policy(args.policy, task, trust=args.trust)
    seeds = range(args.seed, args.seed + args.episodes)
    result = evaluate(
        policy,
        task,
        args.backend,
        seeds,
        progress=not args.no_progress,
        policy_name=args.policy,
        n_worlds=args.worlds,
        nthread=args.threads,
    )
    print(result.format_summary())
    if args.json:
        result.write_json(args.json)
        print(f"wrote {args.json}")
