"""``siege-mj bench --runs SWEEP_DIR``: the seed aggregate of a sweep (siege_mj/sweep/).

Reads every finished trial's ``runs/*/result.json``, groups the trials by row (and grid point),
and reports per group, with rliable's stratified-bootstrap 95 % intervals
(:mod:`siege_mj.evaluation.aggregate`):

- the IQM and the mean of the success rate over runs x episode sets, and per set;
- the IQM and the mean of the capture time per set (runs that captured at least once);
- the probability of improvement and the difference of mean success for each pair of groups,
  over all sets and per set;
- performance profiles (the fraction of run x set scores above each success rate), as a plot.

Writes ``results.json``, ``results.md``, ``index.html`` and ``profiles.png`` into the output folder.
"""

from __future__ import annotations

import functools
import html
import itertools
import json
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from siege_mj.files import make_folder, save_figure, write_json_atomic
from siege_mj.reporting.run_checks import (
    RunsError,
    check_result,
    evaluated_on,
    first_difference,
    group_key,
    group_names,
    trained_as,
    unfinished_trials,
)

RESULT_GLOB = "runs/*/result.json"


def load_runs(sweep_dir: str | Path) -> tuple[dict[str, list[dict[str, Any]]], list[str]]:
    """``{group: [result, ...]}`` (seed order) from ``SWEEP_DIR/runs/*/result.json``, every file
    checked (:mod:`siege_mj.reporting.run_checks`), and the trials that did not finish."""
    sweep_dir = Path(sweep_dir)
    if not sweep_dir.is_dir():
        raise RunsError(f"{sweep_dir}: not a folder (expected the --out folder of siege-mj sweep)")
    files = sorted(sweep_dir.glob(RESULT_GLOB))
    if not files:
        raise RunsError(f"{sweep_dir}: no finished trial ({RESULT_GLOB} matches nothing)")
    results = []
    for file in files:
        try:
            data = json.loads(file.read_text())
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
            raise RunsError(f"{file}: not a readable JSON file ({err})") from None
        results.append({**check_result(file, data), "file": str(file)})
    keys = [group_key(r["trial"]) for r in results]
    trials: dict[tuple, str] = {}
    for key, result in zip(keys, results, strict=True):
        trial = result["trial"]
        if (key, trial["seed"]) in trials:
            raise RunsError(
                f"{result['file']} and {trials[key, trial['seed']]} hold the same trial (row "
                f"{trial['row']!r}, grid point {dict(key[1]) or 'none'}, seed {trial['seed']}): "
                "one seed is one run; remove the copy"
            )
        trials[key, trial["seed"]] = result["file"]
    first_of: dict[tuple, dict[str, Any]] = {}
    for key, result in zip(keys, results, strict=True):
        first = first_of.setdefault(key, result)
        if trained_as(result) != trained_as(first):
            raise RunsError(
                f"{result['file']} and {first['file']} are runs of one group (row "
                f"{first['trial']['row']!r}, grid point {dict(key[1]) or 'none'}) that trained "
                f"differently ({first_difference(trained_as(result), trained_as(first))}): "
                "aggregate each sweep's folder on its own"
            )
    reference = evaluated_on(results[0])
    for result in results[1:]:
        if evaluated_on(result) != reference:
            raise RunsError(
                f"{result['file']} was evaluated on other episodes than {results[0]['file']} "
                f"({first_difference(evaluated_on(result), reference)}): runs evaluated "
                "on different episodes cannot be pooled"
            )
    names = group_names(list(dict.fromkeys(keys)))
    groups: dict[str, list[dict[str, Any]]] = {}
    for key, result in zip(keys, results, strict=True):
        groups.setdefault(names[key], []).append(result)
    for members in groups.values():
        members.sort(key=lambda r: r["trial"]["seed"])
    finished = {Path(r["file"]).parent.name for r in results}
    return groups, unfinished_trials(sweep_dir, finished)


def score_matrix(results: list[dict[str, Any]], metric: str, sets: list[str]) -> np.ndarray:
    """(runs, sets) of one summary metric; NaN where a run has no value (no capture)."""
    return np.array(
        [
            [
                np.nan
                if r["sets"][s]["summary"][metric] is None
                else r["sets"][s]["summary"][metric]
                for s in sets
            ]
            for r in results
        ],
        dtype=float,
    )


