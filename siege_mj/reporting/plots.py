"""Figures like the paper's (matplotlib, Agg; no pyplot state, so safe in tests and threads).

- :func:`training_curve_figure`: episode reward and evaluation success rate against environment
  steps (Fig. 9), from training run folders (:func:`load_run_curve`: ``eval_history.json`` and the
  ``monitor_*.csv`` files of :mod:`siege_mj.training.run`) or committed curve files
  (``baselines/checkpoints/<algo>_curve.json``, :func:`load_curve_file`);
- :func:`trajectory_snapshots_figure`: the paths of every vehicle up to t1 < t2 < t3 with the
  capture polygon at each time (Figs. 10/11);
- :func:`distance_angle_figure`: pursuer-target distances with the capture band shaded, and
  neighbour angles with 360°/n ± tolerance shaded, over time (Figs. 12/13);
- :func:`bench_figure`: success rates with their 95% intervals and the outcome mix per algorithm.

A curve is a dict ``{"steps": [...], "success_rate": [...], "episode_reward_steps": [...],
"episode_reward": [...]}`` (lists of equal length pairwise); :data:`CURVE_KEYS`.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from siege_mj.reporting.video import EpisodeRecording

CURVE_KEYS = ("steps", "success_rate", "episode_reward_steps", "episode_reward")
OUTCOME_COLOURS = {
    "captured": "#2ca25f",
    "collision": "#d7301f",
    "too_far": "#fdae6b",
    "escaped": "#6a51a3",
    "timeout": "#969696",
}


class CurveError(ValueError):
    """A training-curve file or run folder cannot be read; the message names the file."""


# -- training curves -------------------------------------------------------------------------


def read_monitor_csvs(paths: Sequence[str | Path]) -> tuple[list[int], list[float]]:
    """(cumulative env steps at each episode end, episode reward) from SB3 Monitor files.

    Episodes of all files are merged in the order they ended (column ``t``); the step count adds
    up every episode's length (``l``), which is the run's total step count when episodes of
    parallel envs are interleaved by end time.
    """
    episodes: list[tuple[float, int, float]] = []
    for path in paths:
        path = Path(path)
        try:
            lines = path.read_text().splitlines()
        except OSError as err:
            raise CurveError(f"{path}: cannot read ({err})") from None
        body = [line for line in lines if not line.startswith("#")]
        # SB3's Monitor leaves out the header when it appends to a file (resumed runs before 0.1.1).
        fieldnames = None if body and body[0].startswith("r,") else ["r", "l", "t"]
        for row_number, row in enumerate(
            csv.DictReader(body, fieldnames=fieldnames, restkey="extra"), start=2
        ):
            try:
                episodes.append((float(row["t"]), int(row["l"]), float(row["r"])))
            except (KeyError, TypeError, ValueError):
                raise CurveError(
                    f"{path}: row {row_number}: expected numeric columns r, l, t, got {row}"
                ) from None
    episodes.sort(key=lambda e: e[0])
    steps = np.cumsum([e[1] for e in episodes]).tolist()
    return [int(s) for s in steps], [e[2] for e in episodes]


def _read_json(path: Path, what: str) -> Any:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as err:
        raise CurveError(f"{path}: cannot read {what} ({err})") from None


def load_training_curve(
    eval_history: str | Path | None, monitor_csvs: Sequence[str | Path] = ()
) -> dict[str, list[float]]:
    """A curve dict from a run's ``eval_history.json`` and its monitor csv files (either optional)."""
    curve: dict[str, list[float]] = {key: [] for key in CURVE_KEYS}
    if eval_history is not None:
        path = Path(eval_history)
        history = _read_json(path, "an evaluation history")
        if not isinstance(history, list):
            raise CurveError(f"{path}: expected a JSON list of evaluation points")
        for i, point in enumerate(history):
            try:
                curve["steps"].append(int(point["step"]))
                curve["success_rate"].append(float(point["success_rate"]))
            except (KeyError, TypeError, ValueError):
                raise CurveError(f"{path}: entry {i} lacks a numeric step / success_rate") from None
    if monitor_csvs:
        steps, rewards = read_monitor_csvs(monitor_csvs)
        curve["episode_reward_steps"], curve["episode_reward"] = steps, rewards
    return curve


