"""``siege-mj bench``: every algorithm on the identical episodes, compared with 95% intervals.

Every algorithm plays the same episode seeds S..S+N-1 on one task configuration, backend and
physics (episode seed s is the same start for every policy, :mod:`siege_mj.evaluation.runner`). Per
algorithm: Table 2's metrics (average path length per pursuer, capture time, formation time,
success rate) and the collision, escape, timeout and too-far rates; rates get the Wilson score
interval, mean times and lengths a seeded percentile bootstrap (:func:`bootstrap_ci`).

Written to ``--out DIR``: ``results.json`` (metrics, intervals, per-episode records, the exact
command, task configuration, seeds, backend, version), ``results.md`` (Markdown table with the
paper's Table 2 beside it), ``index.html`` (one self-contained page: tables, a figure and a video
of the first episode with every algorithm side by side; files referenced relative to DIR),
``bench.png``, ``episode.mp4`` and ``episode.png``.

Default algorithms: ``traditional`` plus every shipped checkpoint (``baselines/checkpoints``); the
registered learned algorithms (:mod:`siege_mj.algorithms`) without one are skipped with a note. An algorithm named in ``--algos`` must be
available (or be a checkpoint path), otherwise it is an error.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import shlex
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from siege_mj.config import TaskConfig
from siege_mj.files import replace_folder, sha256_file

RATE_KEYS = ("success_rate", "collision_rate", "escape_rate", "timeout_rate", "too_far_rate")
MEAN_KEYS = ("path_length_m", "capture_time_s", "formation_time_s")
# Every metric of an algorithm in results.json, each with "<key>_ci95" beside it.
METRIC_KEYS = (*RATE_KEYS, *MEAN_KEYS)
BOOTSTRAP_RESAMPLES = 2000
BOOTSTRAP_SEED = 0


class BenchError(ValueError):
    """Bad bench input (an unavailable or unknown algorithm, ...); the message says which."""


# -- statistics ------------------------------------------------------------------------------


def bootstrap_ci(
    values: Sequence[float],
    n_resamples: int = BOOTSTRAP_RESAMPLES,
    seed: int = BOOTSTRAP_SEED,
    confidence: float = 0.95,
) -> tuple[float, float] | None:
    """Percentile-bootstrap ``confidence`` interval of the mean of ``values``; None if empty.

    Deterministic for a given ``seed``: ``n_resamples`` resamples with replacement drawn from
    ``numpy.random.default_rng(seed)``. One value gives (value, value).
    """
    data = np.asarray([v for v in values if v is not None], dtype=float)
    if data.size == 0:
        return None
    if not np.isfinite(data).all():
        raise ValueError("bootstrap_ci needs finite values")
    if n_resamples < 1 or not 0 < confidence < 1:
        raise ValueError(
            f"need n_resamples >= 1 and 0 < confidence < 1, got {n_resamples}, {confidence}"
        )
    if data.size == 1:
        return float(data[0]), float(data[0])
    rng = np.random.default_rng(seed)
    means = data[rng.integers(0, data.size, size=(n_resamples, data.size))].mean(axis=1)
    alpha = 0.5 * (1.0 - confidence)
    low, high = np.quantile(means, [alpha, 1.0 - alpha])
    return float(low), float(high)


def algorithm_metrics(per_episode: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """The Eval JSON summary of ``per_episode`` plus a 95% interval ``<key>_ci95`` per metric."""
    from siege_mj.evaluation.statistics import RATE_OUTCOMES, summarize, wilson_interval

    metrics = summarize(per_episode)
    n = metrics["episodes"]
    outcome_of = {"success_rate": "captured", **RATE_OUTCOMES}
    for key in RATE_KEYS:
        count = sum(r["outcome"] == outcome_of[key] for r in per_episode)
        metrics[f"{key}_ci95"] = list(wilson_interval(count, n))
    samples = {
        "path_length_m": [r["path_length_m"] for r in per_episode],
        "capture_time_s": [r["capture_time_s"] for r in per_episode if r["success"]],
        "formation_time_s": [
            r["formation_time_s"] for r in per_episode if r["formation_time_s"] is not None
        ],
    }
    for key, values in samples.items():
        ci = bootstrap_ci(values)
        metrics[f"{key}_ci95"] = None if ci is None else list(ci)
    metrics["successes"] = len(samples["capture_time_s"])
    metrics["formations"] = len(samples["formation_time_s"])
    metrics["outcomes"] = {
        outcome: sum(r["outcome"] == outcome for r in per_episode)
        for outcome in ("captured", "collision", "too_far", "escaped", "timeout")
    }
    return metrics


# -- algorithm selection ---------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Algorithm:
    """One algorithm of a bench run: its report name and what :func:`resolve_policy` loads."""

    name: str
    ref: str
    source: dict[str, Any]


def display_path(path: str | Path) -> str:
    """``path`` relative to the working folder when inside it (reports do not leak home folders)."""
    path = Path(path)
    try:
        return str(path.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)


def _checkpoint_source(kind: str, path: Path) -> dict[str, Any]:
    from siege_mj.evaluation.policies import trained_on

    source: dict[str, Any] = {"kind": kind, "path": display_path(path), "sha256": sha256_file(path)}
    trained = trained_on(path)
    if trained is not None:  # a learned policy acts on the observation it was trained on
        source["trained_on"] = {"observation": trained["observation"], "reward": trained["reward"]}
    return source


def trained_on_lines(results: dict[str, Any]) -> list[str]:
    """One line per learned policy: the observation and reward it was trained with."""
    lines = []
    for name, entry in results["algorithms"].items():
        trained = entry.get("source", {}).get("trained_on")
        if trained:
            lines.append(
                f"{name} acts on the `{trained['observation']}` observation (trained with the `{trained['reward']}` reward)"
            )
    return lines


def select_algorithms(
    requested: Sequence[str] | None = None,
    trust: bool = False,
) -> tuple[list[Algorithm], dict[str, str]]:
    """(algorithms to run, {skipped name: reason}).

    ``requested`` None: ``traditional``, the shipped learned algorithms in registry order
    (:func:`siege_mj.algorithms.names`; a team algorithm's shipped ``NAME.agent.pt`` counts), then
    any other shipped ``.policy.pt`` names; the registered algorithms without a shipped policy are
    skipped, with the reason. Named algorithms must be built-in, shipped, a checkpoint path
    (reported under its file stem) or your own ``module:function``; an SB3 zip only with
    ``trust`` (:func:`siege_mj.evaluation.policies.require_trust`).
    """
    from siege_mj import algorithms as registry
    from siege_mj.evaluation.policies import (
        POLICY_FACTORIES,
        SHIPPED_AGENT_POLICIES,
        SHIPPED_POLICIES,
        find_checkpoint,
        is_callable_reference,
        require_trust,
        shipped_path,
    )

    learned = registry.names()
    skipped: dict[str, str] = {}
    algorithms: list[Algorithm] = []
    if requested is None:
        shipped = {*SHIPPED_POLICIES, *SHIPPED_AGENT_POLICIES}
        names = [a for a in ("traditional", *learned) if a in POLICY_FACTORIES or a in shipped]
        names += sorted(set(SHIPPED_POLICIES) - set(names))
        for algo in learned:
            if algo not in shipped:
                skipped[algo] = (
                    f"no shipped checkpoint in {display_path(shipped_path(algo).parent)} "
                    f"('siege-mj train {algo}' makes one)"
                )
        requested = names
    seen: set[str] = set()
    for text in requested:
        text = text.strip()
        if not text:
            continue
        if text in POLICY_FACTORIES:
            algorithm = Algorithm(text, text, {"kind": "builtin"})
        elif text in SHIPPED_POLICIES:
            algorithm = Algorithm(text, text, _checkpoint_source("shipped", SHIPPED_POLICIES[text]))
        elif text in SHIPPED_AGENT_POLICIES:  # a shared per-agent actor: not in the default list
            source = _checkpoint_source("shipped", SHIPPED_AGENT_POLICIES[text])
            algorithm = Algorithm(text, text, source)
        elif is_callable_reference(text):  # your own policy: module:function
            algorithm = Algorithm(text, text, {"kind": "callable", "reference": text})
        else:
            found = find_checkpoint(text)
            if found is not None:
                from siege_mj.reporting.report import policy_label

                require_trust(found, trust)  # refused before any algorithm runs

                algorithm = Algorithm(
                    policy_label(str(found)), str(found), _checkpoint_source("checkpoint", found)
                )
            elif text in learned:
                raise BenchError(
                    f"{text} has no shipped checkpoint ({shipped_path(text)} not "
                    f"found): train one ('siege-mj train {text}') and pass its best_model.zip path "
                    "with --trust-checkpoint, or leave it out of --algos"
                )
            else:
                known = ", ".join(
                    sorted({*POLICY_FACTORIES, *SHIPPED_POLICIES, *SHIPPED_AGENT_POLICIES})
                )
                raise BenchError(
                    f"unknown algorithm {text!r}: expected one of {known}, a checkpoint path "
                    "(.zip or .policy.pt), or your own module:function"
                )
        if algorithm.name in seen:
            raise BenchError(f"algorithm {algorithm.name!r} is named twice")
        seen.add(algorithm.name)
        algorithms.append(algorithm)
    if not algorithms:
        raise BenchError("no algorithm to run")
    return algorithms, skipped


# -- running ---------------------------------------------------------------------------------


def scenario_fingerprint(task: TaskConfig, seeds: Sequence[int]) -> str:
    """sha256 of the start conditions of every seed: identical for identical episodes."""
    from siege_mj.task.scenarios import ScenarioSource

    source = ScenarioSource(task)
    text = json.dumps([source.get(int(s)).to_json() for s in seeds], sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()


def canonical_command(
    algorithms: Sequence[Algorithm],
    episodes: int,
    seed: int,
    task: TaskConfig,
    backend: str,
    out_dir: Path,
    params: str | None = None,
    config: str | None = None,
    video: bool = True,
    trust: bool = False,
    task_name: str | None = None,
) -> str:
    """The ``siege-mj bench`` command line that reproduces a run, every option spelled out."""
    parts = [
        "siege-mj",
        "bench",
        "--algos",
        ",".join(a.ref for a in algorithms),
        "--episodes",
        str(episodes),
        "--seed",
        str(seed),
        *(["--task", task_name] if task_name else ["--scenarios", task.scenarios]),
        "--backend",
        backend,
    ]
    if config:
        parts += ["--config", str(config)]
    if params:
        parts += ["--params", str(params)]
    if not video:
        parts.append("--no-video")
    if trust:
        parts.append("--trust-checkpoint")
    parts += ["--out", str(out_dir)]
    return shlex.join(parts)


def run_bench(
    out_dir: str | Path,
    algos: Sequence[str] | None = None,
    episodes: int = 100,
    seed: int = 0,
    task_config: TaskConfig | None = None,
    backend: str = "mujoco",
    params_file: str | None = None,
    config_file: str | None = None,
    video: bool = True,
    video_tile: tuple[int, int] | None = None,
    progress: bool = True,
    log: Any = print,
    gap_episodes: int | None = None,
    trust: bool = False,
    task_name: str | None = None,
) -> dict[str, Any]:
    """Run the bench and write its report into ``out_dir``; returns the results.json payload.

    ``task_name``: ``task_config`` is the suite's task of that name (recorded in the command).
    Without ``algos``, a default policy that cannot play the task (another team size) is skipped
    with the reason.

    ``video_tile`` is the size of each algorithm's tile in the video (default 480x360 for one
    algorithm, 320x240 each for several). ``gap_episodes``: also append each algorithm's
    robustness table (:func:`add_gap_sections`) with that many episodes per condition.
    ``trust``: let SB3 zips among ``algos`` load (``--trust-checkpoint``).
    """
    from siege_mj.config import TaskConfig
    from siege_mj.evaluation.policies import PolicyError, is_sb3_zip, resolve_policy
    from siege_mj.evaluation.runner import evaluate, run_config
    from siege_mj.files import write_json_atomic

    if episodes < 1:
        raise BenchError(f"episodes must be >= 1, got {episodes}")
    started = time.perf_counter()
    out_dir = Path(out_dir)
    task = task_config or TaskConfig(scenarios="random")
    algorithms, skipped = select_algorithms(algos, trust=trust)
    for name, reason in skipped.items():
        log(f"note: skipping {name}: {reason}")
    seeds = list(range(seed, seed + episodes))
    fingerprint = scenario_fingerprint(task, seeds)
    policies = {}
    for algorithm in list(algorithms):  # fail early
        try:
            policies[algorithm.name] = resolve_policy(algorithm.ref, task, trust=trust)
        except PolicyError as err:
            if algos is not None:
                raise
            skipped[algorithm.name] = str(err)
            algorithms.remove(algorithm)
            log(f"note: skipping {algorithm.name}: {err}")
    config = run_config("bench", task, backend, seeds)
    config.pop("policy")
    results: dict[str, Any] = {
        "siege_mj_version": config["siege_mj_version"],
        "command": canonical_command(
            algorithms,
            episodes,
            seed,
            task,
            backend,
            out_dir,
            params_file,
            config_file,
            video,
            # Reproducing the run needs the flag only where it loaded an SB3 zip.
            trust=any(is_sb3_zip(a.ref) for a in algorithms),
            task_name=task_name,
        ),
        "invoked_as": shlex.join(["siege-mj", *sys.argv[1:]])
        if Path(sys.argv[0]).name == "siege-mj"
        else None,
        "created_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "backend": backend,
        "episodes": episodes,
        "seeds": {"first": seed, "count": episodes},
        "scenarios_sha256": fingerprint,
        "config": config,
        "algorithms": {},
        "skipped": skipped,
        "paper_table2": _paper_table(),
    }
    for algorithm in algorithms:
        t0 = time.perf_counter()
        result = evaluate(
            policies[algorithm.name],
            task,
            backend,
            seeds,
            progress=progress,
            policy_name=algorithm.name,
        )
        wall = time.perf_counter() - t0
        played = [r["seed"] for r in result.per_episode]
        if played != seeds:
            raise RuntimeError(
                f"{algorithm.name} played seeds {played[:5]}..., expected {seeds[:5]}..."
            )
        metrics = algorithm_metrics(result.per_episode)
        results["algorithms"][algorithm.name] = {
            "source": algorithm.source,
            "metrics": metrics,
            "eval_wall_s": wall,
            "per_episode": result.per_episode,
        }
        log(
            f"{algorithm.name}: success {metrics['success_rate']:.0%} "
            f"[{metrics['success_rate_ci95'][0]:.0%}, {metrics['success_rate_ci95'][1]:.0%}] "
            f"over {episodes} episodes ({wall:.1f} s)"
        )
    results["identical_episodes"] = True  # checked above: every algorithm played `seeds`
    if video_tile is None:
        video_tile = (480, 360) if len(algorithms) == 1 else (320, 240)
    tile = video_tile

    def build(folder: Path) -> None:
        results["files"] = write_bench_report(results, folder, policies, task, video, tile)
        results["wall_s"] = time.perf_counter() - started
        make_readable(write_json_atomic(folder / "results.json", results))
        if gap_episodes:
            add_gap_sections(folder, policies, task, gap_episodes, seed, progress)

    # The report is written into a temporary sibling and then takes out_dir's place: a run stopped
    # while writing it leaves the old report whole (or none), never its files beside the new plot.
    replace_folder(build, out_dir, own=is_bench_output)
    log(format_console_table(results))
    log(f"wrote {out_dir}/results.json, results.md, index.html ({results['wall_s']:.1f} s)")
    return results


BENCH_OUTPUTS = (
    "results.json",
    "results.md",
    "index.html",
    "bench.png",
    "episode.mp4",
    "episode.png",
)


def is_bench_output(name: str) -> bool:
    """Whether ``name`` is a file ``run_bench`` writes (some runs leave out the video and the
    robustness plots ``gap_NAME.png``): an old one is not carried into a new report."""
    return name in BENCH_OUTPUTS or (name.startswith("gap_") and name.endswith(".png"))


def make_readable(path: Path) -> Path:
    """Give a file written through a temporary file (mode 0600) the usual 0644 less the umask."""
    import os

    umask = os.umask(0)
    os.umask(umask)
    path.chmod(0o666 & ~umask)
    return path


def _paper_table() -> dict[str, Any]:
    from siege_mj.reporting.report import PAPER_TABLE2

    return {k: dict(v) for k, v in PAPER_TABLE2.items()}


# -- report ----------------------------------------------------------------------------------


def format_console_table(results: dict[str, Any]) -> str:
    """A compact fixed-width table for the terminal."""
    header = f"{'algorithm':<14}{'success':>9}{'path/m':>9}{'capture/s':>11}{'form/s':>9}{'coll':>7}{'esc':>6}{'tout':>6}{'far':>6}"
    lines = [header]
    for name, entry in results["algorithms"].items():
        m = entry["metrics"]

        def num(v: float | None) -> str:
            return "n/a" if v is None else f"{v:.2f}"

        lines.append(
            f"{name:<14}{m['success_rate']:>9.0%}{num(m['path_length_m']):>9}"
            f"{num(m['capture_time_s']):>11}{num(m['formation_time_s']):>9}"
            f"{m['collision_rate']:>7.0%}{m['escape_rate']:>6.0%}{m['timeout_rate']:>6.0%}{m['too_far_rate']:>6.0%}"
        )
    return "\n".join(lines)


SINGLE_SEED_NOTE = (
    "Each learned algorithm is one trained model (one training seed); the intervals cover the "
    "episodes, not training seeds. For a seed aggregate, run a sweep and 'siege-mj bench --runs'."
)


def bench_markdown(results: dict[str, Any]) -> str:
    """results.md: the comparison table, the paper's Table 2 beside it, notes and the command."""
    from siege_mj.reporting.report import (
        config_lines,
        markdown_definitions,
        markdown_table,
        metrics_rows,
        paper_rows,
    )

    headers, rows = metrics_rows(results["algorithms"])
    p_headers, p_rows = paper_rows()
    seeds = results["seeds"]
    parts = [
        "# siege-mj bench",
        "",
        f"{results['episodes']} identical episodes per algorithm (seeds {seeds['first']}.."
        f"{seeds['first'] + seeds['count'] - 1}, {results['config']['scenarios']} scenarios, "
        f"{results['backend']} backend). Values: mean or rate [95% interval].",
        "",
        markdown_table(headers, rows),
        "",
        SINGLE_SEED_NOTE,
        "",
        "## The paper's Table 2 (100 experiments, for reference)",
        "",
        markdown_table(p_headers, p_rows),
        "",
        "The paper does not define its metrics or publish its scenarios; ours are below. Its numbers are "
        "a reference, not the same experiment.",
    ]
    if results["skipped"]:
        parts += ["", "## Skipped", ""]
        parts += [f"- `{name}`: {reason}" for name, reason in results["skipped"].items()]
    parts += ["", "## Metrics", "", markdown_definitions(), "", "## Configuration", ""]
    parts += [f"- {line}" for line in config_lines(results["config"])]
    parts += [f"- {line}" for line in trained_on_lines(results)]
    parts += [
        f"- scenario fingerprint (sha256 of every start): `{results['scenarios_sha256'][:16]}…`"
    ]
    for name, entry in results["algorithms"].items():
        source = entry["source"]
        where = (
            f"`{source['path']}` (sha256 `{source['sha256'][:12]}…`)"
            if "path" in source
            else "built in"
        )
        parts.append(f"- `{name}`: {where}")
    parts += ["", "Reproduce with:", "", "```", results["command"], "```", ""]
    return "\n".join(parts)


