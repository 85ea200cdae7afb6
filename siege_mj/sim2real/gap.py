"""Robustness to the sim-to-real gap (``siege-mj gap``): a policy across wheel friction and latency
levels, and its transfer between the kinematic and MuJoCo backends.

Every level plays the same seeded episodes; only the physics changes.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from siege_mj.config import PhysicsParams, TaskConfig
from siege_mj.files import make_folder, save_figure

if TYPE_CHECKING:
    from siege_mj.evaluation.policies import Policy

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
    trust: bool = False,
    policy: Policy | None = None,
) -> list[GapRow]:
    """Rows for: each friction (MuJoCo, no latency), each latency (nominal friction), the kinematic twin.

    ``policy_name`` is resolved once (:func:`resolve_policy`; ``trust``: let it load an SB3 zip)
    unless ``policy`` is that policy already.
    """
    from siege_mj.evaluation.policies import resolve_policy
    from siege_mj.evaluation.runner import evaluate

    # Once, before any episode: a condition changes the physics only, which no policy reads.
    if policy is None:
        policy = resolve_policy(policy_name, task, trust=trust)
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


def write_gap_report(out_dir: Path, policy_name: str, rows: Sequence[GapRow]) -> list[Path]:
    """Write gap.md (the table), gap.json (the rows) and gap.png (the plot) into ``out_dir``;
    returns their paths in that order."""
    make_folder(out_dir)
    table, data = out_dir / "gap.md", out_dir / "gap.json"
    table.write_text(markdown_table(policy_name, rows))
    data.write_text(
        json.dumps({"policy": policy_name, "rows": [dataclasses.asdict(r) for r in rows]}, indent=1)
    )
    return [table, data, plot(policy_name, rows, out_dir / "gap.png")]
