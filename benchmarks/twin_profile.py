"""Where a vector step of the kinematic twin spends its time, by component (issue 29's profile).

``gymnasium.make_vec("siege_mj/SiegeKinematic-v0", num_envs=N)`` with fixed random actions (as
benchmarks/peers.py steps it, autoresets included): first the unprofiled rate, then cProfile's
own time of every function, summed by the component its file belongs to. cProfile slows Python
calls more than compiled ones, so the shares are a guide; the rate line is the measurement.

Run it on the code it should profile (``PYTHONPATH`` at another checkout profiles that one):

    python benchmarks/twin_profile.py --worlds 1024 --label after

Then, in the same run, the floor the issue's required ratio (the vector env at 1024 worlds >= 100x
the single env) meets: the single env's time per step, and the time per world-step of the task's
numerical kernels alone (the evader, eq. (1) with its command clip, the rules, the reward and the
observation, as ``SiegeWorlds.step`` calls them, on the same state over and over, with no reset,
infos or Python around them). A vector step can be no cheaper per world than its kernels on one
core.
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import subprocess
import time
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path
from typing import Any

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


def best_time(call: Callable[[], object], repeats: int, rounds: int) -> float:
    """Seconds per call of ``call``, the best of ``rounds`` windows of ``repeats`` calls."""
    best = np.inf
    for _ in range(rounds):
        start = time.perf_counter()
        for _ in range(repeats):
            call()
        best = min(best, (time.perf_counter() - start) / repeats)
    return float(best)


def kernels_alone(envs: Any) -> Callable[[], None]:
    """One call of the kernels ``SiegeWorlds.step`` runs for every world, on copies of the
    episode state (the poses are put back before each call, so no episode ends)."""
    from siege_mj.task import rules

    worlds = envs.unwrapped.worlds
    backend, judgement, poses = worlds.backend, worlds.judgement, worlds.poses
    live = np.ones(worlds.n_worlds, dtype=bool)
    state = [a.copy() for a in (worlds.steps, worlds.streak, worlds.path_length_m)]
    times = [worlds.formation_time_s.copy(), worlds.capture_time_s.copy()]
    flags = [judgement.outcome.copy(), judgement.events.copy(), judgement.involved.copy()]
    terminal, reward_state = judgement.terminal.copy(), worlds.reward_state.copy()
    target_commands, evading = worlds.target_commands.copy(), worlds.target_evading.copy()
    before, start = poses[:, :-1].copy(), backend.poses()
    commands = worlds._commands.copy()

    def call() -> None:
        worlds.evader.kernel(
            worlds.evader_params, poses[:, -1], poses[:, :-1], worlds.endpoints, live,
            target_commands, evading,
        )  # fmt: skip
        backend.reset(worlds._all_ids, start)
        backend.step(commands, worlds.config.control_dt_s)
        rules.judge(
            worlds.params, poses[:, -1], poses[:, :-1], before, worlds.endpoints, worlds.time_s,
            live, *state, *times, judgement.geometry, *flags, terminal,
        )  # fmt: skip
        worlds.reward.step(
            worlds.reward_params, judgement.geometry, flags[1], flags[2], terminal, live,
            reward_state, judgement.reward, judgement.terms, judgement.weights,
            judgement.individual, judgement.cooperative,
        )  # fmt: skip
        worlds._observe(worlds._all_ids)

    return call


def floor_table(envs: Any, actions: np.ndarray, n_worlds: int, rounds: int) -> None:
    """Print the single env's time per step, the 100x budget per world-step it sets, and the
    kernels' own time per world-step at ``n_worlds`` worlds, all measured in this run."""
    import gymnasium as gym

    single = gym.make("siege_mj/SiegeKinematic-v0")
    single.reset(seed=0)
    action = np.random.default_rng(0).uniform(-1, 1, single.action_space.shape)

    def single_step() -> None:
        _, _, terminated, truncated, _ = single.step(action)
        if terminated or truncated:
            single.reset()

    kernel_call = kernels_alone(envs)
    backend = envs.unwrapped.worlds.backend
    commands = envs.unwrapped.worlds._commands.copy()
    start = backend.poses()
    every = envs.unwrapped.worlds._all_ids

    def eq1() -> None:
        backend.reset(every, start)
        backend.step(commands, 0.1)

    # interleaved: each round times every item once, and each item keeps its best round, so a
    # burst of load on this shared machine slows one round of all of them, not one item
    items = {
        "vector step": (lambda: envs.step(actions), 20, n_worlds),
        "step": (single_step, 2000, 1),
        "reset": (single.reset, 200, 1),
        "kernels": (kernel_call, 50, n_worlds),
        "eq1": (eq1, 50, n_worlds),
        "backend reset": (lambda: backend.reset(every, start), 50, n_worlds),
    }
    best = dict.fromkeys(items, np.inf)
    for _ in range(rounds):
        for name, (call, repeats, per) in items.items():
            best[name] = min(best[name], best_time(call, repeats, 1) / per)
    step_s, reset_s = best["step"], best["reset"]
    kernels_s, eq1_s, reset_only_s = best["kernels"], best["eq1"], best["backend reset"]
    print(f"\n## the floor, best of {rounds} windows each")
    print("| what | us |")
    print("|---|---:|")
    print(f"| single env: one step (random actions, its resets included) | {step_s * 1e6:.1f} |")
    print(f"| single env: one reset | {reset_s * 1e6:.1f} |")
    print(f"| 100x the single env: the budget of one world-step | {step_s * 1e4:.3f} |")
    print(
        f"| {n_worlds} worlds: a whole vector step, per world-step | "
        f"{best['vector step'] * 1e6:.3f} |"
    )
    print(
        f"| {n_worlds} worlds: the kernels alone, per world-step | "
        f"{(kernels_s - reset_only_s) * 1e6:.3f} |"
    )
    print(
        f"| {n_worlds} worlds: of which eq. (1) with its clip (numpy), per world-step | "
        f"{(eq1_s - reset_only_s) * 1e6:.3f} |"
    )
    print(
        f"kernels alone / budget: {(kernels_s - reset_only_s) / (step_s / 100):.2f} "
        "(above 1: no vector step on one core reaches 100x); vector step / budget: "
        f"{best['vector step'] / (step_s / 100):.2f}"
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--worlds", type=int, default=1024, help="worlds (1024)")
    parser.add_argument("--steps", type=int, default=300, help="profiled steps (300)")
    parser.add_argument("--seconds", type=float, default=3.0, help="unprofiled window (3 s)")
    parser.add_argument("--label", default="", help="a name for this profile in the output")
    parser.add_argument(
        "--no-floor", dest="floor", action="store_false", help="skip the floor table"
    )
    parser.add_argument("--rounds", type=int, default=5, help="windows of the floor table (5)")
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
    if args.floor:
        floor_table(envs, actions, args.worlds, args.rounds)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
