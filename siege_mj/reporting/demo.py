"""``siege-mj demo``: the main job on embedded defaults, as a small report folder.

Traditional and every shipped learned policy (``baselines/checkpoints/``: the ``.policy.pt`` files
and the team algorithms' ``.agent.pt``) play the paper's scenario (Fig. 8) in MuJoCo, and the team
policies (the shipped ``team_ppo``, the scripted ``traditional_team``) a start with six pursuers.
Written to ``--out DIR`` (default ``reports/demo``):

- ``demo.mp4``: the paper episode, every policy side by side (same start, same physics), and
  ``demo.png``, its last frame; ``team_n6.mp4`` and ``team_n6.png``: the same for the team
  policies at n = 6 (random start :data:`TEAM_SEED`);
- ``trajectories.png`` (Figs. 10/11), ``distances_angles.png`` (Figs. 12/13) and, when the shipped
  checkpoints have committed curves (``<algo>_curve.json``), ``training_curves.png`` (Fig. 9);
- ``metrics.json``: the paper-scenario episode of every policy, the n = 6 episode of the team
  policies, and (``--episodes N``, default 20) the success rate and Table 2 metrics with 95%
  intervals over N random starts, at n = 3 for every policy and at n = 6 for the team policies;
- ``index.html``: one page with all of it (files referenced relative to DIR, no network).

A registered algorithm with nothing shipped is left out with one plain sentence saying so; with no
shipped learned policy at all the demo runs traditional alone. The wall time is printed.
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
# The six-pursuer clip: the team policies on random start 0 (the bench's first episode at n = 6).
TEAM_PURSUERS = 6
TEAM_SEED = 0
TEAM_POLICIES = ("team_ppo", "traditional_team")


def _tile_size(count: int) -> tuple[int, int]:
    return SINGLE_SIZE if count == 1 else TILE_SIZE


def _team_policies(requested: list[str] | None, trust: bool) -> list[Any]:
    """The policies of the n = 6 clip: :data:`TEAM_POLICIES` that exist here (by default), or the
    requested ones that can play any team size."""
    from siege_mj.evaluation.policies import POLICY_FACTORIES, SHIPPED_AGENT_POLICIES
    from siege_mj.reporting.bench import select_algorithms

    available = {*SHIPPED_AGENT_POLICIES, *POLICY_FACTORIES}
    wanted = TEAM_POLICIES if requested is None else requested
    names = [name for name in wanted if name in available and name != "traditional"]
    return select_algorithms(names, trust=trust)[0] if names else []


def _clip(
    policies: dict[str, Any],
    task: Any,
    seed: int,
    backend: str,
    out_dir: Path,
    stem: str,
    max_frames: int | None,
    fps: float,
) -> tuple[list[Any], dict[str, str], dict[str, Any]]:
    """Record episode ``seed`` of every policy, write ``stem.mp4`` and its last frame
    ``stem.png``; (recordings, {"video", "still"}, {"frames", "size"} of the video)."""
    from siege_mj.reporting.video import (
        hold_last,
        record_policies,
        render_recordings,
        write_png,
        write_video,
    )

    recordings = record_policies(list(policies.items()), seed, task, backend)
    frames = render_recordings(recordings, _tile_size(len(recordings)), max_frames)
    write_video(out_dir / f"{stem}.mp4", hold_last(frames, 1.5, fps), fps)
    write_png(out_dir / f"{stem}.png", frames[-1])
    video = {"frames": len(frames), "size": [int(frames.shape[2]), int(frames.shape[1])]}
    return recordings, {"video": f"{stem}.mp4", "still": f"{stem}.png"}, video


def _random_block(
    policies: dict[str, Any],
    task: Any,
    backend: str,
    episodes: int,
    progress: bool,
    log: Any,
) -> dict[str, Any]:
    """Success rate and Table 2 metrics of every policy over random starts 0..episodes-1."""
    from siege_mj.evaluation.runner import evaluate
    from siege_mj.reporting.bench import algorithm_metrics

    block: dict[str, Any] = {
        "episodes": episodes,
        "n_pursuers": task.n_pursuers,
        "seeds": {"first": 0, "count": episodes},
        "algorithms": {},
    }
    for name, policy in policies.items():
        result = evaluate(
            policy, task, backend, range(episodes), progress=progress, policy_name=name
        )
        metrics = algorithm_metrics(result.per_episode)
        block["algorithms"][name] = {"metrics": metrics}
        log(
            f"{episodes} random starts at n = {task.n_pursuers}, {name}: "
            f"success {metrics['success_rate']:.0%}"
        )
    return block


def _episodes(recordings: list[Any]) -> dict[str, Any]:
    return {r.policy: {**r.record, "duration_s": float(r.times_s[-1])} for r in recordings}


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

    ``algos`` defaults to traditional plus every shipped policy (and :data:`TEAM_POLICIES` for the
    n = 6 clip; with ``algos`` given, the clip plays those of them that act at any team size);
    ``episodes`` random-start evaluation episodes per policy (0: none); ``max_frames`` caps the
    videos (for quick checks). ``trust``: let SB3 zips among ``algos`` load.
    """
    import dataclasses

    from siege_mj.config import TaskConfig
    from siege_mj.evaluation.policies import resolve_policy
    from siege_mj.evaluation.runner import run_config
    from siege_mj.files import commit_folder, save_figure, staging_folder, write_json_atomic
    from siege_mj.reporting.bench import make_readable, select_algorithms
    from siege_mj.reporting.plots import (
        distance_angle_figure,
        shipped_curves,
        training_curve_figure,
        trajectory_snapshots_figure,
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
            "No shipped learned policy (baselines/checkpoints/): the demo runs traditional alone."
        )
    if skipped:
        names = ", ".join(sorted(skipped))
        notes.append(f"Not shown: {names}, registered but with no shipped policy.")
    for note in notes:
        log(f"note: {note}")
    task = TaskConfig(scenarios="paper")
    policies = {a.name: resolve_policy(a.ref, task, trust=trust) for a in algorithms}
    team_task = dataclasses.replace(task, scenarios="random", n_pursuers=TEAM_PURSUERS)
    team_policies = {
        a.name: resolve_policy(a.ref, team_task, trust=trust) for a in _team_policies(algos, trust)
    }

    # The paper scenario: one episode per policy, recorded, drawn and plotted.
    final_dir, out_dir = out_dir, staging_folder(out_dir)  # renamed into place at the end
    recordings, files, video = _clip(policies, task, 0, backend, out_dir, "demo", max_frames, fps)
    for r in recordings:
        rec = r.record
        when = "" if rec["capture_time_s"] is None else f" at {rec['capture_time_s']:.1f} s"
        log(f"paper scenario, {r.policy}: {rec['outcome']}{when}")
    save_figure(trajectory_snapshots_figure(recordings), out_dir / "trajectories.png")
    save_figure(distance_angle_figure(recordings), out_dir / "distances_angles.png")
    files["trajectories"], files["distances_angles"] = "trajectories.png", "distances_angles.png"
    curves = shipped_curves(learned)
    if curves:
        save_figure(training_curve_figure(curves), out_dir / "training_curves.png")
        files["training_curves"] = "training_curves.png"
    elif learned:
        notes.append("No committed training curves (baselines/checkpoints/<algo>_curve.json).")

    # Six pursuers: the team policies on one random start.
    team_block: dict[str, Any] | None = None
    if team_policies:
        team_recordings, team_files, _ = _clip(
            team_policies, team_task, TEAM_SEED, backend, out_dir, "team_n6", max_frames, fps
        )
        files.update({f"team_{key}": name for key, name in team_files.items()})
        team_block = {
            "n_pursuers": TEAM_PURSUERS,
            "seed": TEAM_SEED,
            "episodes": _episodes(team_recordings),
        }
        for r in team_recordings:
            log(
                f"{TEAM_PURSUERS} pursuers, random start {TEAM_SEED}, {r.policy}: {r.record['outcome']}"
            )

    # Random starts: success rate and Table 2 metrics with intervals.
    random_block = team_random = None
    if episodes:
        random_task = dataclasses.replace(task, scenarios="random")
        random_block = _random_block(policies, random_task, backend, episodes, progress, log)
        if team_policies:
            team_random = _random_block(team_policies, team_task, backend, episodes, progress, log)

    config = run_config("demo", task, backend, [0])
    config.pop("policy")
    payload: dict[str, Any] = {
        "siege_mj_version": config["siege_mj_version"],
        "command": shlex.join(
            [
                "siege-mj",
                "demo",
                "--out",
                str(final_dir),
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
        "paper_scenario": _episodes(recordings),
        "paper_scenario_start": recordings[0].poses[0].tolist(),
        "random_scenarios": random_block,
        "team_scenario": team_block,
        "team_random_scenarios": team_random,
        "skipped": skipped,
        "notes": notes,
        "config": config,
        "video": {**video, "fps": fps},
        "files": files,
    }
    payload["wall_s"] = time.perf_counter() - started
    (out_dir / "index.html").write_text(demo_html(payload))
    make_readable(write_json_atomic(out_dir / "metrics.json", payload))
    commit_folder(out_dir, final_dir, own=is_demo_output)  # the old report or this, never a mix
    log(f"wrote {final_dir}/index.html, {files['video']}, metrics.json and plots")
    log(f"demo wall time: {payload['wall_s']:.1f} s")
    return payload


def is_demo_output(name: str) -> bool:
    """Whether ``name`` is a file :func:`run_demo` writes (not carried from an old report)."""
    own = ("index.html", "metrics.json", "trajectories.png", "distances_angles.png")
    return name in own or name.startswith(("demo.", "team_n6.", "training_curves."))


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
        "<p>Cooperative capture of an evading two-wheel UGV by three or more pursuers: every "
        "shipped policy on the paper's start (Fig. 8), in the "
        f"{html.escape(payload['backend'])} backend, same physics.</p>",
    ]
    # Plain sentences: what is left out and why is information, not a warning.
    body += [f'<p class="muted">{html.escape(note)}</p>' for note in payload["notes"]]
    episode_headers = [
        "policy",
        "outcome",
        "capture time / s",
        "formation time / s",
        "path length / m",
        "episode / s",
    ]

    def episode_rows(episodes: dict[str, Any]) -> list[list[str]]:
        return [
            [
                name,
                rec["outcome"],
                fmt_value(rec["capture_time_s"], 1),
                fmt_value(rec["formation_time_s"], 1),
                fmt_value(rec["path_length_m"]),
                fmt_value(rec["duration_s"], 1),
            ]
            for name, rec in episodes.items()
        ]

    body += [
        "<h2>The paper scenario</h2>",
        html_video(files["video"], files["still"]),
        '<p class="muted">Top-down view following the group. Trails: paths so far. Polygon: the '
        "pursuers in bearing order around the target (grey forming, amber encircled, green "
        "captured). Red circles: the capture band around the target; red cross: its endpoint. "
        "Panel: time, distance d and neighbour angle θ of each pursuer (green inside the band / "
        "tolerance).</p>",
        html_table(episode_headers, episode_rows(payload["paper_scenario"])),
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
    team = payload.get("team_scenario")
    if team:
        body += [
            f"<h2>{team['n_pursuers']} pursuers</h2>",
            f"<p>The team policies, which act at any team size, on random start {team['seed']} "
            f"with {team['n_pursuers']} pursuers.</p>",
            html_video(files["team_video"], files["team_still"]),
            html_table(episode_headers, episode_rows(team["episodes"])),
        ]
    for block in (payload["random_scenarios"], payload.get("team_random_scenarios")):
        if not block:
            continue
        headers, table_rows = metrics_rows(block["algorithms"])
        n = block.get("n_pursuers", 3)
        body += [
            f"<h2>{block['episodes']} random starts, {n} pursuers "
            f"(seeds 0..{block['episodes'] - 1})</h2>",
            html_table(headers, table_rows),
        ]
    if payload["random_scenarios"]:
        body += [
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
