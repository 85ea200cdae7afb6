"""Markdown and self-contained HTML for bench and demo reports (standard library only).

An HTML report is one ``index.html`` with inline CSS and no scripts, fonts or network resources;
its images and video are files in the same folder, referenced by relative paths (so the folder
can be opened, zipped or committed as it is).
"""

from __future__ import annotations

import html
import math
from collections.abc import Mapping, Sequence
from typing import Any

# Table 2 of the paper (100 experiments), keyed by our algorithm names. TD3 is not in Table 2.
PAPER_TABLE2: dict[str, dict[str, Any]] = {
    "traditional": {
        "paper_name": "Traditional",
        "path_length_m": 3.81,
        "capture_time_s": 20.23,
        "formation_time_s": 8.9,
        "success_rate": 0.66,
    },
    "sac": {
        "paper_name": "SAC",
        "path_length_m": 3.59,
        "capture_time_s": 11.7,
        "formation_time_s": 7.4,
        "success_rate": 0.83,
    },
    "attn_sac": {
        "paper_name": "Ours (attention SAC)",
        "path_length_m": 3.28,
        "capture_time_s": 10.8,
        "formation_time_s": 7.0,
        "success_rate": 0.92,
    },
}

METRIC_DEFINITIONS = (
    ("success", "episodes ending in capture (eq. 2), with the 95% Wilson score interval"),
    (
        "path length",
        "mean over episodes of the mean path length driven per pursuer (Table 2's 'average distance')",
    ),
    (
        "capture time",
        "mean time until capture, over the successful episodes (Table 2's 'consumption time')",
    ),
    (
        "formation time",
        "mean first time the encirclement holds (neighbour angles 360°/n ± tolerance with T inside the pursuers' polygon), over the episodes where it formed",
    ),
    (
        "collision / escape / timeout / too far",
        "fractions of episodes with that outcome, each with its Wilson interval",
    ),
    ("intervals of means", "95% percentile bootstrap of the mean (2000 resamples, seed 0)"),
)

CSS = """
body { font-family: -apple-system, 'Segoe UI', Helvetica, Arial, sans-serif; margin: 2em auto;
       max-width: 1100px; padding: 0 1em; color: #222; line-height: 1.45; }
h1 { font-size: 1.6em; margin-bottom: 0.2em; } h2 { font-size: 1.2em; margin-top: 1.6em;
       border-bottom: 1px solid #ddd; padding-bottom: 0.2em; }
table { border-collapse: collapse; margin: 0.6em 0; font-size: 0.92em; }
th, td { border: 1px solid #ccc; padding: 0.3em 0.6em; text-align: right; }
th { background: #f2f2f2; } td:first-child, th:first-child { text-align: left; }
code, pre { background: #f6f6f6; border-radius: 3px; padding: 0.1em 0.3em; font-size: 0.9em; }
pre { padding: 0.6em; overflow-x: auto; white-space: pre-wrap; }
.note { background: #fff7e0; border-left: 4px solid #f0a000; padding: 0.4em 0.8em; }
.muted { color: #666; font-size: 0.9em; }
img, video { max-width: 100%; height: auto; border: 1px solid #ddd; }
details { margin: 0.6em 0; } .captured { color: #2a8a4a; } .failed { color: #b33; }
"""


# -- formatting ------------------------------------------------------------------------------

_GENERIC_STEMS = ("model", "best_model", "final_model", "best", "final")


def policy_label(text: str) -> str:
    """A short report name for a policy: the name itself, or a checkpoint path's file stem.

    Generic stems of a training run folder get the run's folder name:
    ``runs/sac_seed0/best_model.zip`` -> ``sac_seed0/best_model`` and
    ``runs/sac_seed0/checkpoints/step_000020000/model.zip`` -> ``sac_seed0/step_000020000``.
    """
    from pathlib import PurePath

    path = PurePath(text)
    if path.suffix not in (".zip", ".pt") and len(path.parts) == 1:
        return text
    stem = path.name.removesuffix(".policy.pt").removesuffix(path.suffix)
    if stem not in _GENERIC_STEMS:
        return stem
    parents = [p for p in path.parent.parts if p not in ("checkpoints", "/", "")]
    if stem == "model" and len(parents) >= 2:
        return f"{parents[-2]}/{parents[-1]}"
    return f"{parents[-1]}/{stem}" if parents else stem


