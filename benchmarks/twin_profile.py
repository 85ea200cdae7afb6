"""Where a vector step of the kinematic twin spends its time, by component (issue 29's profile).

``gymnasium.make_vec("siege_mj/SiegeKinematic-v0", num_envs=N)`` with fixed random actions (as
benchmarks/peers.py steps it, autoresets included): first the unprofiled rate, then cProfile's
own time of every function, summed by the component its file belongs to. cProfile slows Python
calls more than compiled ones, so the shares are a guide; the rate line is the measurement.

Run it on the code it should profile (``PYTHONPATH`` at another checkout profiles that one):

    python benchmarks/twin_profile.py --worlds 1024 --label after
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import subprocess
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

# (component, substrings of the file paths whose functions it counts), first match wins
COMPONENTS: tuple[tuple[str, tuple[str, ...]], ...] = (
    (
        "resets: start and seed draws",
        ("task/scenarios.py", "task/start_draws.py", "numpy.random", "vector.py:_draw"),
    ),
    (
        "resets: worlds and backend",
        (
            "task/worlds.py:reset",
            "vector_kinematic.py:reset",
            "rules.py:begin",
            "vector.py:restart",
        ),
    ),
    ("kinematics (eq. 1)", ("sim/vector_kinematic.py", "sim/drive.py", "geometry.py")),
    ("capture and terminations", ("task/rules.py",)),
    ("observation", ("task/observations",)),
    ("evader", ("task/evaders",)),
    ("reward", ("task/rewards",)),
    ("infos", ("envs/infos.py", "vector.py:step_infos", "vector.py:final_infos", "_masked")),
)


def component(filename: str, line: int, name: str) -> str:
    where = f"{filename}:{name}"
    for label, needles in COMPONENTS:
        if any(needle in where for needle in needles):
            return label
    return "the rest (vector env, task step, numpy)"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--worlds", type=int, default=1024, help="worlds (1024)")
    parser.add_argument("--steps", type=int, default=300, help="profiled steps (300)")
    parser.add_argument("--seconds", type=float, default=3.0, help="unprofiled window (3 s)")
    parser.add_argument("--label", default="", help="a name for this profile in the output")
    args = parser.parse_args(argv)
    import gymnasium as gym

    import siege_mj

    package = Path(siege_mj.__file__).resolve().parent
    commit = subprocess.run(
        ["git", "-C", str(package), "rev-parse", "--short", "HEAD"],
        capture_output=True, text=True, check=False,
    ).stdout.strip()  # fmt: skip
    envs = gym.make_vec(
        "siege_mj/SiegeKinematic-v0", num_envs=args.worlds, vectorization_mode="vector_entry_point"
    )
    envs.reset(seed=0)
    actions = np.random.default_rng(0).uniform(-1, 1, envs.action_space.shape).astype(np.float32)
    for _ in range(50):
        envs.step(actions)
    start, steps = time.perf_counter(), 0
    while time.perf_counter() - start < args.seconds:
        envs.step(actions)
        steps += 1
    rate = steps * args.worlds / (time.perf_counter() - start)
    profile = cProfile.Profile()
    profile.enable()
    for _ in range(args.steps):
        envs.step(actions)
    profile.disable()
    stats = pstats.Stats(profile)
    totals: dict[str, float] = defaultdict(float)
    for (filename, line, name), (_, _, own, _, _) in stats.stats.items():  # type: ignore[attr-defined]
        totals[component(filename, line, name)] += own
    whole = sum(totals.values())
    print(f"## {args.label or 'profile'}: siege_mj at {commit or package} ({package})")
    print(
        f"unprofiled: {rate:,.0f} env-steps/s at {args.worlds} worlds "
        f"({args.worlds / rate * 1e3:.2f} ms per vector step)"
    )
    print(f"profiled {args.steps} steps: {whole / args.steps * 1e3:.2f} ms per step under cProfile")
    print("| component | ms per step (profiled) | share |")
    print("|---|---:|---:|")
    for label, seconds in sorted(totals.items(), key=lambda item: -item[1]):
        print(f"| {label} | {seconds / args.steps * 1e3:.3f} | {seconds / whole:.0%} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
