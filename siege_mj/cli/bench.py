"""``siege-mj bench``: every algorithm on the identical episodes (siege_mj/reporting/bench.py)."""

from __future__ import annotations

import argparse
from typing import Any

from siege_mj.cli.args import (
    add_no_progress,
    add_randomize,
    add_task_options,
    add_trust_checkpoint,
    bounded_int,
    comma_list,
    episodes,
    seed,
    task_from_args,
)

# Below 100 resamples a 95 % interval rests on a handful of draws; above 100,000 a call takes minutes
REPS = bounded_int(100, 100_000, "bootstrap resamples of an interval")


def add_parser(subparsers: Any) -> None:
    """The ``bench`` sub-command."""
    p = subparsers.add_parser(
        "bench",
        help="every algorithm on the identical episodes -> comparison report",
        description=(
            "Evaluate every algorithm on the same episode seeds S..S+N-1 (same starts, same "
            "physics) and write DIR/results.json, DIR/results.md (with the paper's Table 2 "
            "beside it) and a self-contained DIR/index.html: success rate, path length per "
            "pursuer, capture and formation time, collision / escape / timeout / too-far rates, "
            "each with a 95% interval (Wilson for rates, bootstrap for means). Default "
            "algorithms: traditional and every shipped checkpoint, each one training seed; "
            "learned algorithms without one are skipped with a note. With --runs SWEEP_DIR it "
            "aggregates the training seeds of a siege-mj sweep instead (rliable: IQM and mean "
            "with stratified-bootstrap intervals, probability of improvement, performance "
            "profiles); the evaluation options are refused then (the trials evaluated as "
            "their sweep's [eval] said)."
        ),
    )
    p.add_argument(
        "--algos",
        metavar="a,b,..",
        help="comma-separated: traditional, a shipped policy name or a checkpoint path "
        "(default: traditional plus every shipped policy)",
    )
    p.add_argument(
        "--episodes",
        type=episodes,
        metavar="N",
        help="episodes (default 100; with --suite, every test seed of each task)",
    )
    p.add_argument("--seed", type=seed, metavar="S", help="first episode seed (default 0)")
    add_task_options(p, scenarios_help="start conditions (default: the --config's, else random)")
    p.add_argument(
        "--runs",
        metavar="SWEEP_DIR",
        help="aggregate the finished trials of a sweep (the --out folder of siege-mj sweep)",
    )
    p.add_argument(
        "--reps",
        type=REPS,
        metavar="N",
        help="with --runs: bootstrap resamples of every interval, for a quicker look (default "
        "5,000; 2,000 for pairs and profiles)",
    )
    p.add_argument(
        "--suite",
        choices=("classic", "physics", "hard", "all"),
        help="play every task of this tier of the suite (siege-mj tasks), each on its own test "
        "seeds (--episodes: at most that many of them), and write one scorecard: per task the "
        "bench's metrics, across tasks each policy's IQM and mean success with intervals, "
        "performance profiles and probabilities of improvement (DIR/scorecard.json, "
        "scorecard.md, index.html; default DIR reports/scorecard); the hard tasks' witnesses join "
        "the default policies",
    )
    p.add_argument(
        "--out",
        metavar="DIR",
        help="report folder (default reports/bench; with --runs, SWEEP_DIR/report)",
    )
    p.add_argument(
        "--no-video", action="store_true", help="skip the side-by-side video of the first episode"
    )
    add_no_progress(p)
    add_randomize(
        p, "domain randomization (per-episode physics draws and pose noise; [task.randomization])"
    )
    p.add_argument(
        "--gap",
        action="store_true",
        help="add each algorithm's robustness table (friction, latency, kinematic twin; see "
        "siege-mj gap)",
    )
    p.add_argument(
        "--gap-episodes", type=episodes, default=50, help="episodes per robustness condition"
    )
    add_trust_checkpoint(p)
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> None:
    """Run the bench into --out (OSMesa when EGL has no context for the video)."""
    if args.runs is not None:
        run_aggregate(args)
        return
    if args.reps is not None:
        from siege_mj.cli.args import UsageError

        raise UsageError("--reps sets the resamples of --runs' intervals: it needs --runs")
    if args.suite is not None:
        run_suite(args)
        return
    from siege_mj.reporting.bench import run_bench
    from siege_mj.reporting.video import run_rendering_command

    task = task_from_args(args)
    run_rendering_command(
        "bench",
        lambda: run_bench(
            args.out or "reports/bench",
            algos=None if args.algos is None else comma_list(args.algos),
            episodes=100 if args.episodes is None else args.episodes,
            seed=0 if args.seed is None else args.seed,
            task_config=task,
            backend=args.backend,
            params_file=args.params,
            config_file=args.config,
            video=not args.no_video,
            progress=not args.no_progress,
            gap_episodes=args.gap_episodes if args.gap else None,
            trust=args.trust,
            task_name=args.task,
        ),
    )


def run_aggregate(args: argparse.Namespace) -> None:
    """``--runs``: the seed aggregate of a sweep folder."""
    import shlex
    from pathlib import Path

    from siege_mj.cli.args import UsageError

    if args.algos is not None:
        raise UsageError("--runs aggregates the sweep's own algorithms: leave out --algos")
    # The runs were evaluated when their sweep ran ([eval]): an evaluation option here would
    # change nothing while the command line said it had.
    _refuse_task_options(
        args,
        "--runs aggregates the evaluations the sweep's trials made (its [eval] table)",
        {
            "--episodes": args.episodes,
            "--backend": None if args.backend == "mujoco" else args.backend,
            "--suite": args.suite,
        },
    )
    try:
        from siege_mj.reporting.runs import RunsError, write_runs_report
    except ImportError as err:
        raise UsageError(
            f"bench --runs needs rliable ({err}): pip install 'siege-mj[sweep]'"
        ) from None
    out = Path(args.out) if args.out else Path(args.runs) / "report"
    reps = [] if args.reps is None else ["--reps", str(args.reps)]
    command = shlex.join(["siege-mj", "bench", "--runs", args.runs, *reps, "--out", str(out)])
    try:
        write_runs_report(args.runs, out, command, reps=args.reps)
    except RunsError as err:
        raise UsageError(str(err)) from None


def run_suite(args: argparse.Namespace) -> None:
    """``--suite``: every task of a tier, one scorecard (siege_mj/reporting/scorecard.py)."""
    from siege_mj.reporting.scorecard import run_scorecard

    _refuse_task_options(
        args, "--suite plays each task as the suite defines it, on its own test seeds", {}
    )
    run_scorecard(
        args.out or "reports/scorecard",
        args.suite,
        algos=None if args.algos is None else comma_list(args.algos),
        episodes=args.episodes,
        backend=args.backend,
        progress=not args.no_progress,
        trust=args.trust,
    )


def _refuse_task_options(args: argparse.Namespace, why: str, more: dict[str, Any]) -> None:
    """A UsageError, ``why: leave out OPTION``, for the first task or seed option given (and the
    first of ``more``): a mode that fixes its episodes would ignore them."""
    from siege_mj.cli.args import UsageError

    given = {
        "--seed": args.seed,
        "--task": args.task,
        "--config": args.config,
        "--scenarios": args.scenarios,
        "--params": args.params,
        "--physics-profile": args.physics_profile,
        "--randomize": args.randomize or None,
        "--gap": args.gap or None,
        **more,
    }
    for option, value in given.items():
        if value is not None:
            raise UsageError(f"{why}: leave out {option}")