def aggregate_runs(
    sweep_dir: str | Path,
    log: Callable[[str], None] = print,
    reps: int | None = None,
) -> dict[str, Any]:
    """The aggregate's JSON payload (see the module docstring). ``reps``: bootstrap resamples of
    every interval, for a quicker look (default: the aggregate module's, 5,000 and 2,000 for
    pairs and profiles)."""
    import warnings

    from siege_mj.evaluation.aggregate import iqm_and_mean, pairwise, performance_profiles

    if reps is not None:
        iqm_and_mean = functools.partial(iqm_and_mean, reps=reps)
        pairwise = functools.partial(pairwise, reps=reps)
        performance_profiles = functools.partial(performance_profiles, reps=reps)

    groups, unfinished = load_runs(sweep_dir)
    sets = list(next(iter(groups.values()))[0]["sets"])
    names = list(groups)
    success = {g: score_matrix(groups[g], "success_rate", sets) for g in names}
    payload: dict[str, Any] = {
        "sweep_dir": str(sweep_dir),
        "created_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "sets": sets,
        "episodes_per_set": next(iter(groups.values()))[0]["eval"]["episodes"],
        "unfinished": unfinished,
        "groups": {},
        "pairs": {},
    }
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FutureWarning)  # arch's RandomState deprecation
        overall = iqm_and_mean(success)
        per_set = {
            s: iqm_and_mean({g: success[g][:, [i]] for g in names}) for i, s in enumerate(sets)
        }
        capture: dict[str, dict[str, Any]] = {}
        for i, s in enumerate(sets):
            times = {}
            for g in names:
                column = score_matrix(groups[g], "capture_time_s", sets)[:, [i]]
                column = column[np.isfinite(column[:, 0])]
                if len(column):
                    times[g] = column
            capture[s] = iqm_and_mean(times) if times else {}
        pairs = list(itertools.combinations(names, 2))
        if pairs:
            payload["pairs"]["all"] = pairwise(success, pairs)
            for i, s in enumerate(sets):
                payload["pairs"][s] = pairwise({g: success[g][:, [i]] for g in names}, pairs)
        thresholds = np.linspace(0.0, 1.0, 41)
        profiles, bands = performance_profiles(success, thresholds)
    for g in names:
        payload["groups"][g] = {
            "runs": [
                {
                    "seed": r["trial"]["seed"],
                    "trial_id": r["trial"]["trial_id"],
                    "model": r["model"],
                    "trained_steps": r["training"]["num_timesteps"],
                    "train_wall_s": r["training"]["wall_s"],
                    "success_rate": {s: r["sets"][s]["summary"]["success_rate"] for s in sets},
                    "collision_rate": {s: r["sets"][s]["summary"]["collision_rate"] for s in sets},
                    "capture_time_s": {s: r["sets"][s]["summary"]["capture_time_s"] for s in sets},
                }
                for r in groups[g]
            ],
            "algo": groups[g][0]["trial"]["algo"],
            "success_rate": {"all": overall[g], **{s: per_set[s][g] for s in sets}},
            "capture_time_s": {s: capture[s].get(g) for s in sets},
        }
    payload["profiles"] = {
        "thresholds": thresholds.tolist(),
        **{g: {"fraction": profiles[g].tolist(), "ci95": bands[g].tolist()} for g in names},
    }
    log(format_console(payload))
    return payload


# A bootstrap over one run resamples that run only: its "interval" is a point, not a measure of
# how much another seed could differ, so the tables print none.
ONE_RUN = "(1 run: no interval)"


def _interval(block: dict[str, Any] | None, key: str, scale: float, unit: str, digits: int) -> str:
    if block is None:
        return "n/a"
    value = f"{scale * block[key]:.{digits}f}{unit}"
    if block["runs"] < 2:
        return f"{value} {ONE_RUN}"
    low, high = block[f"{key}_ci95"]
    return f"{value} [{scale * low:.{digits}f}, {scale * high:.{digits}f}]"


def _pct(block: dict[str, Any] | None, key: str) -> str:
    return _interval(block, key, 100.0, "%", 1)


