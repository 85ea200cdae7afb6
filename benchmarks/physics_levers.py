"""What each physics setting costs: the levers issue 29 names for the fast profile, measured.

Part 1: CPU µs per physics substep of the 4-vehicle scene (3 pursuers + target, their wheel
targets redrawn every 0.1 s within the command envelope, so the solver works as it does in an
episode, not in a steady state it has converged to) under the reference, the
fast profile, and the fast profile with one more setting changed: the solver tolerance, the wheel
contacts' condim, the friction cone, the solver, MuJoCo's constraint islands, the chassis-floor
collision pairs; beside each, how far its vehicles drift from the reference's under the same
wheel targets (the reference at half its timestep is the yardstick: a more accurate simulation
moves them too). Settings PhysicsParams has no field for are written into the compiled model.
Every variant runs the same substeps from the same state, interleaved over rounds, and the best
round is kept (this machine is shared: interference only slows a round down); the cost of a 0.1 s
control step is the substep cost times the substeps.

Part 2: where a MuJoCo ``make_vec`` step at 64 worlds spends its time under each profile
(cProfile): in MuJoCo's batch calls, or in the Python around them (task, vector env, backend
bookkeeping). The Python part does not shrink with the physics, so it bounds what any physics
setting can gain at 64 worlds.

    python benchmarks/physics_levers.py > results/physics/physics_levers.txt
"""

from __future__ import annotations

import argparse
import cProfile
import dataclasses
import pstats
import time
from collections.abc import Callable

import mujoco
import numpy as np

from siege_mj.config import PhysicsParams
from siege_mj.sim.backends import MujocoBackend
from siege_mj.sim.scene import CHASSIS_GEOM, WHEEL_CONTACT_GEOMS, vehicle_names

CONTROL_DT_S = 0.1
DEVIATION_S = 4.0
START = np.array([[0.91, 1.0, 0.0], [-0.12, 0.52, 1.0], [0.0, 0.0, 2.0], [0.51, 0.48, 3.0]])


def _wheel_condim(condim: int) -> Callable[[mujoco.MjModel], None]:
    def tweak(model: mujoco.MjModel) -> None:
        for g in range(model.ngeom):
            name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or ""
            if name.rsplit("/", 1)[-1] in WHEEL_CONTACT_GEOMS:
                model.geom_condim[g] = condim

    return tweak


def _no_chassis_floor(model: mujoco.MjModel) -> None:
    # the chassis keep colliding with each other (contype 2 & conaffinity 2), not with the floor
    for g in range(model.ngeom):
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or ""
        if name.rsplit("/", 1)[-1] == CHASSIS_GEOM:
            model.geom_conaffinity[g] = 2


def _option(**values: object) -> Callable[[mujoco.MjModel], None]:
    def tweak(model: mujoco.MjModel) -> None:
        for key, value in values.items():
            setattr(model.opt, key, value)

    return tweak


def _disable(bit: mujoco.mjtDisableBit) -> Callable[[mujoco.MjModel], None]:
    def tweak(model: mujoco.MjModel) -> None:
        model.opt.disableflags |= int(bit)

    return tweak


FAST = PhysicsParams(profile="fast")
# (label, physics, tweak of the compiled model)
VARIANTS: tuple[tuple[str, PhysicsParams, Callable[[mujoco.MjModel], None] | None], ...] = (
    ("reference", PhysicsParams(), None),
    ("reference at half its timestep (2.5 ms)", PhysicsParams(timestep_s=0.0025), None),
    ("reference, solver tolerance 1e-5", dataclasses.replace(PhysicsParams(), solver_tolerance=1e-5), None),
    ("0.01 s, sensors off (the first fast profile)", PhysicsParams(timestep_s=0.01, sensors=False), None),
    ("0.01 s, sensors off, solver tolerance 1e-5 (rolling friction kept)", PhysicsParams(timestep_s=0.01, sensors=False, solver_tolerance=1e-5), None),
    ("fast (the profile: also wheel condim 4, no rolling friction)", FAST, None),
    ("fast, solver tolerance 1e-4", dataclasses.replace(FAST, profile="reference", solver_tolerance=1e-4), None),
    ("fast, wheel condim 3 (no torsional or rolling friction)", FAST, _wheel_condim(3)),
    ("fast, pyramidal cone", dataclasses.replace(FAST, cone="pyramidal"), None),
    ("fast, CG solver", FAST, _option(solver=int(mujoco.mjtSolver.mjSOL_CG))),
    ("fast, Newton at most 4 iterations, 10 line-search", FAST, _option(iterations=4, ls_iterations=10)),
    ("fast, constraint islands off", FAST, _disable(mujoco.mjtDisableBit.mjDSBL_ISLAND)),
    ("fast, no chassis-floor collision pairs", FAST, _no_chassis_floor),
)  # fmt: skip


def make(physics: PhysicsParams, tweak: Callable[[mujoco.MjModel], None] | None) -> MujocoBackend:
    backend = MujocoBackend(vehicle_names(3), physics)
    if tweak is not None:
        tweak(backend.model)
    backend.reset(START)
    return backend


