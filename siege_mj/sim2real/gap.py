"""Robustness to the sim-to-real gap (``siege-mj gap``): a policy across wheel friction and latency
levels, and its transfer between the kinematic and MuJoCo backends.

Every level plays the same seeded episodes; only the physics changes.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from siege_mj.config import PhysicsParams, TaskConfig
from siege_mj.files import save_figure

DEFAULT_FRICTIONS = (0.3, 0.5, 0.7, 1.0)
DEFAULT_LATENCIES_S = (0.0, 0.05, 0.1)


@dataclasses.dataclass(frozen=True)
class GapRow:
    """One condition's evaluation."""

    condition: str
    backend: str
    wheel_friction: float
    actuation_latency_s: float
    episodes: int
    success_rate: float
    success_rate_ci95: tuple[float, float]
    capture_time_s: float | None
    collision_rate: float


def robustness(
    policy_name: str,
    task: TaskConfig,
    frictions: Sequence[float] = DEFAULT_FRICTIONS,
    latencies_s: Sequence[float] = DEFAULT_LATENCIES_S,
    episodes: int = 50,
    seed: int = 0,
    progress: bool = True,
) -> list[GapRow]:
    """Rows for: each friction (MuJoCo, no latency), each latency (nominal friction), the kinematic twin."""
    from siege_mj.evaluation.policies import resolve_policy
    from siege_mj.evaluation.runner import evaluate

    seeds = range(seed, seed + episodes)
    nominal = task.physics
    conditions: list[tuple[str, str, PhysicsParams]] = [
        (
            f"friction {mu:g}",
            "mujoco",
            dataclasses.replace(nominal, wheel_friction=mu, actuation_latency_s=0.0),
        )
        for mu in frictions
    ]
    conditions += [
        (
            f"latency {lat * 1e3:g} ms",
            "mujoco",
            dataclasses.replace(nominal, actuation_latency_s=lat),
        )
        for lat in latencies_s
    ]
    conditions.append(("kinematic twin (eq. 1)", "kinematic", nominal))
    rows = []
    for label, backend, physics in conditions:
        condition_task = dataclasses.replace(task, physics=physics)
        policy = resolve_policy(policy_name, condition_task)
        summary = evaluate(
            policy,
            condition_task,
            backend,
            seeds,
            progress=progress,
            policy_name=f"{policy_name} {label}",
        ).summary
        rows.append(
            GapRow(
                condition=label,
                backend=backend,
                wheel_friction=physics.wheel_friction,
                actuation_latency_s=physics.actuation_latency_s,
                episodes=episodes,
                success_rate=summary["success_rate"],
                success_rate_ci95=tuple(summary["success_rate_ci95"]),
                capture_time_s=summary["capture_time_s"],
                collision_rate=summary["collision_rate"],
            )
        )
    return rows


def markdown_table(policy_name: str, rows: Sequence[GapRow]) -> str:
    """The robustness table in Markdown."""
    lines = [
        f"Robustness of `{policy_name}` ({rows[0].episodes} seeded episodes per row)",
        "",
        "| condition | backend | success | 95% CI | capture time / s | collision rate |",
        "|---|---|---|---|---|---|",
    ]
    for row in rows:
        low, high = row.success_rate_ci95
        capture = f"{row.capture_time_s:.2f}" if row.capture_time_s is not None else "-"
        lines.append(
            f"| {row.condition} | {row.backend} | {row.success_rate:.0%} | [{low:.0%}, {high:.0%}] | {capture} | {row.collision_rate:.0%} |"
        )
    return "\n".join(lines) + "\n"


def plot(policy_name: str, rows: Sequence[GapRow], path: Path) -> Path:
    """Success rate (with its interval) against friction and against latency."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(9, 3.5), sharey=True)
    for ax, key, label, scale in (
        (axes[0], "friction", "wheel sliding friction", 1.0),
        (axes[1], "latency", "actuation latency / ms", 1e3),
    ):
        selected = [r for r in rows if r.condition.startswith(key)]
        x = [
            (r.wheel_friction if key == "friction" else r.actuation_latency_s) * scale
            for r in selected
        ]
        y = [r.success_rate for r in selected]
        err = [
            [r.success_rate - r.success_rate_ci95[0] for r in selected],
            [r.success_rate_ci95[1] - r.success_rate for r in selected],
        ]
        ax.errorbar(x, y, yerr=err, marker="o", capsize=3)
        ax.set(xlabel=label, ylim=(0, 1.05))
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("success rate (95% Wilson CI)")
    fig.suptitle(f"{policy_name}: robustness to the sim-to-real gap")
    fig.tight_layout()
    path = save_figure(fig, path, dpi=110)
    plt.close(fig)
    return path


def add_parser(subparsers: Any) -> None:
    """The ``gap`` sub-command."""
    parser = subparsers.add_parser(
        "gap",
        help="robustness of a policy to wheel friction, latency and the kinematic/MuJoCo gap",
        description=(
            "Evaluate POLICY on the same seeded episodes at several wheel friction levels, several "
            "actuation latencies, and on the kinematic twin; write a robustness table (Markdown and "
            "JSON) and a plot to --out."
        ),
    )
    parser.add_argument(
        "policy", metavar="POLICY", help="traditional, a shipped name or a checkpoint path"
    )
    parser.add_argument("--frictions", default=",".join(f"{f:g}" for f in DEFAULT_FRICTIONS))
    parser.add_argument(
        "--latencies", default=",".join(f"{f:g}" for f in DEFAULT_LATENCIES_S), help="seconds"
    )
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--scenarios", default="random")
    parser.add_argument("--params", metavar="FILE.toml", help="base physics (default: nominal)")
    parser.add_argument("--out", metavar="DIR", type=Path, default=Path("reports/gap"))
    parser.add_argument("--no-progress", action="store_true")
    parser.set_defaults(handler=_run)


def _numbers(text: str, name: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise ValueError(f"--{name}: expected comma-separated numbers, got {text!r}") from None
    if not values or not all(math.isfinite(v) and v >= 0 for v in values):
        raise ValueError(f"--{name}: expected finite numbers >= 0, got {text!r}")
    return values


def _run(args: Any) -> None:
    from siege_mj.config import load_params_file

    if args.episodes < 1:
        raise ValueError("--episodes must be >= 1")
    task = TaskConfig(scenarios=args.scenarios)
    if args.params:
        task = load_params_file(args.params).apply(task)
    rows = robustness(
        args.policy,
        task,
        _numbers(args.frictions, "frictions"),
        _numbers(args.latencies, "latencies"),
        args.episodes,
        args.seed,
        progress=not args.no_progress,
    )
    table = markdown_table(args.policy, rows)
    print(table, end="")
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "gap.md").write_text(table)
    (args.out / "gap.json").write_text(
        json.dumps({"policy": args.policy, "rows": [dataclasses.asdict(r) for r in rows]}, indent=1)
    )
    print(
        f"wrote {args.out / 'gap.md'}, gap.json and {plot(args.policy, rows, args.out / 'gap.png').name}"
    )
