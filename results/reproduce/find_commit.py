"""Bisect the commits touching siege_mj/ in 8cbcccc..c09ca65 (the code that trained the shipped
attn_sac, sac and td3, to the code the table2 sweep ran on) for the first whose Traditional-
controller demonstrations differ: each commit unpacked with `git archive`, its first 1000
commands (kinematic twin) recorded by demonstrations.py and compared with 8cbcccc's
(/tmp/repro/d_old_k.npz, from `PYTHONPATH=<8cbcccc> python results/reproduce/demonstrations.py
baselines/attn_sac.toml kinematic 40000 /tmp/repro/d_old_k.npz`).

    python results/reproduce/find_commit.py > results/reproduce/find_commit.txt
"""

import os
import subprocess
from pathlib import Path

import numpy as np

ROOT = str(Path(__file__).resolve().parents[2])
commits = subprocess.run(
    ["git", "-C", ROOT, "rev-list", "--reverse", "8cbcccc..c09ca65", "--", "siege_mj"],
    capture_output=True,
    text=True,
    check=True,
).stdout.split()
ref = np.load("/tmp/repro/d_old_k.npz")["commands"][:1000]
cache: dict[str, bool | None] = {}


def differs(i: int) -> bool | None:
    c = commits[i]
    if c in cache:
        return cache[c]
    tree = f"/tmp/bis/{c[:7]}"
    if not os.path.exists(tree):
        os.makedirs(tree)
        subprocess.run(f"git -C {ROOT} archive {c} | tar -x -C {tree}", shell=True, check=True)
    out = f"{tree}.npz"
    env = dict(os.environ, PYTHONPATH=tree, MUJOCO_GL="egl")
    r = subprocess.run(
        [
            f"{ROOT}/.venv/bin/python",
            f"{ROOT}/results/reproduce/demonstrations.py",
            f"{ROOT}/baselines/attn_sac.toml",
            "kinematic",
            "1000",
            out,
        ],
        env=env,
        capture_output=True,
        text=True,
    )
    if r.returncode:
        print(c[:7], "failed", r.stderr[-300:], flush=True)
        cache[c] = None
        return None
    d = not np.array_equal(np.load(out)["commands"], ref)
    print(i, c[:7], "differs" if d else "same", flush=True)
    cache[c] = d
    return d


lo, hi = 0, len(commits) - 1  # find first differing
print("last", differs(hi), flush=True)
while lo < hi:
    mid = (lo + hi) // 2
    d = differs(mid)
    if d is None:
        print("stop at failure")
        break
    if d:
        hi = mid
    else:
        lo = mid + 1
print("first differing:", lo, commits[lo], flush=True)
subprocess.run(["git", "-C", ROOT, "log", "-1", "--format=%h %ad %s", "--date=iso", commits[lo]])
