"""Speed of the kinematic twin: env-steps/s of the bare backends, 4 vehicles (3 pursuers + target).

One env-step is one world advanced by one 0.1 s control step, so a W-world step counts W. Prints,
for ``VectorKinematicBackend`` at several W and for the single ``KinematicBackend``, the median over
interleaved rounds (this machine is shared and noisy) of ``step`` alone and of ``step`` followed by
``poses_and_velocities`` (what a task reads every step). One core.

    python benchmarks/bench_vector_kinematic.py [--rounds 7] [--seconds 0.3]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from collections.abc import Callable

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np

from siege_mj.sim.backends import KinematicBackend
from siege_mj.sim.scene import vehicle_names
from siege_mj.sim.vector_kinematic import VectorKinematicBackend

CONTROL_DT_S = 0.1
VEHICLES = vehicle_names(3)
WORLDS = (1, 64, 1024, 4096)
POOL = 8  # distinct command arrays, cycled, so drawing random numbers is not timed


def commands(rng: np.random.Generator, shape: tuple[int, ...]) -> list[np.ndarray]:
    pool = []
    for _ in range(POOL):
        c = np.stack([rng.uniform(0.0, 0.5, shape), rng.uniform(-1.0, 1.0, shape)], axis=-1)
        c[rng.random(shape) < 0.05, 1] = (
            0.0  # a few exact straight lines; a policy seldom gives ω = 0
        )
        pool.append(c)
    return pool


def vector_case(n_worlds: int, read: bool) -> tuple[Callable[[int], None], int]:
    rng = np.random.default_rng(n_worlds)
    backend = VectorKinematicBackend(VEHICLES, n_worlds)
    backend.reset(np.arange(n_worlds), rng.uniform(-1.0, 1.0, (n_worlds, len(VEHICLES), 3)))
    pool = commands(rng, (n_worlds, len(VEHICLES)))

    def run(steps: int) -> None:
        for i in range(steps):
            backend.step(pool[i % POOL], CONTROL_DT_S)
            if read:
                backend.poses_and_velocities()

    return run, n_worlds


def single_case(read: bool) -> tuple[Callable[[int], None], int]:
    rng = np.random.default_rng(0)
    backend = KinematicBackend(VEHICLES)
    backend.reset(rng.uniform(-1.0, 1.0, (len(VEHICLES), 3)))
    pool = commands(rng, (len(VEHICLES),))

    def run(steps: int) -> None:
        for i in range(steps):
            backend.step(pool[i % POOL], CONTROL_DT_S)
            if read:
                backend.poses_and_velocities()

    return run, 1


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=7)
    parser.add_argument("--seconds", type=float, default=0.3, help="target time per timed round")
    args = parser.parse_args()
    cases: dict[str, tuple[Callable[[int], None], int]] = {}
    for read in (False, True):
        cases[f"KinematicBackend, 1 world, read={read}"] = single_case(read)
        for n_worlds in WORLDS:
            cases[f"VectorKinematicBackend, W={n_worlds}, read={read}"] = vector_case(
                n_worlds, read
            )
    # Calibrate each case's step count to about --seconds, then time the rounds interleaved.
    steps = {}
    for name, (run, _) in cases.items():
        start = time.perf_counter()
        run(20)
        per_step = (time.perf_counter() - start) / 20
        steps[name] = max(20, round(args.seconds / per_step))
    samples: dict[str, list[float]] = {name: [] for name in cases}
    for _ in range(args.rounds):
        for name, (run, n_worlds) in cases.items():
            start = time.perf_counter()
            run(steps[name])
            samples[name].append(steps[name] * n_worlds / (time.perf_counter() - start))
    print(f"numpy {np.__version__}, {len(VEHICLES)} vehicles per world, median of {args.rounds}")
    print(f"{'backend':<44} {'env-steps/s':>12} {'µs per step':>12}")
    for name, (_, n_worlds) in cases.items():
        rate = statistics.median(samples[name])
        print(f"{name:<44} {rate:>12,.0f} {n_worlds / rate * 1e6:>12.1f}")


if __name__ == "__main__":
    main()