def wheel_targets(steps: int, nu: int) -> np.ndarray:
    """(steps, nu) wheel speed targets, redrawn every 0.1 s: up to the envelope's 0.5 m/s rim
    speed, the same sequence for every variant."""
    limit = 0.5 / 0.03025  # rad/s: 0.5 m/s on the 60.5 mm wheel
    draws = np.random.default_rng(0).uniform(-limit, limit, (steps, nu))
    return draws


def deviation_mm(backends: list[tuple[str, MujocoBackend]], seconds: float) -> list[float]:
    """Each variant's largest distance (mm) of a vehicle from where it is in the reference, read
    every 0.1 s while the same wheel targets as in the timing are held for ``seconds``."""
    targets = wheel_targets(round(seconds / CONTROL_DT_S), backends[0][1].model.nu)
    tracks = []
    for _, backend in backends:
        backend.reset(START)
        model, data = backend.model, backend.data
        hold = round(CONTROL_DT_S / model.opt.timestep)
        track = []
        for target in targets:
            data.ctrl[:] = target
            mujoco.mj_step(model, data, nstep=hold)
            track.append(backend.poses()[:, :2].copy())
        tracks.append(np.array(track))
    return [float(np.max(np.linalg.norm(t - tracks[0], axis=-1)) * 1e3) for t in tracks]


def substep_table(steps: int, rounds: int) -> None:
    backends = [(label, make(physics, tweak)) for label, physics, tweak in VARIANTS]
    starts = []
    for _, backend in backends:
        snapshot = mujoco.MjData(backend.model)
        mujoco.mj_copyData(snapshot, backend.model, backend.data)
        starts.append(snapshot)
    # one draw per 0.1 s of the variant's own clock: 20 or 10 substeps hold one target
    targets = wheel_targets(steps, backends[0][1].model.nu)
    best = [np.inf] * len(backends)
    iterations = [0.0] * len(backends)
    rows = [0] * len(backends)
    for _ in range(rounds):
        for k, (_, backend) in enumerate(backends):
            model, data = backend.model, backend.data
            mujoco.mj_copyData(data, model, starts[k])
            hold = round(CONTROL_DT_S / model.opt.timestep)
            count = 0
            start = time.process_time()
            for i in range(steps):
                if i % hold == 0:
                    data.ctrl[:] = targets[i // hold]
                mujoco.mj_step(model, data)
                count += int(data.solver_niter[0])
            best[k] = min(best[k], (time.process_time() - start) / steps)
            iterations[k], rows[k] = count / steps, data.nefc
    reference_step = best[0] * round(CONTROL_DT_S / backends[0][1].model.opt.timestep)
    deviations = deviation_mm(backends, DEVIATION_S)
    print(f"## CPU µs per physics substep, 4 vehicles, best of {rounds} rounds of {steps}")
    print(
        "| setting | µs per substep | substeps per 0.1 s | control step vs reference | "
        "solver iterations per substep | constraint rows (last substep) | largest deviation from the "
        f"reference in {DEVIATION_S:g} s (mm) |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|")
    for k, (label, backend) in enumerate(backends):
        substeps = round(CONTROL_DT_S / backend.model.opt.timestep)
        speedup = reference_step / (best[k] * substeps)
        print(
            f"| {label} | {best[k] * 1e6:.1f} | {substeps} | {speedup:.2f}x | "
            f"{iterations[k]:.2f} | {rows[k]} | {deviations[k]:.2f} |"
        )


def python_share(worlds: int, steps: int) -> None:
    import gymnasium as gym

    import siege_mj  # noqa: F401  (registers the ids)

    print(f"\n## MuJoCo make_vec at {worlds} worlds, random actions, {steps} steps under cProfile")
    print("| profile | s per step | in MuJoCo's batch calls | the Python around them |")
    print("|---|---:|---:|---:|")
    for name, physics in (("reference", PhysicsParams()), ("fast", FAST)):
        envs = gym.make_vec(
            "siege_mj/Siege-v1", num_envs=worlds, vectorization_mode="vector_entry_point",
            physics=physics,
        )  # fmt: skip
        envs.reset(seed=0)
        actions = np.random.default_rng(0).uniform(-1, 1, envs.action_space.shape)
        actions = actions.astype(np.float32)
        for _ in range(10):
            envs.step(actions)
        profile = cProfile.Profile()
        profile.enable()
        for _ in range(steps):
            envs.step(actions)
        profile.disable()
        stats = pstats.Stats(profile).stats  # type: ignore[attr-defined]
        whole = sum(own for (_, _, own, _, _) in stats.values())
        batch = sum(
            own
            for (filename, _, function), (_, _, own, _, _) in stats.items()
            if "mujoco._batch" in function or "_batch" in filename
        )
        print(f"| {name} | {whole / steps:.4f} | {batch / whole:.0%} | {1 - batch / whole:.0%} |")
        envs.close()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=600, help="substeps per timed round (600)")
    parser.add_argument("--rounds", type=int, default=15, help="rounds per variant (15)")
    parser.add_argument("--worlds", type=int, default=64, help="worlds of part 2 (64)")
    parser.add_argument("--vector-steps", type=int, default=60, help="profiled steps (60)")
    args = parser.parse_args(argv)
    substep_table(args.steps, args.rounds)
    python_share(args.worlds, args.vector_steps)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
