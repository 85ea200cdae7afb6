"""How much room does a capture leave between pursuers, per team size n? (issue 15, groundwork)

A capture (eq. 2 generalised) puts every pursuer in the band d_min < d < d_max around the target
with neighbour angles within 360/n ± angle_tol; a collision is any two vehicle centres at or
below collision_distance_m, and that distance equals the band's inner edge. Per n this prints:

- the closest and farthest two neighbours can be in a capture (analytic: both at d_min with the
  narrowest angle, both at d_max with the widest), and the margin of the best case over the
  collision distance;
- the share of capture configurations with no pursuer pair in collision (Monte Carlo: radii
  uniform in the band, angular gaps uniform within the tolerance and summing to 360);
- with ``--episodes N``, the Traditional controller's success and collision rates on N random
  starts (kinematic twin), the reference a learned team-size-free policy must beat.

    python benchmarks/team_geometry.py [--ns 3,4,5,6] [--samples 20000] [--episodes 0]
"""

from __future__ import annotations

import argparse
import dataclasses
import math

import numpy as np

from siege_mj.config import TaskConfig
from siege_mj.task.capture import is_captured, pursuer_pair_distances


def neighbour_extremes(n: int, d_min: float, d_max: float, tol_deg: float) -> tuple[float, float]:
    """Closest and farthest neighbour distances (m) over the capture set of n pursuers."""
    narrow = math.radians(max(360.0 / n - tol_deg, 0.0))
    wide = math.radians(min(360.0 / n + tol_deg, 180.0))
    return 2 * d_min * math.sin(narrow / 2), 2 * d_max * math.sin(wide / 2)


def collision_free_share(
    n: int, task: TaskConfig, samples: int, rng: np.random.Generator
) -> tuple[float, int]:
    """Share of sampled capture configurations whose pursuers are all farther apart than the
    collision distance, and how many configurations were sampled (each checked with
    :func:`is_captured`, the task's own condition)."""
    capture = task.capture
    tol, even = capture.angle_tol_deg, 360.0 / n
    free = drawn = 0
    while drawn < samples:
        gaps = rng.uniform(even - tol, even + tol, size=n - 1)
        last = 360.0 - gaps.sum()
        if abs(last - even) > tol:
            continue
        angles = np.radians(np.concatenate([[0.0], np.cumsum(gaps)]) + rng.uniform(0, 360))
        radii = rng.uniform(capture.d_min_m, capture.d_max_m, size=n)
        pursuers = np.column_stack([radii * np.cos(angles), radii * np.sin(angles)])
        if not is_captured(
            np.zeros(2), pursuers, capture.d_min_m, capture.d_max_m, capture.angle_tol_deg
        ):
            continue
        drawn += 1
        free += bool(pursuer_pair_distances(pursuers).min() > task.collision_distance_m)
    return free / drawn, drawn


def traditional_at(n: int, episodes: int) -> dict:
    """The Traditional controller's summary on ``episodes`` random starts with n pursuers."""
    from siege_mj.evaluation.runner import evaluate

    task = dataclasses.replace(TaskConfig(), n_pursuers=n)
    return evaluate("traditional", task, backend="kinematic", seeds=range(episodes)).summary


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ns", default="3,4,5,6", help="team sizes (default 3,4,5,6)")
    parser.add_argument("--samples", type=int, default=20000, help="capture configurations per n")
    parser.add_argument("--episodes", type=int, default=0, help="Traditional episodes per n")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    task = TaskConfig()
    capture = task.capture
    rng = np.random.default_rng(args.seed)
    print(
        f"band ({capture.d_min_m:g}, {capture.d_max_m:g}) m, neighbour angles 360/n ± "
        f"{capture.angle_tol_deg:g} deg, collision at <= {task.collision_distance_m:g} m"
    )
    print(
        f"{'n':>2} {'closest':>8} {'farthest':>9} {'best margin':>12} {'collision-free':>15}"
        + ("  traditional success / collisions" if args.episodes else "")
    )
    for n in (int(x) for x in args.ns.split(",")):
        closest, farthest = neighbour_extremes(
            n, capture.d_min_m, capture.d_max_m, capture.angle_tol_deg
        )
        share, _ = collision_free_share(n, task, args.samples, rng)
        line = (
            f"{n:>2} {closest:7.3f}m {farthest:8.3f}m "
            f"{(farthest - task.collision_distance_m) * 1e3:9.0f} mm {share:14.1%}"
        )
        if args.episodes:
            summary = traditional_at(n, args.episodes)
            line += f"  {summary['success_rate']:.0%} / {summary['collision_rate']:.0%}"
        print(line, flush=True)


if __name__ == "__main__":
    main()
