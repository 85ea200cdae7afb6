"""The fast physics profile against the reference, in one run: the physics checks, the episode
outcomes of every shipped policy, and env-steps/s of MuJoCo ``make_vec`` at 64 worlds.

``[physics] profile = "fast"`` (siege_mj/config.py, PHYSICS_PROFILES) takes 10 substeps per control
step instead of 20, skips the sensors, stops the constraint solver at a 1e-5 relative cost
improvement instead of 1e-8 and models no rolling friction (wheel contacts of condim 4: sliding and
torsional friction). Faithful means, against the reference profile:

- the physics checks (benchmarks/physics_checks.py) within the tolerances printed beside them. The
  head-on push is judged by what it shows (the slower vehicle is pushed back past its start, the
  chassis interpenetrate by less than a tenth of their width: they push, they do not pass through),
  not by where the pushed vehicle ends: that figure is not converged in the reference itself, which
  this script shows by running the checks again at half the reference timestep;
- >= 98 % identical outcomes per policy over the same 200 episodes (seeds 0-199, MuJoCo, n = 3).

Beside the outcomes it prints how close the solo Traditional controller's episodes come to the
collision distance, the end most of its changed outcomes turn on: an episode whose closest approach
lies within a few millimetres of it changes outcome when the trajectory moves by that much.

cd benchmarks && python -u fast_profile.py --jobs 4 > ../results/physics/fast_profile.txt
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from siege_mj.config import PhysicsParams, TaskConfig, VehicleSpec

POLICIES = ("traditional", "traditional_team", "attn_sac", "sac", "td3", "team_ppo", "team_bc")
REQUIRED_SAME_OUTCOMES = 0.98
REQUIRED_SPEEDUP = 2.0
MAX_INTERPENETRATION_MM = 100.0 * VehicleSpec().chassis_width_m  # a tenth of the width, in mm

# (figure, what is compared, tolerance): "diff" = |fast - reference| <= tolerance
TOLERANCES: tuple[tuple[str, str, float], ...] = (
    ("straight_speed_mps", "diff", 0.0015),  # 0.5 % of the 0.3 m/s command
    ("spin_rate_radps", "diff", 0.005),  # 0.5 % of the 1 rad/s command
    ("arc_radius_m", "diff", 0.005),  # 1 % of the 0.5 m radius
    ("slip_excess_mps", "diff", 0.05),  # 10 % of the 0.5 m/s step
    ("slip_steady_mps", "diff", 0.0025),  # 0.5 % of 0.5 m/s
)


def physics_table(reference: PhysicsParams, fast: PhysicsParams) -> bool:
    """Print the checks under both profiles (and the reference at half its timestep); True if
    every figure is within its tolerance."""
    from physics_checks import measure  # benchmarks/ is the script's folder

    finer = dataclasses.replace(reference, timestep_s=reference.timestep_s / 2)
    ref, fst, fine = measure(reference), measure(fast), measure(finer)
    print("## Physics checks (benchmarks/physics_checks.py), reference vs fast")
    print(
        f"| figure | reference ({reference.timestep_s:g} s) | fast ({fast.timestep_s:g} s) | "
        f"reference at {finer.timestep_s:g} s | tolerance | within |"
    )
    print("|---|---:|---:|---:|---|---|")
    ok = True
    for name, _, tolerance in TOLERANCES:
        within = abs(fst[name] - ref[name]) <= tolerance
        ok &= within
        print(
            f"| {name} | {ref[name]:.4f} | {fst[name]:.4f} | {fine[name]:.4f} | "
            f"|fast - reference| <= {tolerance:g} | {'yes' if within else 'NO'} |"
        )
    push_ok = (
        fst["push_slower_end_x_m"] > 0.40
        and fst["push_interpenetration_mm"] < MAX_INTERPENETRATION_MM
    )
    ok &= push_ok
    for name in ("push_interpenetration_mm", "push_slower_end_x_m"):
        print(
            f"| {name} | {ref[name]:.2f} | {fst[name]:.2f} | {fine[name]:.2f} | pushed back past "
            f"0.40 m, under {MAX_INTERPENETRATION_MM:.1f} mm | {'yes' if push_ok else 'NO'} |"
        )
    crowd_ok = fst["crowd_finite"] and fst["crowd_warnings"] == 0
    ok &= crowd_ok
    print(
        f"| crowd: warnings, finite | {ref['crowd_warnings']}, {ref['crowd_finite']} | "
        f"{fst['crowd_warnings']}, {fst['crowd_finite']} | {fine['crowd_warnings']}, "
        f"{fine['crowd_finite']} | 0, True | {'yes' if crowd_ok else 'NO'} |"
    )
    return ok


def _outcomes(policy: str, task: TaskConfig, episodes: int) -> list[str]:
    """The outcome of each of episodes 0..episodes-1 of ``policy`` on MuJoCo."""
    from siege_mj.evaluation.runner import evaluate

    run = evaluate(policy, task, "mujoco", range(episodes), progress=False, policy_name=policy)
    return [episode["outcome"] for episode in run.per_episode]


def run_all(calls: list[tuple[Callable[..., Any], tuple[Any, ...]]], jobs: int) -> list[Any]:
    """``fn(*args)`` of each call, in order: here, or in ``jobs`` worker processes. A worker's
    batched simulation runs on one thread (SIEGE_MJ_THREADS): its results do not depend on it,
    and the workers share the cores."""
    if jobs <= 1:
        return [fn(*args) for fn, args in calls]
    import multiprocessing
    import os
    from concurrent.futures import ProcessPoolExecutor

    os.environ["SIEGE_MJ_THREADS"] = "1"  # inherited by the workers
    context = multiprocessing.get_context("spawn")
    try:
        with ProcessPoolExecutor(jobs, mp_context=context) as pool:
            futures = [pool.submit(fn, *args) for fn, args in calls]
            return [future.result() for future in futures]
    finally:
        del os.environ["SIEGE_MJ_THREADS"]


def outcomes_table(task: TaskConfig, fast: PhysicsParams, episodes: int, jobs: int = 1) -> bool:
    """Print per policy the share of outcomes the fast profile keeps over ``episodes`` seeds, and,
    as the yardstick of how much any change of timestep moves them, the share the reference keeps
    at half its timestep; True if every policy keeps at least REQUIRED_SAME_OUTCOMES under fast."""
    finer = dataclasses.replace(task.physics, timestep_s=task.physics.timestep_s / 2)
    tasks = [
        task,
        dataclasses.replace(task, physics=fast),
        dataclasses.replace(task, physics=finer),
    ]
    print(f"\n## Episode outcomes, seeds 0-{episodes - 1}, MuJoCo, n = {task.n_pursuers}")
    print(
        "| policy | success: reference / fast / reference at half its timestep | identical "
        "outcomes, fast vs reference | >= 98 % | identical, half timestep vs reference |"
    )
    print("|---|---|---:|---|---:|")
    ok = True
    outcomes = run_all([(_outcomes, (name, t, episodes)) for name in POLICIES for t in tasks], jobs)
    for k, name in enumerate(POLICIES):
        runs = outcomes[k * len(tasks) : (k + 1) * len(tasks)]
        same, same_finer = (
            np.mean([a == b for a, b in zip(runs[0], run, strict=True)]) for run in runs[1:]
        )
        success = " / ".join(f"{np.mean([o == 'captured' for o in run]):.1%}" for run in runs)
        ok &= bool(same >= REQUIRED_SAME_OUTCOMES)
        verdict = "yes" if same >= REQUIRED_SAME_OUTCOMES else "NO"
        print(f"| {name} | {success} | {same:.1%} | {verdict} | {same_finer:.1%} |")
    return ok


def closest_approaches(policy: str, task: TaskConfig, episodes: int) -> list[tuple[str, float]]:
    """(outcome, closest approach in m) of episodes 0..episodes-1 on one task: the least distance,
    over the episode's control steps, between a pursuer and the target or two pursuers (what the
    collision end compares with collision_distance_m)."""
    from siege_mj.evaluation.runner import policy_commands, resolve_policy
    from siege_mj.task.task import SiegeTask

    env, controller = SiegeTask(task, "mujoco"), resolve_policy(policy, task)
    out = []
    for seed in range(episodes):
        controller.reset()
        observation, _ = env.reset(seed)
        closest = np.inf
        while True:
            result = env.step(policy_commands(env, controller, observation))
            observation, judgement = result.observation, env.worlds.judgement
            closest = min(closest, judgement.distances[0].min(), judgement.pair_distances[0].min())
            if result.terminated or result.truncated:
                break
        out.append((result.info["episode"]["outcome"], float(closest)))
    return out


def margins_table(task: TaskConfig, fast: PhysicsParams, episodes: int, jobs: int = 1) -> None:
    """Print how many of the reference's Traditional episodes come within a few millimetres of
    the collision distance, and each episode the fast profile or half the reference timestep
    ends otherwise, with its closest approach under each."""
    finer = dataclasses.replace(task.physics, timestep_s=task.physics.timestep_s / 2)
    physics = {"reference": task.physics, "fast": fast, "half": finer}
    calls = [
        (closest_approaches, ("traditional", dataclasses.replace(task, physics=p), episodes))
        for p in physics.values()
    ]
    runs = dict(zip(physics, run_all(calls, jobs), strict=True))
    limit = task.collision_distance_m
    margins = np.array([closest - limit for _, closest in runs["reference"]]) * 1e3
    print(
        f"\n## traditional: closest approach minus collision_distance_m ({limit:g} m), "
        f"seeds 0-{episodes - 1}"
    )
    print("| within (mm) | reference episodes |")
    print("|---:|---:|")
    for mm in (0.5, 1, 2, 5, 10):
        print(f"| {mm:g} | {int((np.abs(margins) < mm).sum())} |")
    print("\n| seed | reference: outcome, margin mm | fast | reference at half its timestep |")
    print("|---:|---|---|---|")
    for seed, (ref, fst, half) in enumerate(zip(*runs.values(), strict=True)):
        if ref[0] != fst[0] or ref[0] != half[0]:
            cells = [f"{o}, {(c - limit) * 1e3:+.1f}" for o, c in (ref, fst, half)]
            print(f"| {seed} | " + " | ".join(cells) + " |")


def rate(step: Callable[[], None], worlds: int, seconds: float) -> float:
    start, steps = time.perf_counter(), 0
    while time.perf_counter() - start < seconds:
        step()
        steps += 1
    return steps * worlds / (time.perf_counter() - start)


def speed_table(
    physics: dict[str, PhysicsParams], worlds: int, rounds: int, seconds: float
) -> bool:
    """env-steps/s of ``make_vec`` MuJoCo at ``worlds`` for each profile, rounds alternated and
    the best kept (this machine is shared: interference only slows a window down)."""
    import gymnasium as gym

    import siege_mj  # noqa: F401  (registers the ids)

    steppers: dict[str, Any] = {}
    for name, params in physics.items():
        envs = gym.make_vec(
            "siege_mj/Siege-v1", num_envs=worlds, vectorization_mode="vector_entry_point",
            physics=params,
        )  # fmt: skip
        envs.reset(seed=0)
        actions = np.random.default_rng(0).uniform(-1, 1, envs.action_space.shape)
        steppers[name] = (envs, actions.astype(np.float32))
    best = dict.fromkeys(physics, 0.0)
    for _ in range(rounds):
        for name, (envs, actions) in steppers.items():
            best[name] = max(best[name], rate(lambda e=envs, a=actions: e.step(a), worlds, seconds))
    print(
        f"\n## MuJoCo make_vec at {worlds} worlds, random actions, best of {rounds} x {seconds:g} s"
    )
    print("| profile | env-steps/s |")
    print("|---|---:|")
    for name, value in best.items():
        print(f"| {name} | {value:,.0f} |")
    ratio = best["fast"] / best["reference"]
    print(f"fast / reference: {ratio:.2f}x (required >= {REQUIRED_SPEEDUP:g}x)")
    return ratio >= REQUIRED_SPEEDUP


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=200, help="episodes per policy (200)")
    parser.add_argument("--worlds", type=int, default=64, help="worlds of the speed rows (64)")
    parser.add_argument("--rounds", type=int, default=3, help="speed windows per profile (3)")
    parser.add_argument("--seconds", type=float, default=3.0, help="length of a window (3 s)")
    parser.add_argument(
        "--jobs", type=int, default=1, help="worker processes for the episodes (1: none)"
    )
    args = parser.parse_args(argv)
    reference, fast = PhysicsParams(), PhysicsParams(profile="fast")
    for name, params in (("fast profile", fast), ("reference", reference)):
        print(
            f"{name}: {params.timestep_s:g} s timestep, solver tolerance "
            f"{params.solver_tolerance:g}, sensors {'on' if params.sensors else 'off'}, wheel "
            f"condim {params.wheel_condim} (rolling friction {params.wheel_rolling_friction:g} m)"
        )
    print()
    task = TaskConfig()
    verdicts = {
        "physics checks": physics_table(reference, fast),
        "outcomes": outcomes_table(task, fast, args.episodes, args.jobs),
    }
    margins_table(task, fast, args.episodes, args.jobs)
    verdicts["speed"] = speed_table(
        {"reference": reference, "fast": fast}, args.worlds, args.rounds, args.seconds
    )
    print("\n" + ", ".join(f"{k}: {'met' if v else 'NOT met'}" for k, v in verdicts.items()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