def fmt_value(value: float | None, digits: int = 2, percent: bool = False) -> str:
    """A number (or a percentage), ``n/a`` for None."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "n/a"
    return f"{100 * value:.0f}%" if percent else f"{value:.{digits}f}"


def fmt_ci(
    value: float | None, ci: Sequence[float] | None, digits: int = 2, percent: bool = False
) -> str:
    """``value [low, high]``; ``n/a`` when there is no value."""
    if value is None:
        return "n/a"
    text = fmt_value(value, digits, percent)
    if ci is None:
        return text
    return f"{text} [{fmt_value(ci[0], digits, percent)}, {fmt_value(ci[1], digits, percent)}]"


# Columns of the comparison table: (header, metric key, digits, percent).
TABLE_COLUMNS = (
    ("success", "success_rate", 0, True),
    ("path length / m", "path_length_m", 2, False),
    ("capture time / s", "capture_time_s", 2, False),
    ("formation time / s", "formation_time_s", 2, False),
    ("collision", "collision_rate", 0, True),
    ("escape", "escape_rate", 0, True),
    ("timeout", "timeout_rate", 0, True),
    ("too far", "too_far_rate", 0, True),
)


def metrics_rows(algorithms: Mapping[str, Mapping[str, Any]]) -> tuple[list[str], list[list[str]]]:
    """(headers, rows) of the comparison table from ``{algo: {"metrics": {...}}}``."""
    headers = ["algorithm", "episodes", *(c[0] for c in TABLE_COLUMNS)]
    rows = []
    for name, entry in algorithms.items():
        m = entry["metrics"]
        row = [name, str(m["episodes"])]
        for _, key, digits, percent in TABLE_COLUMNS:
            row.append(fmt_ci(m[key], m.get(f"{key}_ci95"), digits, percent))
        rows.append(row)
    return headers, rows


def paper_rows() -> tuple[list[str], list[list[str]]]:
    """(headers, rows) of the paper's Table 2."""
    headers = [
        "algorithm (paper)",
        "success",
        "average distance / m",
        "consumption time / s",
        "formation time / s",
    ]
    rows = [
        [
            f"{ref['paper_name']}: `{name}`",
            fmt_value(ref["success_rate"], percent=True),
            fmt_value(ref["path_length_m"]),
            fmt_value(ref["capture_time_s"]),
            fmt_value(ref["formation_time_s"], 1),
        ]
        for name, ref in PAPER_TABLE2.items()
    ]
    return headers, rows


def markdown_table(headers: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """A GitHub-flavoured Markdown table (first column left-aligned, the rest right-aligned)."""
    lines = [
        "| " + " | ".join(headers) + " |",
        "|" + "|".join([":---", *["---:"] * (len(headers) - 1)]) + "|",
    ]
    lines += ["| " + " | ".join(str(c).replace("|", "\\|") for c in row) + " |" for row in rows]
    return "\n".join(lines)


def html_table(headers: Sequence[str], rows: Sequence[Sequence[str]], raw: bool = False) -> str:
    """An HTML table; cells are escaped unless ``raw``."""

    def cell(text: str) -> str:
        return text if raw else html.escape(str(text)).replace("`", "")

    head = "".join(f"<th>{html.escape(h)}</th>" for h in headers)
    body = "".join("<tr>" + "".join(f"<td>{cell(c)}</td>" for c in row) + "</tr>" for row in rows)
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def html_page(title: str, body: str) -> str:
    """A complete HTML document with the inline stylesheet."""
    return (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        f'<meta name="viewport" content="width=device-width, initial-scale=1">'
        f"<title>{html.escape(title)}</title><style>{CSS}</style></head>\n<body>\n{body}\n</body></html>\n"
    )


def html_image(src: str, alt: str) -> str:
    return f'<p><img src="{html.escape(src)}" alt="{html.escape(alt)}"></p>'


def html_video(src: str, poster: str | None = None) -> str:
    poster_attr = f' poster="{html.escape(poster)}"' if poster else ""
    return (
        f'<p><video controls loop muted playsinline preload="metadata"{poster_attr}>'
        f'<source src="{html.escape(src)}" type="video/mp4">'
        f'Your browser cannot play mp4: <a href="{html.escape(src)}">download {html.escape(src)}</a>.'
        "</video></p>"
    )


def html_definitions() -> str:
    items = "".join(
        f"<li><b>{html.escape(k)}</b>: {html.escape(v)}</li>" for k, v in METRIC_DEFINITIONS
    )
    return f'<ul class="muted">{items}</ul>'


def markdown_definitions() -> str:
    return "\n".join(f"- **{k}**: {v}" for k, v in METRIC_DEFINITIONS)


def config_lines(config: Mapping[str, Any]) -> list[str]:
    """Human lines for a run configuration block (evaluation.run_config's keys)."""
    seeds = config.get("seeds", {})
    first, count = seeds.get("first"), seeds.get("count")
    physics = config.get("physics", {})
    return [
        f"backend: {config.get('backend')}",
        f"scenarios: {config.get('scenarios')}",
        f"seeds: {first}..{first + count - 1} ({count} episodes)" if count else "seeds: n/a",
        f"observation: {config.get('observation')}",
        f"reward: {config.get('reward')} (angle unit {config.get('reward_angle_unit')})",
        f"evader: {config.get('evader_strategy')}",
        f"pursuers: {config.get('n_pursuers')}",
        "physics: " + ", ".join(f"{k}={v}" for k, v in physics.items()),
        f"siege-mj {config.get('siege_mj_version')}",
    ]
