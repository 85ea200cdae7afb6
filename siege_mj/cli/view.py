"""``siege-mj view``: watch policies play the task live in MuJoCo Studio (siege_mj/reporting/studio.py)."""

from __future__ import annotations

import argparse
import dataclasses
from typing import Any

from siege_mj.cli.args import (
    UsageError,
    add_scenarios,
    add_task_options,
    add_trust_checkpoint,
    comma_list,
    finite_float,
    positive_int,
    seed,
    task_from_args,
)

MAX_HOLD_S = 86400.0
CONTROLS = (
    "Space pauses, Right plays one step, -/= change the speed, Backspace restarts the episode, "
    "N starts the next seed, P switches policy; the panel has the same buttons"
)


def _port(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a port number, got {text!r}") from None
    if not 0 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"a port is 0..65535, got {value}")
    return value


def add_parser(subparsers: Any) -> None:
    """The ``view`` sub-command."""
    p = subparsers.add_parser(
        "view",
        help="watch policies play the task live (MuJoCo Studio: browser or desktop)",
        description=(
            "Play the task live with POLICY driving the pursuers, episode after episode (seed S, "
            "then S+1, ...), in real time or faster or slower. With --web (the default where no "
            "display exists) MuJoCo Studio's web viewer is served on localhost and its URL "
            "printed; with a display the desktop Studio window opens. The scene shows each "
            "vehicle's trail, the capture band around the target, its endpoint and the "
            "encirclement polygon (grey forming, amber encircled, green captured); a panel "
            "shows time, status, distances and neighbour angles, and each policy's tally. "
            f"Controls: {CONTROLS}. Ctrl-C stops it. The kinematic backend is shown through "
            "the same MJCF with the poses written each step."
        ),
    )
    p.add_argument(
        "policy",
        metavar="POLICY",
        help="'traditional', a shipped policy name, a policy file or module:function; several, "
        "comma-separated, to switch between on the same episodes",
    )
    add_scenarios(p, "start conditions (default: paper, the Fig. 8 start; random with --n)")
    add_task_options(p, scenarios=False)
    p.add_argument(
        "--n",
        type=positive_int,
        metavar="N",
        help="team size: N pursuers (random starts unless --scenarios or --config say otherwise)",
    )
    p.add_argument(
        "--seed", type=seed, default=0, metavar="S", help="first episode seed (default 0)"
    )
    p.add_argument(
        "--web",
        action="store_true",
        help="serve the web viewer even where a display exists (default without a display)",
    )
    p.add_argument(
        "--port",
        type=_port,
        default=0,
        metavar="P",
        help="web viewer port (default 0: the first free port from 8080)",
    )
    p.add_argument(
        "--host",
        default="127.0.0.1",
        metavar="ADDR",
        help="interface the web viewer listens on (default 127.0.0.1: this machine only; "
        "0.0.0.0 for every interface; the viewer has no authentication)",
    )
    p.add_argument(
        "--speed",
        type=lambda text: finite_float(text, 0.01, 100.0),
        default=1.0,
        metavar="X",
        help="playback speed, a factor of real time (default 1)",
    )
    p.add_argument(
        "--hold",
        type=lambda text: finite_float(text, 0.0, MAX_HOLD_S),
        metavar="SECONDS",
        help="how long an ended episode stays before the next seed starts (default 1.5; N "
        "starts it at once)",
    )
    p.add_argument("--paused", action="store_true", help="start paused (Space or Step to go on)")
    add_trust_checkpoint(p)
    p.set_defaults(handler=run)


def _task(args: argparse.Namespace) -> Any:
    from siege_mj.config import ConfigError
    from siege_mj.task.scenarios import check_team_sizes

    if args.task is None and args.scenarios is None and args.config is None:
        args.scenarios = "random" if args.n not in (None, 3) else "paper"
    task = task_from_args(args)
    if args.n is None or args.n == task.n_pursuers:
        return task
    if args.task is not None:
        raise UsageError(
            f"--task {args.task} has {task.n_pursuers} pursuers; leave out --n or pick a task "
            "of that size (siege-mj tasks)"
        )
    try:
        check_team_sizes(task, (args.n,))
    except ConfigError:
        raise UsageError(
            f"--n {args.n}: the starts {task.scenarios!r} fix the team size at "
            f"{task.n_pursuers}; use --scenarios random (or wide) for other sizes"
        ) from None
    return dataclasses.replace(task, n_pursuers=args.n)


def run(args: argparse.Namespace) -> None:
    """Resolve the policies and the task, then show them live until Ctrl-C."""
    from siege_mj.evaluation.policies import resolve_policy
    from siege_mj.reporting.live import LiveSession, Playback
    from siege_mj.reporting.report import policy_label
    from siege_mj.sim.rendering import has_display

    task = _task(args)
    names = comma_list(args.policy)
    policies = [(policy_label(n), resolve_policy(n, task, trust=args.trust)) for n in names]
    session = LiveSession(task, args.backend, policies, seed=args.seed)
    hold = {} if args.hold is None else {"hold_s": args.hold}
    playback = Playback(session, speed=args.speed, paused=args.paused, **hold)
    label = ", ".join(name for name, _ in policies)

    def ready(where: str) -> None:
        print(f"siege-mj view: {label} on {where}", flush=True)
        print(f"  {CONTROLS}; Ctrl-C stops", flush=True)

    try:
        if args.web or not has_display():
            from siege_mj.reporting.studio import serve_web

            host = "localhost" if args.host in ("127.0.0.1", "::1", "localhost") else args.host
            serve_web(
                playback,
                port=args.port,
                host=args.host,
                on_ready=lambda p: ready(f"http://{host}:{p}/"),
            )
        else:
            from siege_mj.reporting.desktop import serve_desktop

            serve_desktop(playback, on_ready=lambda: ready("the MuJoCo viewer window"))
    except KeyboardInterrupt:
        print("siege-mj view: stopped", flush=True)