def load_run_curve(run_dir: str | Path) -> dict[str, list[float]]:
    """The curve of a training run folder (``eval_history.json``, ``monitor_*.csv``)."""
    run_dir = Path(run_dir)
    history = run_dir / "eval_history.json"
    monitors = sorted(run_dir.glob("monitor_*.csv"))
    if not history.exists() and not monitors:
        raise CurveError(
            f"{run_dir}: no eval_history.json or monitor_*.csv (not a training run folder?)"
        )
    return load_training_curve(history if history.exists() else None, monitors)


def load_curve_file(path: str | Path) -> dict[str, list[float]]:
    """A committed curve file (JSON object with :data:`CURVE_KEYS`; missing keys count as empty)."""
    path = Path(path)
    data = _read_json(path, "a training curve")
    if not isinstance(data, dict):
        raise CurveError(f"{path}: expected a JSON object with keys {', '.join(CURVE_KEYS)}")
    curve = {key: list(data.get(key, [])) for key in CURVE_KEYS}
    check_curve(curve, str(path))
    return curve


def check_curve(curve: Mapping[str, Sequence[float]], where: str = "curve") -> None:
    """Raise CurveError unless the paired lists have equal lengths."""
    for x, y in (("steps", "success_rate"), ("episode_reward_steps", "episode_reward")):
        if len(curve.get(x, [])) != len(curve.get(y, [])):
            raise CurveError(
                f"{where}: {x} has {len(curve.get(x, []))} values, {y} has {len(curve.get(y, []))}"
            )


def shipped_curves(names: Sequence[str], folder: str | Path | None = None) -> dict[str, dict]:
    """``<folder>/<name>_curve.json`` of each name that has one (default: the checkpoint folder)."""
    if folder is None:
        from siege_mj.evaluation.policies import CHECKPOINT_DIR

        folder = CHECKPOINT_DIR
    curves = {}
    for name in names:
        path = Path(folder) / f"{name}_curve.json"
        if path.is_file():
            curves[name] = load_curve_file(path)
    return curves


def _smooth(values: Sequence[float], window: int) -> np.ndarray:
    values = np.asarray(values, dtype=float)
    if window <= 1 or len(values) < 2:
        return values
    window = min(window, len(values))
    kernel = np.ones(window)
    # Trailing mean over the last `window` episodes (fewer at the start).
    sums = np.convolve(values, kernel)[: len(values)]
    counts = np.convolve(np.ones(len(values)), kernel)[: len(values)]
    return sums / counts


def training_curve_figure(
    curves: Mapping[str, Mapping[str, Sequence[float]]], smooth_episodes: int = 50
) -> Figure:
    """Fig. 9: episode reward (trailing mean over ``smooth_episodes``) and eval success vs steps."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 3.8), layout="constrained")
    ax_reward, ax_success = fig.subplots(1, 2)
    for j, (name, curve) in enumerate(curves.items()):
        check_curve(curve, name)
        colour = f"C{j}"
        if len(curve.get("episode_reward", [])):
            ax_reward.plot(
                curve["episode_reward_steps"],
                _smooth(curve["episode_reward"], smooth_episodes),
                color=colour,
                label=name,
                lw=1.3,
            )
        if len(curve.get("success_rate", [])):
            ax_success.plot(
                curve["steps"],
                100 * np.asarray(curve["success_rate"], float),
                "o-",
                color=colour,
                label=name,
                ms=3,
                lw=1.3,
            )
    ax_reward.set(
        xlabel="environment steps",
        ylabel=f"episode reward (mean of last {smooth_episodes})",
        title="Training reward",
    )
    ax_success.set(
        xlabel="environment steps",
        ylabel="success rate / %",
        title="Evaluation success",
        ylim=(-3, 103),
    )
    for ax in (ax_reward, ax_success):
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8)
    return fig


# -- trajectories ----------------------------------------------------------------------------


def snapshot_times(recording: EpisodeRecording, count: int = 3) -> list[float]:
    """``count`` evenly spaced times ending at the episode's end (t1 < t2 < ... = end)."""
    end = float(recording.times_s[-1])
    return [end * (k + 1) / count for k in range(count)]


def _frame_at(recording: EpisodeRecording, t: float) -> int:
    return int(np.clip(np.searchsorted(recording.times_s, t - 1e-9), 0, recording.n_frames - 1))


