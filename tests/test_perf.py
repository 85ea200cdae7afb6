"""`siege-mj perf` runs and reports its ratios; batched evaluation of learned policies replays the
loop (siege_mj/reporting/perf.py, siege_mj/evaluation/runner.py)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from siege_mj.config import TaskConfig
from siege_mj.evaluation.runner import evaluate
from siege_mj.reporting.perf import format_perf, run_perf


def test_perf_quick_measures_each_part_as_a_ratio():
    results = run_perf(quick=True, repeats=1, progress=False, sections=["kinematic", "memory"])
    rows = {r["what"]: r for r in results["rows"]}
    assert set(rows) == {"kinematic twin at 1 worlds", "kinematic twin at 16 worlds"}
    for row in rows.values():
        assert row["ratio"] == pytest.approx(row["numerator_rate"] / row["denominator_rate"])
        assert row["numerator_rate"] > 0 and row["denominator_rate"] > 0
    assert results["memory"]["worlds"] == 16 and results["memory"]["rss_mb"] > 0
    text = format_perf(results)
    assert "kinematic twin at 16 worlds" in text and "MuJoCo worlds add" in text


def test_perf_cli_writes_json_and_refuses_unknown_parts(tmp_path):
    out = tmp_path / "perf.json"
    done = subprocess.run(
        [sys.executable, "-m", "siege_mj.cli", "perf", "--quick", "--only", "single",
         "--repeats", "1", "--no-progress", "--json", str(out)],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    (row,) = json.loads(out.read_text())["rows"]
    assert row["what"].startswith("single env overhead") and row["ratio"] > 0
    bad = subprocess.run(
        [sys.executable, "-m", "siege_mj.cli", "perf", "--only", "single,bogus"],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert bad.returncode == 2 and "unknown part 'bogus'" in bad.stderr
    assert "Traceback" not in bad.stderr


def test_batched_evaluation_of_a_learned_policy_replays_the_loop():
    task = TaskConfig(scenarios="random")
    loop = evaluate("sac", task, "kinematic", range(6), False, n_worlds=1)
    batched = evaluate("sac", task, "kinematic", range(6), False, n_worlds=4)
    assert batched.per_episode == loop.per_episode


def test_n_worlds_must_be_positive():
    with pytest.raises(ValueError, match="n_worlds must be an integer >= 1"):
        evaluate("traditional", TaskConfig(), "kinematic", range(2), False, n_worlds=0)
