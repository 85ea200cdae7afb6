"""``siege-mj demo``: the main job on embedded defaults, as a small report folder.

Traditional and every shipped learned policy (``baselines/checkpoints/*.policy.pt``) play the
paper's scenario (Fig. 8) in MuJoCo. Written to ``--out DIR`` (default ``reports/demo``):

- ``demo.mp4``: the episode, every policy side by side (same start, same physics), and
  ``demo.png``, its last frame;
- ``trajectories.png`` (Figs. 10/11), ``distances_angles.png`` (Figs. 12/13) and, when the shipped
  checkpoints have committed curves (``<algo>_curve.json``), ``training_curves.png`` (Fig. 9);
- ``metrics.json``: the paper-scenario episode of every policy, and (``--episodes N``, default 20)
  the success rate and Table 2 metrics with 95% intervals over N random starts;
- ``index.html``: one page with all of it (files referenced relative to DIR, no network).

With no shipped learned policy it runs traditional alone and says so. The wall time is printed.
"""

from __future__ import annotations

import shlex
import time
from pathlib import Path
from typing import Any

DEFAULT_OUT = "reports/demo"
DEFAULT_EPISODES = 20
SINGLE_SIZE = (480, 360)
TILE_SIZE = (320, 240)


def _tile_size(count: int) -> tuple[int, int]:
    return SINGLE_SIZE if count == 1 else TILE_SIZE


def run_demo(
    out_dir: str | Path = DEFAULT_OUT,
    algos: list[str] | None = None,
    backend: str = "mujoco",
    episodes: int = DEFAULT_EPISODES,
    max_frames: int | None = None,
    fps: float = 10.0,
    progress: bool = True,
    log: Any = print,
    trust: bool = False,
) -> dict[str, Any]:
    """Run the demo into ``out_dir``; returns the metrics.json payload.

    ``algos`` defaults to traditional plus every shipped policy; ``episodes`` random-start
    evaluation episodes per policy (0: none); ``max_frames`` caps the video (for quick checks).
    ``trust``: let SB3 zips among ``algos`` load.
    """
    import dataclasses

    from siege_mj.config import TaskConfig
    from siege_mj.evaluation.policies import resolve_policy
    from siege_mj.evaluation.runner import evaluate, run_config
    from siege_mj.files import make_folder, save_figure, write_json_atomic
    from siege_mj.reporting.bench import algorithm_metrics, make_readable, select_algorithms
    from siege_mj.reporting.plots import (
        distance_angle_figure,
        shipped_curves,
        training_curve_figure,
        trajectory_snapshots_figure,
    )
    from siege_mj.reporting.video import (
        hold_last,
        record_policies,
        render_recordings,
        write_png,
        write_video,
    )

    started = time.perf_counter()
    out_dir = Path(out_dir)
    if episodes < 0:
        raise ValueError(f"episodes must be >= 0, got {episodes}")
    algorithms, skipped = select_algorithms(algos, trust=trust)
    learned = [a.name for a in algorithms if a.source["kind"] != "builtin"]
    notes: list[str] = []
    if not learned:
        notes.append(
            "No shipped learned policy (baselines/checkpoints/*.policy.pt): the demo runs traditional alone."
        )
    notes += [f"{name} skipped: {reason}" for name, reason in skipped.items()]
    for note in notes:
        log(f"note: {note}")
    task = TaskConfig(scenarios="paper")
    policies = {a.name: resolve_policy(a.ref, task, trust=trust) for a in algorithms}

    # The paper scenario: one episode per policy, recorded, drawn and plotted.
    recordings = record_policies(list(policies.items()), 0, task, backend)
    for r in recordings:
        rec = r.record
        when = "" if rec["capture_time_s"] is None else f" at {rec['capture_time_s']:.1f} s"
        log(f"paper scenario, {r.policy}: {rec['outcome']}{when}")
    make_folder(out_dir)
    frames = render_recordings(recordings, _tile_size(len(recordings)), max_frames)
    files = {"video": "demo.mp4", "still": "demo.png"}
    write_video(out_dir / files["video"], hold_last(frames, 1.5, fps), fps)
    write_png(out_dir / files["still"], frames[-1])
    save_figure(trajectory_snapshots_figure(recordings), out_dir / "trajectories.png")
    save_figure(distance_angle_figure(recordings), out_dir / "distances_angles.png")
    files["trajectories"], files["distances_angles"] = "trajectories.png", "distances_angles.png"
    curves = shipped_curves(learned)
    if curves:
        save_figure(training_curve_figure(curves), out_dir / "training_curves.png")
        files["training_curves"] = "training_curves.png"
    elif learned:
        notes.append("No committed training curves (baselines/checkpoints/<algo>_curve.json).")

    # Random starts: success rate and Table 2 metrics with intervals.
    random_block: dict[str, Any] | None = None
    if episodes:
        random_task = dataclasses.replace(task, scenarios="random")
        seeds = list(range(episodes))
        random_block = {
            "episodes": episodes,
            "seeds": {"first": 0, "count": episodes},
            "algorithms": {},
        }
        for name, policy in policies.items():
            result = evaluate(
                policy, random_task, backend, seeds, progress=progress, policy_name=name
            )
            random_block["algorithms"][name] = {"metrics": algorithm_metrics(result.per_episode)}
            m = random_block["algorithms"][name]["metrics"]
            log(f"{episodes} random starts, {name}: success {m['success_rate']:.0%}")

    config = run_config("demo", task, backend, [0])
    config.pop("policy")
    payload: dict[str, Any] = {
        "siege_mj_version": config["siege_mj_version"],
        "command": shlex.join(
            [
                "siege-mj",
                "demo",
                "--out",
                str(out_dir),
                "--backend",
                backend,
                "--episodes",
                str(episodes),
            ]
            + (["--max-frames", str(max_frames)] if max_frames else [])
        ),
        "created_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "backend": backend,
        "algorithms": {a.name: {"source": a.source} for a in algorithms},
        "paper_scenario": {
            r.policy: {**r.record, "duration_s": float(r.times_s[-1])} for r in recordings
        },
        "paper_scenario_start": recordings[0].poses[0].tolist(),
        "random_scenarios": random_block,
        "skipped": skipped,
        "notes": notes,
        "config": config,
        "video": {
            "frames": len(frames),
            "size": [int(frames.shape[2]), int(frames.shape[1])],
            "fps": fps,
        },
        "files": files,
    }
    payload["wall_s"] = time.perf_counter() - started
    (out_dir / "index.html").write_text(demo_html(payload))
    make_readable(write_json_atomic(out_dir / "metrics.json", payload))
    log(f"wrote {out_dir}/index.html, {files['video']}, metrics.json and plots")
    log(f"demo wall time: {payload['wall_s']:.1f} s")
    return payload


