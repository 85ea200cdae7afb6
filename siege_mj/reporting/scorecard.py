"""``siege-mj bench --suite TIER``: every policy on every named task it can play, one scorecard.

Each task of the tier (``siege_mj/task/suite.py``; ``all``: every tier) is played on its own test
seeds, the same episodes for every policy. Per task and policy: the bench's metrics (success and
outcome rates with Wilson intervals, capture and formation time, path length, each with its 95 %
interval). A policy that cannot play a task (a three-pursuer checkpoint on a six-pursuer task) is
listed under the task's ``skipped`` with the reason; a task that does not run on the backend is
listed under the scorecard's.

Across tasks, per policy and over the tasks it played: the mean and the interquartile mean of its
per-task success rates (rliable's IQM, :func:`siege_mj.evaluation.aggregate.interquartile_mean`),
with 95 % intervals from a stratified bootstrap that resamples each task's episodes (a task's
episodes are Bernoulli draws at its rate: a resample is a binomial draw). rliable's own interval
estimator needs as many runs in every task, which the suite does not have (``Paper`` has one
episode). Between two policies, over the tasks both played: the probability of improvement, the
chance that a random episode of the first captures where one of the second does not, ties
counted half (rliable's definition on binary scores: per task 1/2 + (rate_x - rate_y) / 2),
averaged over the tasks; and performance profiles, the fraction of a policy's tasks with a success
rate above each threshold.

Files: ``OUT/scorecard.json``, ``OUT/scorecard.md`` and a self-contained ``OUT/index.html``, written
into a temporary folder and then moved into place (an interrupted run leaves the old scorecard).
"""

from __future__ import annotations

import html
import shlex
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from siege_mj.evaluation.aggregate import interquartile_mean
from siege_mj.files import replace_folder, write_json_atomic
from siege_mj.reporting.bench import BenchError, algorithm_metrics, select_algorithms
from siege_mj.task import suite

SUITES = (*suite.TIERS, "all")
BOOTSTRAP_REPS = 5_000
BOOTSTRAP_SEED = 0
PROFILE_THRESHOLDS = (0.25, 0.5, 0.7, 0.9)
OUTPUTS = ("scorecard.json", "scorecard.md", "index.html")


def suite_tasks(name: str, backend: str) -> tuple[list[suite.NamedTask], dict[str, str]]:
    """The tasks of suite ``name`` that run on ``backend``, and {task: why not} for the others."""
    if name not in SUITES:
        raise BenchError(f"unknown suite {name!r} (known: {', '.join(SUITES)})")
    tasks, skipped = [], {}
    for task_name in suite.names(None if name == "all" else name):
        named = suite.get(task_name)
        if backend in named.backends:
            tasks.append(named)
        else:
            skipped[task_name] = f"runs on the {' or '.join(named.backends)} backend only"
    return tasks, skipped


def aggregate(
    episodes: Sequence[Sequence[bool]], reps: int = BOOTSTRAP_REPS, seed: int = BOOTSTRAP_SEED
) -> dict[str, Any]:
    """Mean and IQM of the per-task success rates of ``episodes`` (one list of capture flags per
    task), each with its stratified-bootstrap 95 % interval (module docstring)."""
    counts = np.array([len(e) for e in episodes])
    rates = np.array([np.mean(e) for e in episodes], dtype=float)
    rng = np.random.default_rng(seed)
    resampled = rng.binomial(counts, rates, size=(reps, len(rates))) / counts
    means = resampled.mean(axis=1)
    iqms = np.array([interquartile_mean(row) for row in resampled])
    return {
        "tasks": len(rates),
        "mean": float(rates.mean()),
        "mean_ci95": [float(v) for v in np.quantile(means, [0.025, 0.975])],
        "iqm": interquartile_mean(rates),
        "iqm_ci95": [float(v) for v in np.quantile(iqms, [0.025, 0.975])],
    }


def probability_of_improvement(rates_x: Sequence[float], rates_y: Sequence[float]) -> float:
    """P(an episode of x captures where one of y does not), ties half, averaged over tasks."""
    return float(np.mean(0.5 + 0.5 * (np.asarray(rates_x) - np.asarray(rates_y))))