def _vehicle_style(recording: EpisodeRecording) -> list[tuple[str, tuple[float, float, float]]]:
    from siege_mj.reporting.video import vehicle_label
    from siege_mj.sim.scene import vehicle_colour

    return [(vehicle_label(v), vehicle_colour(v)) for v in recording.vehicles]


def _draw_state(ax: Any, recording: EpisodeRecording, k: int) -> None:
    from matplotlib.patches import Circle, Polygon

    styles = _vehicle_style(recording)
    poses = recording.poses
    for i, (label, colour) in enumerate(styles):
        ax.plot(poses[: k + 1, i, 0], poses[: k + 1, i, 1], color=colour, lw=1.4, label=label)
        x, y, yaw = poses[k, i]
        ax.plot(x, y, "s" if label == "T" else "o", color=colour, ms=7, mec="k", mew=0.6)
        ax.annotate(
            "",
            (x + 0.12 * math.cos(yaw), y + 0.12 * math.sin(yaw)),
            (x, y),
            arrowprops={"arrowstyle": "->", "color": colour, "lw": 1.2},
        )
    target = poses[k, -1, :2]
    cap = recording.capture
    for radius in (cap.d_min_m, cap.d_max_m):
        ax.add_patch(Circle(target, radius, fill=False, ls=":", lw=0.8, color="#d62728"))
    if recording.captured_now[k]:
        edge = "#2ca25f"
    elif recording.encircled[k]:
        edge = "#f0a000"
    else:
        edge = "0.35"
    corners = poses[k, recording.order[k], :2]
    ax.add_patch(Polygon(corners, closed=True, fill=False, ec=edge, lw=1.6, ls="--"))
    ax.plot(*recording.endpoint, "x", color="#d62728", ms=8, mew=2)


def _trajectory_limits(recordings: Sequence[EpisodeRecording], margin: float = 0.3) -> tuple:
    xy = np.concatenate([r.poses[:, :, :2].reshape(-1, 2) for r in recordings])
    lo, hi = xy.min(axis=0) - margin, xy.max(axis=0) + margin
    return (lo[0], hi[0]), (lo[1], hi[1])


def trajectory_snapshots_figure(
    recordings: Sequence[EpisodeRecording],
    times_s: Sequence[float] | None = None,
    count: int = 3,
) -> Figure:
    """Figs. 10/11: one row per recording, one panel per time: paths so far and capture polygon.

    ``times_s`` defaults to :func:`snapshot_times` of each recording (so the last panel is the
    episode's end). The polygon is dashed grey while forming, amber when encircled, green when
    captured; dotted circles are the capture band around T; x marks T's endpoint.
    """
    from matplotlib.figure import Figure

    if not recordings:
        raise ValueError("no recordings to plot")
    columns = len(times_s) if times_s is not None else count
    fig = Figure(figsize=(3.3 * columns, 3.2 * len(recordings) + 0.3), layout="constrained")
    axes = np.atleast_2d(fig.subplots(len(recordings), columns, squeeze=False))
    xlim, ylim = _trajectory_limits(recordings)
    for row, recording in enumerate(recordings):
        times = list(times_s) if times_s is not None else snapshot_times(recording, count)
        for col, t in enumerate(times):
            ax = axes[row, col]
            k = _frame_at(recording, t)
            _draw_state(ax, recording, k)
            ax.set_xlim(*xlim)
            ax.set_ylim(*ylim)
            ax.set_aspect("equal")
            ax.grid(alpha=0.25)
            ax.set_title(
                f"{recording.policy}: t = {recording.times_s[k]:.1f} s ({recording.status(k)})",
                fontsize=9,
            )
            ax.set_xlabel("x / m", fontsize=8)
            if col == 0:
                ax.set_ylabel("y / m", fontsize=8)
            ax.tick_params(labelsize=7)
        axes[row, 0].legend(fontsize=7, loc="best")
    return fig


