"""scripts/check_docs.py: the repository's docs pass it, and it catches a planted stale figure, a
module or path that does not exist, a stale output and a marker that outlived its text."""

from __future__ import annotations

import importlib.util
import re
import shutil
import subprocess
import sys
from pathlib import Path
from types import ModuleType

import pytest

ROOT = Path(__file__).resolve().parent.parent


def load_checker() -> ModuleType:
    spec = importlib.util.spec_from_file_location("check_docs", ROOT / "scripts" / "check_docs.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["check_docs"] = module
    spec.loader.exec_module(module)
    return module


check_docs = load_checker()


def messages(problems: list) -> str:
    return "\n".join(str(p) for p in problems)


def test_the_repository_passes() -> None:
    problems = check_docs.check(ROOT)
    assert not problems, "scripts/check_docs.py:\n" + messages(problems)


def readme_with(old: str, new: str) -> dict[str, str]:
    text = (ROOT / "README.md").read_text()
    assert text.count(old) == 1, f"the README no longer says {old!r}: update the test"
    return {"README.md": text.replace(old, new)}


def test_a_planted_stale_figure_is_caught_naming_doc_line_figure_and_source() -> None:
    text = (ROOT / "README.md").read_text()
    found = re.search(r"td3 (\d+) env steps/s", text)
    assert found, "the README no longer quotes td3's training rate: update the test"
    perf = [
        check_docs.Source(ROOT / "results" / "perf" / name) for name in ("perf.txt", "perf.json")
    ]
    stale = next(v for v in range(9973, 1, -7) if not any(s.has(v - 0.5, v + 0.5) for s in perf))
    start, end = found.span(1)
    texts = {"README.md": text[:start] + str(stale) + text[end:]}
    problems = [p for p in check_docs.check(ROOT, texts, staleness=False) if p.doc == "README.md"]
    hits = [p for p in problems if f'"{stale} env steps/s"' in p.message]
    assert len(hits) == 1, messages(problems)
    assert str(stale) in texts["README.md"].splitlines()[hits[0].line - 1]
    assert "results/perf/perf.txt" in hits[0].message


def test_a_missing_module_path_and_layout_entry_are_caught() -> None:
    texts = readme_with(
        "(`siege_mj/task/rules.py`) that the single env runs",
        "(`siege_mj/task/rules.py`, `siege_mj.task.evader.evade`, `siege_mj/task/reward.py` and "
        "`evader.py`) that the single env runs",
    )
    text = texts["README.md"]
    line = next(x for x in text.splitlines() if x.startswith("siege_mj/task/"))
    texts["README.md"] = text.replace(line, line + ", evader")
    found = messages(check_docs.check(ROOT, texts, staleness=False))
    assert "siege_mj.task.evader" in found and "does not exist" in found
    assert "siege_mj/task/reward.py, which does not exist" in found
    assert "layout lists 'evader' in siege_mj/task/" in found
    assert "names evader.py, which is no file in the repository" in found


def test_a_name_the_module_does_not_define_is_caught() -> None:
    texts = readme_with(
        "`siege_mj.policies.ego_set`) gives a",
        "`siege_mj.policies.ego_set.NoSuchExtractor`) gives a",
    )
    found = messages(check_docs.check(ROOT, texts, staleness=False))
    assert "siege_mj/policies/ego_set.py defines no NoSuchExtractor" in found


def small_tree(tmp_path: Path) -> Path:
    (tmp_path / "results" / "x").mkdir(parents=True)
    (tmp_path / "results" / "x" / "out.txt").write_text(
        "rate 14,565 world-steps/s; ratio 1.1312; success 0.98; wall_s 1124.0; mean -0.612\n"
    )
    (tmp_path / "benchmarks").mkdir()
    (tmp_path / "benchmarks" / "make_x.py").write_text("print('rate')\n")
    return tmp_path


def run_check(root: Path, doc: str) -> str:
    return messages(check_docs.check(root, {"README.md": doc}, staleness=False))


def test_the_documented_normalisations_match(tmp_path: Path) -> None:
    root = small_tree(tmp_path)
    doc = (
        "Made by `python benchmarks/make_x.py` ([out](results/x/out.txt)): 15 k world-steps/s, "
        "14,565 exactly, 1.13× the physics, 98 % success (0.98), 18.7 min, a difference of "
        "−0.6 points.\n"
    )
    assert run_check(root, doc) == ""


def test_figures_not_in_the_output_need_a_marker_with_a_reason(tmp_path: Path) -> None:
    root = small_tree(tmp_path)
    doc = "From [out](results/x/out.txt): 1.14× and 0.24 m.\n"
    found = run_check(root, doc)
    assert '"1.14×" is not in results/x/out.txt' in found and '"0.24 m"' in found
    marked = doc.replace("m.\n", 'm.\n<!-- check-docs allow "0.24 m": a setting -->\n').replace(
        "1.14×", "1.13×"
    )
    assert run_check(root, marked) == ""
    no_reason = marked.replace(": a setting", "")
    assert "give a reason" in run_check(root, no_reason)
    outlived = marked.replace("0.24 m.", "a setting.")
    assert 'marker "0.24 m" matches no figure' in run_check(root, outlived)


def test_measured_figures_without_a_cited_output_are_caught(tmp_path: Path) -> None:
    root = small_tree(tmp_path)
    doc = "`python benchmarks/make_x.py` gives 1.13× here.\n"
    assert "cites no committed output" in run_check(root, doc)
    after = doc + "<!-- check-docs unverified: a one-off run, not committed -->\n"
    assert run_check(root, after) == ""  # a marker line ends the paragraph it belongs to
    inline = doc.replace("here.", "here <!-- check-docs unverified: a one-off run -->.")
    assert run_check(root, inline) == ""


def test_a_bare_count_is_checked_when_marked(tmp_path: Path) -> None:
    root = small_tree(tmp_path)
    doc = 'From [out](results/x/out.txt): 526 cases <!-- check-docs count "526": the cases -->.\n'
    assert '"526" is not in results/x/out.txt' in run_check(root, doc)
    assert run_check(root, doc.replace("526", "1124")) == ""


def commit(root: Path, message: str, date: str) -> str:
    """Commit everything in ``root`` at ``date`` (author and committer); the short hash."""
    env = {
        "GIT_AUTHOR_NAME": "t",
        "GIT_AUTHOR_EMAIL": "t@example.com",
        "GIT_COMMITTER_NAME": "t",
        "GIT_COMMITTER_EMAIL": "t@example.com",
        "GIT_AUTHOR_DATE": date,
        "GIT_COMMITTER_DATE": date,
        "PATH": "/usr/bin:/bin",
    }
    for args in (["add", "-A"], ["commit", "-q", "-m", message]):
        subprocess.run(["git", "-C", str(root), *args], env=env, check=True, capture_output=True)
    done = subprocess.run(
        ["git", "-C", str(root), "rev-parse", "--short", "HEAD"],
        capture_output=True,
        text=True,
        check=True,
    )
    return done.stdout.strip()


@pytest.mark.skipif(shutil.which("git") is None, reason="needs git")
def test_an_output_older_than_its_producer_is_stale(tmp_path: Path) -> None:
    root = small_tree(tmp_path)
    (root / "scripts").mkdir()
    config = root / "scripts" / "check_docs.toml"
    config.write_text(
        '[[output]]\nfiles = ["results/x/out.txt"]\nmade_by = ["benchmarks/make_x.py"]\n'
        'command = "python benchmarks/make_x.py > results/x/out.txt"\n'
    )
    subprocess.run(["git", "init", "-q", str(root)], check=True)
    commit(root, "output and script", "2026-01-01T00:00:00")
    assert list(check_docs.stale_problems(root)) == []
    (root / "benchmarks" / "make_x.py").write_text("print('rate, faster')\n")
    later = commit(root, "script changed", "2026-01-02T00:00:00")
    stale = messages(list(check_docs.stale_problems(root)))
    assert "results/x/out.txt is older than " + later in stale
    assert "benchmarks/make_x.py" in stale and "python benchmarks/make_x.py" in stale
    config.write_text(config.read_text() + f'unchanged_by = ["{later}"]  # a comment only\n')
    assert list(check_docs.stale_problems(root)) == []
    (root / "results" / "x" / "out.txt").write_text("re-made\n")
    config.write_text(config.read_text().replace(f'unchanged_by = ["{later}"]', ""))
    commit(root, "output re-made", "2026-01-03T00:00:00")
    assert list(check_docs.stale_problems(root)) == []