def _seconds(block: dict[str, Any] | None, key: str) -> str:
    return _interval(block, key, 1.0, "", 2)


def _points(low_high: list[float], value: float, single: bool) -> str:
    if single:
        return f"{100 * value:+.1f} {ONE_RUN}"
    return f"{100 * value:+.1f} [{100 * low_high[0]:+.1f}, {100 * low_high[1]:+.1f}]"


def summary_table(payload: dict[str, Any]) -> tuple[list[str], list[list[str]]]:
    """(headers, rows): per group, runs, success IQM and mean over all sets, and mean per set."""
    sets = payload["sets"]
    headers = ["algorithm", "runs", "success IQM (all sets)", "success mean (all sets)"]
    headers += [f"success mean: {s}" for s in sets] + [f"capture time / s: {sets[0]}"]
    rows = []
    for name, group in payload["groups"].items():
        success = group["success_rate"]
        rows.append(
            [
                name,
                str(len(group["runs"])),
                _pct(success["all"], "iqm"),
                _pct(success["all"], "mean"),
                *(_pct(success[s], "mean") for s in sets),
                _seconds(group["capture_time_s"][sets[0]], "mean"),
            ]
        )
    return headers, rows


def pairs_table(payload: dict[str, Any]) -> tuple[list[str], list[list[str]]]:
    """(headers, rows): per pair, P(x > y) over all sets, and the mean-success difference (points)
    over all sets and per set."""
    sets = payload["sets"]
    headers = ["x vs y", "P(x > y), all sets", "mean difference x - y, all sets / points"]
    headers += [f"difference: {s} / points" for s in sets]
    rows = []
    for key, entry in payload["pairs"].get("all", {}).items():
        x, y = key.split(" vs ")
        single = min(len(payload["groups"][g]["runs"]) for g in (x, y)) < 2
        p_low, p_high = entry["probability_of_improvement_ci95"]
        probability = f"{entry['probability_of_improvement']:.2f}"
        rows.append(
            [
                key,
                f"{probability} {ONE_RUN}"
                if single
                else f"{probability} [{p_low:.2f}, {p_high:.2f}]",
                _points(entry["mean_difference_ci95"], entry["mean_difference"], single),
                *(
                    _points(
                        payload["pairs"][s][key]["mean_difference_ci95"],
                        payload["pairs"][s][key]["mean_difference"],
                        single,
                    )
                    for s in sets
                ),
            ]
        )
    return headers, rows


def runs_table(payload: dict[str, Any]) -> tuple[list[str], list[list[str]]]:
    """(headers, rows): every run's success rate per set."""
    sets = payload["sets"]
    headers = ["algorithm", "seed", *sets, "trained steps", "training / min"]
    rows = [
        [
            name,
            str(run["seed"]),
            *(f"{100 * run['success_rate'][s]:.0f}%" for s in sets),
            str(run["trained_steps"]),
            f"{run['train_wall_s'] / 60:.1f}",
        ]
        for name, group in payload["groups"].items()
        for run in group["runs"]
    ]
    return headers, rows


def unfinished_note(payload: dict[str, Any]) -> str | None:
    """The sentence naming the trials the aggregate leaves out, if any."""
    missing = payload.get("unfinished") or []
    if not missing:
        return None
    runs = sum(len(group["runs"]) for group in payload["groups"].values())
    return (
        f"Unfinished: {len(missing)} trial(s) wrote no result ({', '.join(missing)}); this "
        f"aggregate covers the {runs} finished run(s) only (siege-mj sweep --resume finishes them)."
    )


def format_console(payload: dict[str, Any]) -> str:
    """The summary and pair tables as plain text, after the unfinished trials if any."""
    from siege_mj.reporting.report import markdown_table

    note = unfinished_note(payload)
    return "\n\n".join(
        ([note] if note else [])
        + [markdown_table(*summary_table(payload)), markdown_table(*pairs_table(payload))]
    )


