"""MuJoCo Warp against the C backend: the physics checks' figures and episode outcomes, one run.

python benchmarks/warp_agreement.py [--seconds 5] [--episodes 20] [--device cpu]

The physics checks (``benchmarks/physics_checks.py``) as four worlds of one batch, one vehicle each,
stepped at 0.01 s on ``mujoco.batch`` and on MuJoCo Warp alike: straight (0.3 m/s), spin (1 rad/s),
arc (0.5 m/s, 1 rad/s) and a slip start (friction 0.1 in that world only: per-world physics). Then the Traditional
controller's episodes on both backends, seed by seed. tests/test_warp_backend.py asserts the
tolerances (``siege_mj.sim2real.manoeuvres.TOLERANCES``) on a short version.
"""

from __future__ import annotations

import argparse
import time
from typing import Any

from siege_mj.config import TaskConfig
from siege_mj.sim2real.manoeuvres import TOLERANCES, c_batch, manoeuvre_figures, warp_batch


def outcomes(backend: str, task: TaskConfig, seeds: list[int]) -> list[dict[str, Any]]:
    """The Traditional controller's per-episode records on ``backend``, all seeds batched."""
    from siege_mj.evaluation.runner import evaluate

    return evaluate("traditional", task, backend, seeds, False, n_worlds=len(seeds)).per_episode


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=5.0, help="manoeuvre length (default 5)")
    parser.add_argument(
        "--episodes", type=int, default=20, help="Traditional episodes (default 20)"
    )
    parser.add_argument("--device", help="Warp device (default: cuda if present, else cpu)")
    args = parser.parse_args()
    import warp

    from siege_mj.sim.warp_backend import default_device

    device = args.device or default_device()
    print(f"warp {warp.__version__} on {device}; manoeuvres of {args.seconds:g} s")
    t0 = time.perf_counter()
    reference = manoeuvre_figures(c_batch, args.seconds)
    t1 = time.perf_counter()
    warp_figures = manoeuvre_figures(warp_batch(device), args.seconds)
    t2 = time.perf_counter()
    print("| figure | C (mujoco.batch) | MuJoCo Warp | difference | tolerance | within |")
    print("|---|---:|---:|---:|---:|---|")
    for name, tolerance in TOLERANCES.items():
        diff = warp_figures[name] - reference[name]
        ok = "yes" if abs(diff) <= tolerance else "NO"
        print(
            f"| {name} | {reference[name]:.4f} | {warp_figures[name]:.4f} | {diff:+.4f} | "
            f"{tolerance:g} | {ok} |"
        )
    print(f"manoeuvres took {t1 - t0:.1f} s on C, {t2 - t1:.1f} s on Warp")
    seeds = list(range(args.episodes))
    task = TaskConfig()
    t0 = time.perf_counter()
    c_records = outcomes("mujoco", task, seeds)
    t1 = time.perf_counter()
    w_records = outcomes("mujoco_warp", task, seeds)
    t2 = time.perf_counter()
    same = [a["outcome"] == b["outcome"] for a, b in zip(c_records, w_records, strict=True)]
    print("\n| seed | C outcome | C steps | Warp outcome | Warp steps |")
    print("|---:|---|---:|---|---:|")
    for seed, a, b in zip(seeds, c_records, w_records, strict=True):
        print(f"| {seed} | {a['outcome']} | {a['steps']} | {b['outcome']} | {b['steps']} |")
    print(
        f"Traditional, {len(seeds)} episodes: {sum(same)} / {len(seeds)} identical outcomes; "
        f"C {sum(r['outcome'] == 'captured' for r in c_records)} captured, Warp "
        f"{sum(r['outcome'] == 'captured' for r in w_records)}; took {t1 - t0:.1f} s on C, "
        f"{t2 - t1:.1f} s on Warp"
    )


if __name__ == "__main__":
    main()