def run_scorecard(
    out_dir: str | Path,
    suite_name: str,
    algos: Sequence[str] | None = None,
    episodes: int | None = None,
    backend: str = "mujoco",
    progress: bool = True,
    log: Callable[[str], None] = print,
    trust: bool = False,
) -> dict[str, Any]:
    """Play suite ``suite_name`` and write its scorecard into ``out_dir``; returns the JSON payload.

    ``episodes``: at most this many of each task's test seeds (default: all of them). Without
    ``algos``: the bench's default policies, ``traditional_team``, every shipped team policy and
    each hard task's witness.
    """
    from siege_mj.evaluation.policies import PolicyError, resolve_policy
    from siege_mj.evaluation.runner import evaluate

    if episodes is not None and episodes < 1:
        raise BenchError(f"episodes must be >= 1, got {episodes}")
    started = time.perf_counter()
    tasks, skipped_tasks = suite_tasks(suite_name, backend)
    if not tasks:
        raise BenchError(f"no task of the {suite_name} suite runs on the {backend} backend")
    algorithms, skipped = select_algorithms(algos, trust=trust)
    for name, reason in skipped.items():
        log(f"note: skipping {name}: {reason}")
    if algos is None:  # every shipped team policy and scripted controller, and the witnesses
        from siege_mj.evaluation.policies import SHIPPED_AGENT_POLICIES

        chosen = {a.name for a in algorithms}
        more = ["traditional_team", *sorted(SHIPPED_AGENT_POLICIES)]
        more += [t.witness for t in tasks if t.witness]
        extra, _ = select_algorithms([n for n in dict.fromkeys(more) if n not in chosen])
        algorithms += extra
    command = ["siege-mj", "bench", "--suite", suite_name, "--backend", backend]
    if algos is not None:
        command += ["--algos", ",".join(a.ref for a in algorithms)]
    if episodes is not None:
        command += ["--episodes", str(episodes)]
    results: dict[str, Any] = {
        "suite": suite_name,
        "backend": backend,
        "command": shlex.join([*command, "--out", str(out_dir)]),
        "created_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "policies": [a.name for a in algorithms],
        "sources": {a.name: a.source for a in algorithms},
        "skipped_policies": skipped,
        "skipped_tasks": skipped_tasks,
        "tasks": {},
    }
    for named in tasks:
        seeds = list(named.test_seeds)[: episodes or None]
        entry: dict[str, Any] = {
            "tier": named.tier,
            "n_pursuers": named.n_pursuers,
            "description": named.description,
            "witness": named.witness,
            "seeds": seeds,
            "policies": {},
            "skipped": {},
        }
        for algorithm in algorithms:
            try:
                policy = resolve_policy(algorithm.ref, named.task, trust=trust)
            except PolicyError as err:
                entry["skipped"][algorithm.name] = str(err)
                continue
            result = evaluate(
                policy, named.task, backend, seeds, progress=progress, policy_name=algorithm.name
            )
            metrics = algorithm_metrics(result.per_episode)
            metrics["captured"] = [bool(r["success"]) for r in result.per_episode]
            entry["policies"][algorithm.name] = metrics
            log(
                f"{named.name} {algorithm.name}: success {metrics['success_rate']:.0%} over "
                f"{len(seeds)} episodes"
            )
        results["tasks"][named.name] = entry
    results["leaderboard"] = leaderboard(results)
    results["pairs"] = pairs(results)
    results["profiles"] = profiles(results)

    def build(folder: Path) -> None:
        results["wall_s"] = time.perf_counter() - started
        write_json_atomic(folder / "scorecard.json", results)
        (folder / "scorecard.md").write_text(scorecard_markdown(results))
        (folder / "index.html").write_text(scorecard_html(results))

    replace_folder(build, out_dir, own=lambda name: name in OUTPUTS)
    log(scorecard_markdown(results))
    log(f"wrote {out_dir}/scorecard.json, scorecard.md, index.html ({results['wall_s']:.1f} s)")
    return results


def _played(results: dict[str, Any], policy: str) -> dict[str, dict[str, Any]]:
    return {
        name: task["policies"][policy]
        for name, task in results["tasks"].items()
        if policy in task["policies"]
    }


def leaderboard(results: dict[str, Any]) -> list[dict[str, Any]]:
    """Per policy that played a task: :func:`aggregate` over its tasks, best IQM first."""
    rows = []
    for policy in results["policies"]:
        played = _played(results, policy)
        if played:
            row = aggregate([m["captured"] for m in played.values()])
            rows.append({"policy": policy, **row, "played": list(played)})
    return sorted(rows, key=lambda r: (-r["iqm"], -r["mean"], r["policy"]))