def _episode_matrix_html(results: dict[str, Any]) -> str:
    import html

    algos = list(results["algorithms"])
    records = {a: results["algorithms"][a]["per_episode"] for a in algos}
    head = "<tr><th>seed</th>" + "".join(f"<th>{html.escape(a)}</th>" for a in algos) + "</tr>"
    body = []
    for j in range(results["episodes"]):
        cells = []
        for a in algos:
            r = records[a][j]
            css = "captured" if r["success"] else "failed"
            text = r["outcome"] + (
                "" if r["capture_time_s"] is None else f" {r['capture_time_s']:.1f} s"
            )
            cells.append(f'<td class="{css}">{html.escape(text)}</td>')
        body.append(f"<tr><td>{records[algos[0]][j]['seed']}</td>{''.join(cells)}</tr>")
    return f"<table>{head}{''.join(body)}</table>"


def bench_html(results: dict[str, Any]) -> str:
    """index.html of a bench run (files it names are in the same folder)."""
    import html

    from siege_mj.reporting.report import (
        config_lines,
        html_definitions,
        html_image,
        html_page,
        html_table,
        html_video,
        metrics_rows,
        paper_rows,
    )

    headers, rows = metrics_rows(results["algorithms"])
    p_headers, p_rows = paper_rows()
    seeds = results["seeds"]
    files = results.get("files", {})
    body = [
        "<h1>siege-mj bench</h1>",
        f"<p>{results['episodes']} identical episodes per algorithm: seeds {seeds['first']}.."
        f"{seeds['first'] + seeds['count'] - 1}, {html.escape(results['config']['scenarios'])} "
        f"scenarios, {html.escape(results['backend'])} backend, same physics. Values: mean or rate "
        "[95% interval].</p>",
    ]
    if results["skipped"]:
        body += [
            f'<p class="muted">Not run: <code>{html.escape(k)}</code>, {html.escape(v)}.</p>'
            for k, v in results["skipped"].items()
        ]
    body += [
        "<h2>Results</h2>",
        html_table(headers, rows),
        f'<p class="muted">{html.escape(SINGLE_SEED_NOTE)}</p>',
        "<h2>The paper's Table 2 (for reference)</h2>",
        html_table(p_headers, p_rows),
        '<p class="muted">The paper defines neither its metrics nor its scenarios; its numbers are a '
        "reference, not the same experiment.</p>",
    ]
    if "figure" in files:
        body += [
            "<h2>Success and outcomes</h2>",
            html_image(files["figure"], "success rates and outcomes"),
        ]
    if "video" in files:
        body += [
            f"<h2>Episode {seeds['first']}, every algorithm</h2>",
            html_video(files["video"], files.get("still")),
        ]
    body += [
        "<h2>Metrics</h2>",
        html_definitions(),
        "<h2>Configuration</h2>",
        "<ul>"
        + "".join(
            f"<li>{html.escape(line)}</li>"
            for line in [*config_lines(results["config"]), *trained_on_lines(results)]
        )
        + "</ul>",
        f"<p>Scenario fingerprint (sha256 of every start): <code>{results['scenarios_sha256']}</code></p>",
        "<p>Reproduce with:</p>",
        f"<pre>{html.escape(results['command'])}</pre>",
        "<details><summary>Every episode</summary>",
        _episode_matrix_html(results),
        "</details>",
        f'<p class="muted">siege-mj {html.escape(results["siege_mj_version"])}, '
        f'{html.escape(results["created_utc"])}. Full data: <a href="results.json">results.json</a>.</p>',
    ]
    return html_page("siege-mj bench", "\n".join(body))