def demo_html(payload: dict[str, Any]) -> str:
    """index.html of a demo run."""
    import html

    from siege_mj.reporting.report import (
        config_lines,
        fmt_value,
        html_definitions,
        html_image,
        html_page,
        html_table,
        html_video,
        metrics_rows,
    )

    files = payload["files"]
    body = [
        "<h1>siege-mj demo</h1>",
        "<p>Cooperative capture of an evading two-wheel UGV by three pursuers: every available "
        "policy on the paper's start (Fig. 8), in the "
        f"{html.escape(payload['backend'])} backend, same physics.</p>",
    ]
    if payload["notes"]:
        items = "".join(f"<li>{html.escape(n)}</li>" for n in payload["notes"])
        body.append(f'<div class="note"><ul>{items}</ul></div>')
    rows = []
    for name, rec in payload["paper_scenario"].items():
        rows.append(
            [
                name,
                rec["outcome"],
                fmt_value(rec["capture_time_s"], 1),
                fmt_value(rec["formation_time_s"], 1),
                fmt_value(rec["path_length_m"]),
                fmt_value(rec["duration_s"], 1),
            ]
        )
    body += [
        "<h2>The paper scenario</h2>",
        html_video(files["video"], files["still"]),
        '<p class="muted">Top-down view following the group. Trails: paths so far. Polygon: the '
        "pursuers in bearing order around the target (grey forming, amber encircled, green "
        "captured). Red circles: the capture band around the target; red cross: its endpoint. "
        "Panel: time, distance d and neighbour angle θ of each pursuer (green inside the band / "
        "tolerance).</p>",
        html_table(
            [
                "policy",
                "outcome",
                "capture time / s",
                "formation time / s",
                "path length / m",
                "episode / s",
            ],
            rows,
        ),
        "<h2>Trajectory snapshots (Figs. 10/11)</h2>",
        html_image(files["trajectories"], "trajectory snapshots"),
        "<h2>Distances and neighbour angles (Figs. 12/13)</h2>",
        html_image(files["distances_angles"], "distances and neighbour angles"),
    ]
    if "training_curves" in files:
        body += [
            "<h2>Training curves (Fig. 9)</h2>",
            html_image(files["training_curves"], "training curves"),
        ]
    block = payload["random_scenarios"]
    if block:
        headers, table_rows = metrics_rows(block["algorithms"])
        body += [
            f"<h2>{block['episodes']} random starts (seeds 0..{block['episodes'] - 1})</h2>",
            html_table(headers, table_rows),
            '<p class="muted">Mean or rate [95% interval]; <code>siege-mj bench</code> runs the full '
            "comparison.</p>",
            html_definitions(),
        ]
    body += [
        "<h2>Configuration</h2>",
        "<ul>"
        + "".join(f"<li>{html.escape(line)}</li>" for line in config_lines(payload["config"])[2:])
        + "</ul>",
        f"<pre>{html.escape(payload['command'])}</pre>",
        f'<p class="muted">siege-mj {html.escape(payload["siege_mj_version"])}, '
        f"{html.escape(payload['created_utc'])}, wall time {payload['wall_s']:.0f} s. "
        'Data: <a href="metrics.json">metrics.json</a>.</p>',
    ]
    return html_page("siege-mj demo", "\n".join(body))