def profiles_figure(payload: dict[str, Any]) -> Any:
    """rliable's performance-profile plot of the success rates (runs x sets)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D
    from rliable import plot_utils

    thresholds = np.array(payload["profiles"]["thresholds"])
    names = list(payload["groups"])
    palette = plt.get_cmap("tab10")
    colors = {g: palette(i % 10) for i, g in enumerate(names)}
    figure, ax = plt.subplots(figsize=(7, 4))
    plot_utils.plot_performance_profiles(
        {g: np.array(payload["profiles"][g]["fraction"]) for g in names},
        thresholds,
        performance_profile_cis={g: np.array(payload["profiles"][g]["ci95"]) for g in names},
        ax=ax,
        colors=colors,
        xlabel=r"success rate $\tau$",
        ylabel=r"fraction of runs x sets above $\tau$",
    )
    # rliable draws unlabelled lines and bands: one legend entry per row, by its colour
    ax.legend(handles=[Line2D([0], [0], color=colors[g], label=g) for g in names], loc="lower left")
    figure.tight_layout()
    return figure


INTRO = (
    "Seed aggregate of a sweep: each run is one training seed, evaluated on {episodes} episodes of "
    "each set ({sets}). IQM: interquartile mean over runs x sets; intervals: 95 % stratified "
    "bootstrap over runs (rliable; 5,000 resamples, 2,000 for pairs; seed 0). P(x > y): the probability that a "
    "run of x scores higher than a run of y on a set, ties counted half. With few runs a row "
    "(two runs have three distinct resamples) the bootstrap intervals are narrower than the spread "
    "a new seed would show: read them as lower bounds on the uncertainty."
)


def runs_markdown(payload: dict[str, Any], command: str) -> str:
    """results.md."""
    from siege_mj.reporting.report import markdown_table

    return (
        "\n\n".join(
            [
                "# siege-mj bench --runs",
                INTRO.format(episodes=payload["episodes_per_set"], sets=", ".join(payload["sets"])),
                *([f"**{unfinished_note(payload)}**"] if unfinished_note(payload) else []),
                "## Per algorithm",
                markdown_table(*summary_table(payload)),
                "## Pairs",
                markdown_table(*pairs_table(payload)),
                "## Performance profiles\n\n![performance profiles](profiles.png)",
                "## Every run",
                markdown_table(*runs_table(payload)),
                f"Made with `{command}` from `{payload['sweep_dir']}` ({payload['created_utc']}).",
            ]
        )
        + "\n"
    )


def runs_html(payload: dict[str, Any], command: str) -> str:
    """index.html."""
    from siege_mj.reporting.report import html_image, html_page, html_table

    body = [
        "<h1>siege-mj bench --runs</h1>",
        f"<p>{html.escape(INTRO.format(episodes=payload['episodes_per_set'], sets=', '.join(payload['sets'])))}</p>",
        *(
            [f"<p><strong>{html.escape(note)}</strong></p>"]
            if (note := unfinished_note(payload))
            else []
        ),
        "<h2>Per algorithm</h2>",
        html_table(*summary_table(payload)),
        "<h2>Pairs</h2>",
        html_table(*pairs_table(payload)),
        "<h2>Performance profiles</h2>",
        html_image("profiles.png", "performance profiles of the success rate"),
        "<h2>Every run</h2>",
        html_table(*runs_table(payload)),
        f"<p>Made with <code>{html.escape(command)}</code> from <code>{html.escape(payload['sweep_dir'])}</code> "
        f'({html.escape(payload["created_utc"])}). Full data: <a href="results.json">results.json</a>.</p>',
    ]
    return html_page("siege-mj bench --runs", "\n".join(body))


def write_runs_report(
    sweep_dir: str | Path,
    out_dir: str | Path,
    command: str,
    log: Callable[[str], None] = print,
    reps: int | None = None,
) -> dict[str, Any]:
    """Aggregate ``sweep_dir`` (``reps``: as :func:`aggregate_runs`) and write the report into
    ``out_dir``; returns the payload."""
    payload = aggregate_runs(sweep_dir, log, reps)
    payload["command"] = command
    out = make_folder(out_dir)
    import matplotlib.pyplot as plt

    figure = profiles_figure(payload)
    save_figure(figure, out / "profiles.png")
    plt.close(figure)
    write_json_atomic(out / "results.json", payload)
    (out / "results.md").write_text(runs_markdown(payload, command))
    (out / "index.html").write_text(runs_html(payload, command))
    log(f"wrote {out}/results.json, results.md, index.html, profiles.png")
    return payload