def write_bench_report(
    results: dict[str, Any],
    out_dir: Path,
    policies: dict[str, Any],
    task: TaskConfig,
    video: bool,
    video_tile: tuple[int, int],
) -> dict[str, str]:
    """Write results.md, the figure, the video and index.html; returns {role: file name}."""
    from siege_mj.files import save_figure
    from siege_mj.reporting.plots import bench_figure

    files: dict[str, str] = {}
    save_figure(bench_figure(results), out_dir / "bench.png")
    files["figure"] = "bench.png"
    if video:
        from siege_mj.reporting.video import (
            DEFAULT_FPS,
            hold_last,
            record_policies,
            render_recordings,
            write_png,
            write_video,
        )

        recordings = record_policies(
            list(policies.items()), results["seeds"]["first"], task, results["backend"]
        )
        frames = render_recordings(recordings, video_tile)
        write_video(out_dir / "episode.mp4", hold_last(frames, 1.5, DEFAULT_FPS), DEFAULT_FPS)
        write_png(out_dir / "episode.png", frames[-1])
        files["video"], files["still"] = "episode.mp4", "episode.png"
    results["files"] = files
    (out_dir / "results.md").write_text(bench_markdown(results))
    (out_dir / "index.html").write_text(bench_html(results))
    return files


def add_gap_sections(
    out_dir: Path,
    policies: Mapping[str, Any],
    task: TaskConfig,
    episodes: int,
    seed: int,
    progress: bool,
) -> None:
    """Append each algorithm's robustness table (siege-mj gap) to results.md and index.html.

    ``policies`` maps the report names to the policies the bench resolved (not loaded again).
    """
    import html as html_lib

    from siege_mj.sim2real import gap

    markdown, sections = [], []
    for name, policy in policies.items():
        rows = gap.robustness(
            name, task, episodes=episodes, seed=seed, progress=progress, policy=policy
        )
        table = gap.markdown_table(name, rows)
        image = gap.plot(name, rows, Path(out_dir) / f"gap_{name}.png").name
        markdown.append(f"\n## Robustness: {name}\n\n{table}\n![{name} robustness]({image})\n")
        sections.append(
            f"<h2>Robustness: {html_lib.escape(name)}</h2><pre>{html_lib.escape(table)}</pre><img src='{image}' alt='robustness of {html_lib.escape(name)}'>"
        )
    results_md, index = Path(out_dir) / "results.md", Path(out_dir) / "index.html"
    results_md.write_text(results_md.read_text() + "".join(markdown))
    page = index.read_text()
    index.write_text(
        page.replace("</body>", "".join(sections) + "</body>")
        if "</body>" in page
        else page + "".join(sections)
    )