def pairs(results: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """``"x vs y"``: the probability of improvement over the tasks both played."""
    out = {}
    names = [row["policy"] for row in results["leaderboard"]]
    for i, x in enumerate(names):
        for y in names[i + 1 :]:
            common = [t for t in _played(results, x) if t in _played(results, y)]
            if common:
                rate = {p: [results["tasks"][t]["policies"][p]["success_rate"] for t in common]
                        for p in (x, y)}  # fmt: skip
                out[f"{x} vs {y}"] = {
                    "probability_of_improvement": probability_of_improvement(rate[x], rate[y]),
                    "tasks": common,
                }
    return out


def profiles(results: dict[str, Any]) -> dict[str, list[float]]:
    """Per policy: the fraction of its tasks with success above each of PROFILE_THRESHOLDS."""
    out = {}
    for row in results["leaderboard"]:
        rates = np.array([m["success_rate"] for m in _played(results, row["policy"]).values()])
        out[row["policy"]] = [float((rates > t).mean()) for t in PROFILE_THRESHOLDS]
    return out


def _interval(value: float, ci: Sequence[float]) -> str:
    return f"{value:.0%} [{ci[0]:.0%}, {ci[1]:.0%}]"


def _table(results: dict[str, Any]) -> tuple[list[str], list[list[str]]]:
    """The leaderboard as a header and rows of text cells."""
    tasks = list(results["tasks"])
    header = ["policy", "IQM [95% CI]", "mean [95% CI]", "tasks", *tasks]
    rows = []
    for row in results["leaderboard"]:
        cells = [row["policy"], _interval(row["iqm"], row["iqm_ci95"])]
        cells += [_interval(row["mean"], row["mean_ci95"]), str(row["tasks"])]
        for task in tasks:
            metrics = results["tasks"][task]["policies"].get(row["policy"])
            cells.append("-" if metrics is None else f"{metrics['success_rate']:.0%}")
        rows.append(cells)
    return header, rows


def scorecard_markdown(results: dict[str, Any]) -> str:
    """The scorecard as Markdown: the leaderboard, the profiles, the pairs and what was skipped."""
    header, rows = _table(results)
    lines = [
        f"# Scorecard: the {results['suite']} suite on the {results['backend']} backend",
        "",
        f"`{results['command']}`",
        "",
        "Success rate on each task's test seeds (the same episodes for every policy); IQM and "
        "mean over the tasks a policy played, with stratified-bootstrap 95 % intervals.",
        "",
        "| " + " | ".join(header) + " |",
        "|" + "---|" * len(header),
        *("| " + " | ".join(cells) + " |" for cells in rows),
        "",
        "Performance profiles (fraction of tasks above a success rate): "
        + "; ".join(
            f"{policy} "
            + ", ".join(f">{t:.0%}: {f:.2f}" for t, f in zip(PROFILE_THRESHOLDS, v, strict=True))
            for policy, v in results["profiles"].items()
        ),
        "",
        "Probability of improvement (over the tasks both played):",
        "",
        *(
            f"- {pair}: {p['probability_of_improvement']:.2f} ({len(p['tasks'])} tasks)"
            for pair, p in results["pairs"].items()
        ),
    ]
    skipped = [
        f"- {task}: {policy}: {reason}"
        for task, entry in results["tasks"].items()
        for policy, reason in entry["skipped"].items()
    ]
    skipped += [f"- task {t}: {reason}" for t, reason in results["skipped_tasks"].items()]
    skipped += [f"- {p}: {reason}" for p, reason in results["skipped_policies"].items()]
    if skipped:
        lines += ["", "Not played:", "", *skipped]
    return "\n".join(lines) + "\n"


def scorecard_html(results: dict[str, Any]) -> str:
    """A self-contained HTML leaderboard."""
    header, rows = _table(results)
    e = html.escape
    head = "".join(f"<th>{e(c)}</th>" for c in header)
    body = "".join("<tr>" + "".join(f"<td>{e(c)}</td>" for c in cells) + "</tr>" for cells in rows)
    descriptions = "".join(
        f"<li><b>{e(name)}</b> ({e(task['tier'])}, n = {task['n_pursuers']}, "
        f"{len(task['seeds'])} episodes): {e(task['description'])}</li>"
        for name, task in results["tasks"].items()
    )
    return (
        "<!doctype html><html><head><meta charset='utf-8'><title>siege-mj scorecard</title>"
        "<style>body{font-family:sans-serif;margin:2em}table{border-collapse:collapse}"
        "td,th{border:1px solid #ccc;padding:4px 8px;text-align:right}"
        "td:first-child,th:first-child{text-align:left}</style></head><body>"
        f"<h1>Scorecard: the {e(results['suite'])} suite ({e(results['backend'])})</h1>"
        f"<p><code>{e(results['command'])}</code></p>"
        f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"
        f"<h2>Tasks</h2><ul>{descriptions}</ul>"
        f"<pre>{e(scorecard_markdown(results))}</pre></body></html>\n"
    )
