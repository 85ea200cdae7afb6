"""Cost of the physics: µs per mj_step for the 4-vehicle scene (3 pursuers + target) on one core.

Prints, for the nominal PhysicsParams and a few variants, the median over rounds of µs per mj_step,
substeps per 0.1 s control step, contacts and constraint rows, and MuJoCo's own timer breakdown
(collision / constraint solver / rest) for the nominal model. Variants are measured interleaved in
the same run, because this machine is noisy.

    python benchmarks/bench_physics.py [--steps 4000] [--rounds 5]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import statistics
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import mujoco
import numpy as np

from siege_mj.config import PhysicsParams
from siege_mj.sim.backends import MujocoBackend
from siege_mj.sim.scene import vehicle_names

CONTROL_DT_S = 0.1
VARIANTS = {
    "nominal (elliptic, impratio 1, implicitfast, 5 ms)": PhysicsParams(),
    "pyramidal cone": dataclasses.replace(PhysicsParams(), cone="pyramidal"),
    "impratio 10": dataclasses.replace(PhysicsParams(), impratio=10.0),
    "timestep 10 ms (10 substeps)": dataclasses.replace(PhysicsParams(), timestep_s=0.01),
    "noslip 5 iterations": dataclasses.replace(PhysicsParams(), noslip_iterations=5),
}
START = np.array([[0.91, 1.0, 0.0], [-0.12, 0.52, 1.0], [0.0, 0.0, 2.0], [0.51, 0.48, 3.0]])


def make(params: PhysicsParams) -> MujocoBackend:
    backend = MujocoBackend(vehicle_names(3), params)
    backend.reset(START)
    # Drive in circles so the wheels roll and the contacts are the ones an episode sees.
    backend.data.ctrl[:] = 6.0
    backend.data.ctrl[backend.index.actuator_ids[:, 0]] = 4.0
    return backend


def time_steps(backend: MujocoBackend, steps: int) -> float:
    start = time.perf_counter()
    mujoco.mj_step(backend.model, backend.data, nstep=steps)
    return (time.perf_counter() - start) / steps * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=4000, help="mj_steps per timed round")
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args()
    backends = {name: make(params) for name, params in VARIANTS.items()}
    samples: dict[str, list[float]] = {name: [] for name in VARIANTS}
    for _ in range(args.rounds):
        for name, backend in backends.items():
            samples[name].append(time_steps(backend, args.steps))
    print(
        f"MuJoCo {mujoco.__version__}, 4 vehicles, {args.rounds} rounds x {args.steps} steps, median:"
    )
    print(
        f"{'variant':54s} {'us/step':>8s} {'substeps':>8s} {'us/control':>10s} {'ncon':>5s} {'nefc':>5s}"
    )
    for name, backend in backends.items():
        us = statistics.median(samples[name])
        substeps = round(CONTROL_DT_S / backend.model.opt.timestep)
        print(
            f"{name:54s} {us:8.1f} {substeps:8d} {us * substeps:10.0f} {backend.data.ncon:5d} {backend.data.nefc:5d}"
        )
    nominal = next(iter(backends.values()))
    mujoco.mj_resetData(nominal.model, nominal.data)
    nominal.reset(START)
    nominal.data.ctrl[:] = 6.0
    mujoco.mj_step(nominal.model, nominal.data, nstep=args.steps)
    timers = {
        t.name: nominal.data.timer[int(t)]
        for t in mujoco.mjtTimer.__members__.values()
        if t.name != "mjNTIMER"
    }

    def per_step(name: str) -> float:
        timer = timers[name]
        return timer.duration / max(timer.number, 1) * 1e6

    step_us = per_step("mjTIMER_STEP")
    print("\nnominal breakdown from MuJoCo's timers (us per step):")
    for label, key in [
        ("collision", "mjTIMER_POS_COLLISION"),
        ("constraint build", "mjTIMER_POS_MAKE"),
        ("constraint solve", "mjTIMER_CONSTRAINT"),
        ("kinematics+inertia", "mjTIMER_POS_KINEMATICS"),
    ]:
        print(f"  {label:20s} {per_step(key):6.1f}")
    print(f"  {'whole step':20s} {step_us:6.1f}")


if __name__ == "__main__":
    main()
