"""Check that a bench reproduces a reference bench episode by episode.

    python scripts/compare_bench.py REFERENCE.json            # re-evaluate here, then compare
    python scripts/compare_bench.py REFERENCE.json NEW.json   # compare two results.json files

REFERENCE and NEW are ``siege-mj bench`` results.json files. Without NEW, every algorithm of the
reference is evaluated again in this process on the reference's episodes (seeds, scenarios,
backend). Every per-episode field (outcome, steps, capture and formation times) must match
exactly and the path length to 1 µm, the rule of tests/test_regression.py (path lengths sum
hypotenuses, whose last bit C's ``hypot`` and CPython's ``math.hypot`` round differently, and
float32 policy outputs, which differ between CPUs); the script prints one line per algorithm, with
the largest path-length difference, and exits 1 on any difference.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any


def rerun(reference: dict[str, Any]) -> dict[str, list[dict[str, Any]]]:
    """Per-episode records of every reference algorithm, evaluated again with its settings."""
    from siege_mj.config import TaskConfig
    from siege_mj.evaluation.runner import evaluate

    config = reference["config"]
    task = TaskConfig(scenarios=config["scenarios"], n_pursuers=config["n_pursuers"])
    first, count = reference["seeds"]["first"], reference["seeds"]["count"]
    return {
        name: evaluate(name, task, reference["backend"], range(first, first + count)).per_episode
        for name in reference["algorithms"]
    }


def same_episode(old: dict[str, Any], new: dict[str, Any]) -> bool:
    """Every field equal, the path length to 1 µm."""
    exact = [key for key in old if key != "path_length_m"]
    return all(old[k] == new.get(k) for k in exact) and (
        abs(old["path_length_m"] - new["path_length_m"]) < 1e-6
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawTextHelpFormatter
    )
    parser.add_argument("reference", type=Path)
    parser.add_argument("new", type=Path, nargs="?")
    args = parser.parse_args(argv)
    reference = json.loads(args.reference.read_text())
    if args.new is None:
        new = rerun(reference)
    else:
        new = {
            k: v["per_episode"] for k, v in json.loads(args.new.read_text())["algorithms"].items()
        }
    differences = 0
    for name, entry in reference["algorithms"].items():
        old_episodes = entry["per_episode"]
        new_episodes = new.get(name)
        if new_episodes is None:
            print(f"{name}: missing from the new results")
            differences += 1
            continue
        pairs = list(zip(old_episodes, new_episodes, strict=False))
        changed = [o["seed"] for o, n in pairs if not same_episode(o, n)]
        path_delta = max(
            (abs(o["path_length_m"] - n["path_length_m"]) for o, n in pairs), default=0
        )
        changed += [e["seed"] for e in old_episodes[len(new_episodes) :]]
        outcomes = sum(
            o["outcome"] == n["outcome"] for o, n in zip(old_episodes, new_episodes, strict=False)
        )
        print(
            f"{name}: {len(old_episodes) - len(changed)}/{len(old_episodes)} episodes identical, "
            f"{outcomes}/{len(old_episodes)} outcomes equal, path lengths within {path_delta:.1e} m"
            + (f"; differing seeds {changed[:10]}" if changed else "")
        )
        differences += len(changed)
    print("identical" if differences == 0 else f"{differences} episode(s) differ")
    return 0 if differences == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