def distance_angle_figure(recordings: Sequence[EpisodeRecording]) -> Figure:
    """Figs. 12/13: d_Pi(t) with the capture band shaded; neighbour angles with 360°/n ± tol."""
    from matplotlib.figure import Figure

    if not recordings:
        raise ValueError("no recordings to plot")
    fig = Figure(figsize=(10, 2.9 * len(recordings) + 0.3), layout="constrained")
    axes = np.atleast_2d(fig.subplots(len(recordings), 2, squeeze=False))
    for row, recording in enumerate(recordings):
        styles = _vehicle_style(recording)[:-1]
        cap = recording.capture
        ideal = 360.0 / recording.n_pursuers
        t = recording.times_s
        ax_d, ax_a = axes[row]
        ax_d.axhspan(cap.d_min_m, cap.d_max_m, color="#2ca25f", alpha=0.18, label="capture band")
        ax_a.axhspan(
            ideal - cap.angle_tol_deg,
            ideal + cap.angle_tol_deg,
            color="#2ca25f",
            alpha=0.18,
            label=f"{ideal:.0f}° ± {cap.angle_tol_deg:.0f}°",
        )
        for i, (label, colour) in enumerate(styles):
            ax_d.plot(t, recording.distances_m[:, i], color=colour, lw=1.4, label=f"d {label}")
            ax_a.plot(
                t, recording.neighbour_angles_deg[:, i], color=colour, lw=1.4, label=f"θ at {label}"
            )
        for ax in (ax_d, ax_a):
            if recording.record.get("capture_time_s") is not None:
                ax.axvline(recording.record["capture_time_s"], color="k", ls="--", lw=0.8)
            if recording.record.get("formation_time_s") is not None:
                ax.axvline(recording.record["formation_time_s"], color="#f0a000", ls=":", lw=1.0)
            ax.grid(alpha=0.3)
            ax.set_xlabel("t / s")
            ax.legend(fontsize=7, loc="upper right")
        ax_d.set_ylabel("pursuer-target distance / m")
        ax_a.set_ylabel("neighbour angle θ_iTj / °")
        ax_d.set_title(f"{recording.policy}: distances ({recording.outcome})", fontsize=9)
        ax_a.set_title(f"{recording.policy}: neighbour angles", fontsize=9)
        top = float(np.nanmax(recording.neighbour_angles_deg)) if recording.n_frames else 0.0
        ax_a.set_ylim(0, max(180.0, 1.08 * top))
    return fig


# -- benchmark summary -----------------------------------------------------------------------


def bench_figure(results: Mapping[str, Any]) -> Figure:
    """Success rate with its Wilson interval, and the outcome mix, per algorithm of a bench run."""
    from matplotlib.figure import Figure

    algos = list(results["algorithms"])
    fig = Figure(figsize=(10, 3.4), layout="constrained")
    ax_s, ax_o = fig.subplots(1, 2)
    x = np.arange(len(algos))
    rates = [100 * results["algorithms"][a]["metrics"]["success_rate"] for a in algos]
    cis = [results["algorithms"][a]["metrics"]["success_rate_ci95"] for a in algos]
    low = [r - 100 * c[0] for r, c in zip(rates, cis, strict=True)]
    high = [100 * c[1] - r for r, c in zip(rates, cis, strict=True)]
    ax_s.bar(x, rates, width=0.5, color="#2ca25f", alpha=0.8)
    ax_s.errorbar(x, rates, yerr=[low, high], fmt="none", ecolor="k", capsize=4)
    paper = results.get("paper_table2", {})
    for j, algo in enumerate(algos):
        ref = paper.get(algo)
        if ref is not None:
            ax_s.plot(j, ref["success_rate"] * 100, "D", color="#d7301f", ms=6)
    ax_s.plot([], [], "D", color="#d7301f", ms=6, label="paper Table 2")
    ax_s.legend(fontsize=8, loc="lower right")
    ax_s.set_xticks(x, algos)
    ax_s.set(ylabel="success rate / %", ylim=(0, 105), title="Success (95% Wilson interval)")
    bottom = np.zeros(len(algos))
    for outcome, colour in OUTCOME_COLOURS.items():
        key = "success_rate" if outcome == "captured" else _rate_key(outcome)
        values = np.array([100 * results["algorithms"][a]["metrics"][key] for a in algos])
        ax_o.bar(x, values, width=0.5, bottom=bottom, color=colour, label=outcome)
        bottom += values
    ax_o.set_xticks(x, algos)
    ax_o.set(ylabel="episodes / %", ylim=(0, 100), title="Outcomes")
    ax_o.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    for ax in (ax_s, ax_o):
        ax.grid(axis="y", alpha=0.3)
    return fig


def _rate_key(outcome: str) -> str:
    return {"escaped": "escape_rate"}.get(outcome, f"{outcome}_rate")
