"""Speed of many worlds at once: BatchedMujocoBackend.step against bare Batch.step and the loop.

At W worlds of the 4-vehicle scene (3 pursuers + target), one env-step is one 0.1 s control step of
one world (20 physics steps). Prints env-steps/s, median over interleaved rounds (this machine is
noisy), of

- ``BatchedMujocoBackend.step`` at 1 and 2 threads,
- bare ``mujoco.batch.Batch.step(nstep=20)`` of the same model with fixed ctrl, at 1 and 2 threads,
- a loop of W single ``MujocoBackend.step`` calls,

then the ratios: backend overhead (bare / backend), thread speed-up (2 / 1) and batched vs loop.

    python benchmarks/bench_batched.py [--worlds 64] [--steps 10] [--rounds 3]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from collections.abc import Callable

os.environ.setdefault("OMP_NUM_THREADS", "1")

import mujoco
import mujoco.batch
import numpy as np

from siege_mj.sim.backends import MujocoBackend
from siege_mj.sim.batched import BatchedMujocoBackend
from siege_mj.sim.scene import vehicle_names

CONTROL_DT_S = 0.1
START = np.array([[0.91, 1.0, 0.0], [-0.12, 0.52, 1.0], [0.0, 0.0, 2.0], [0.51, 0.48, 3.0]])
COMMAND = np.array([0.3, 1.0])  # circles: the wheels roll and the contacts are an episode's


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--worlds", type=int, default=64)
    parser.add_argument("--steps", type=int, default=10, help="control steps per timed round")
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    vehicles = vehicle_names(3)
    worlds = args.worlds
    starts = np.broadcast_to(START, (worlds, *START.shape))
    commands = np.broadcast_to(COMMAND, (worlds, len(vehicles), 2)).copy()

    batched = {n: BatchedMujocoBackend(vehicles, worlds, nthread=n) for n in (1, 2)}
    singles = [MujocoBackend(vehicles) for _ in range(worlds)]
    substeps = int(batched[1].substeps_for(CONTROL_DT_S)[0])
    # Bare batches on the backend's model, with the wheel targets the command maps to.
    bare = {n: mujoco.batch.Batch(batched[1].model, worlds, nthread=n) for n in (1, 2)}
    wheel_ctrl = np.zeros(batched[1].model.nu)
    wheel_ctrl[batched[1].index.actuator_ids] = batched[1].dynamics.wheel_targets(commands[0])

    def reset_all() -> None:
        for backend in batched.values():
            backend.reset(np.arange(worlds), starts)
        for single in singles:
            single.reset(START)
        for batch in bare.values():
            batch.reset()
            batch.qpos[:] = batched[1].batch.qpos  # the settled start
            batch.ctrl[:] = wheel_ctrl

    cases: dict[str, Callable[[], None]] = {
        "BatchedMujocoBackend.step, 1 thread": lambda: batched[1].step(commands, CONTROL_DT_S),
        "BatchedMujocoBackend.step, 2 threads": lambda: batched[2].step(commands, CONTROL_DT_S),
        f"bare Batch.step(nstep={substeps}), 1 thread": lambda: bare[1].step(nstep=substeps),
        f"bare Batch.step(nstep={substeps}), 2 threads": lambda: bare[2].step(nstep=substeps),
        f"loop of {worlds} MujocoBackend.step": lambda: [
            single.step(commands[0], CONTROL_DT_S) for single in singles
        ],
        "BatchedMujocoBackend.poses_and_velocities": batched[1].poses_and_velocities,
    }
    samples: dict[str, list[float]] = {name: [] for name in cases}
    for _ in range(args.rounds):
        reset_all()
        for name, run in cases.items():
            start = time.perf_counter()
            for _ in range(args.steps):
                run()
            samples[name].append((time.perf_counter() - start) / args.steps)
    assert not any(backend.diverged.any() for backend in batched.values())

    seconds = {name: statistics.median(values) for name, values in samples.items()}
    rate = {name: worlds / s for name, s in seconds.items()}
    print(
        f"MuJoCo {mujoco.__version__}, {worlds} worlds x {len(vehicles)} vehicles, "
        f"{substeps} substeps per env-step, {os.cpu_count()} CPUs, "
        f"{args.rounds} rounds x {args.steps} steps, median:"
    )
    print(f"{'case':48s} {'env-steps/s':>12s} {'ms/call':>8s}")
    for name in cases:
        print(f"{name:48s} {rate[name]:12.0f} {seconds[name] * 1e3:8.2f}")
    names = list(cases)
    backend1, backend2, bare1, bare2, loop, read = names

    def ratio(label: str, top: str, bottom: str) -> None:
        print(
            f"  {label:44s} {rate[top] / rate[bottom]:5.2f}x  "
            f"({rate[top]:.0f} / {rate[bottom]:.0f} env-steps/s)"
        )

    print("ratios:")
    ratio("backend overhead, 1 thread (bare / backend)", bare1, backend1)
    ratio("backend overhead, 2 threads (bare / backend)", bare2, backend2)
    ratio("thread speed-up, backend (2 / 1)", backend2, backend1)
    ratio("thread speed-up, bare batch (2 / 1)", bare2, bare1)
    ratio("batched 1 thread vs single-backend loop", backend1, loop)
    ratio("batched 2 threads vs single-backend loop", backend2, loop)
    print(
        f"  read-out of all poses and velocities: {seconds[read] * 1e3:.2f} ms per call, "
        f"{seconds[read] / seconds[backend2] * 100:.0f} % of a 2-thread step"
    )


if __name__ == "__main__":
    main()
