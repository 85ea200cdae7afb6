"""Cost of one MuJoCo ``env.step`` against the bare physics substeps it runs.

Each round times N env steps (random or fixed actions; episode resets are not timed), recording the
wheel controls the env applied and a snapshot of the physics state after each reset. It then replays
the same controls from the same snapshots with bare ``mujoco.mj_step(model, data, nstep=substeps)``
on the same model, so the bare run integrates exactly the same trajectory (same contacts, same
solver work; the script checks the final states agree). Rounds interleave env and bare timing, and
the medians are reported because the machine is noisy. Target: env / bare <= 1.10.

If the ratio is above the target (or with --profile), the per-step Python overhead is broken down:
cProfile for the call structure, then thin perf_counter wrappers around each piece of
``SiegeTask.step`` timed inside real steps (cold caches after the physics included, without the
profiler's several-fold inflation of small Python functions) for its cost in µs per control step.

    python benchmarks/bench_env.py [--steps 500] [--rounds 7] [--actions random|fixed] [--profile]
"""

from __future__ import annotations

import argparse
import collections
import cProfile
import functools
import io
import pstats
import statistics
import time
import types
from collections.abc import Callable

import mujoco
import numpy as np

from siege_mj.envs.gym_env import SiegeEnv

TARGET_RATIO = 1.10


def make_actions(kind: str, steps: int, n: int, seed: int) -> np.ndarray:
    if kind == "fixed":
        return np.tile(np.array([0.2, 0.3] * n, dtype=np.float32), (steps, 1))
    return np.random.default_rng(seed).uniform(-1, 1, (steps, 2 * n)).astype(np.float32)


def env_round(env: SiegeEnv, actions: np.ndarray, episode_seed: int):
    """Time env.step over ``actions``.

    Returns (seconds, applied controls per step, {step: snapshot after a reset}, final qpos).
    """
    model = env.unwrapped.model
    env.reset(seed=episode_seed)
    resets = {0: _snapshot(model, env.unwrapped.data)}
    controls = np.empty((len(actions), model.nu))
    elapsed = 0.0
    clock = time.perf_counter
    for k, action in enumerate(actions):
        start = clock()
        _, _, terminated, truncated, _ = env.step(action)
        elapsed += clock() - start
        controls[k] = env.unwrapped.data.ctrl
        if (terminated or truncated) and k + 1 < len(actions):
            episode_seed += 1
            env.reset(seed=episode_seed)
            resets[k + 1] = _snapshot(model, env.unwrapped.data)
    return elapsed, controls, resets, env.unwrapped.data.qpos.copy()


def bare_round(
    model: mujoco.MjModel, data: mujoco.MjData, controls: np.ndarray, resets, substeps: int
):
    """Time bare mj_step(nstep=substeps) replaying ``controls`` from the env round's snapshots."""
    elapsed = 0.0
    clock = time.perf_counter
    step = mujoco.mj_step
    for k, ctrl in enumerate(controls):
        if k in resets:
            mujoco.mj_copyData(data, model, resets[k])
        data.ctrl[:] = ctrl
        start = clock()
        step(model, data, nstep=substeps)
        elapsed += clock() - start
    return elapsed, data.qpos.copy()


def _snapshot(model: mujoco.MjModel, data: mujoco.MjData) -> mujoco.MjData:
    copy = mujoco.MjData(model)
    mujoco.mj_copyData(copy, model, data)
    return copy


# -- profiling -------------------------------------------------------------------------------


def profile_steps(env: SiegeEnv, actions: np.ndarray, top: int) -> str:
    env.reset(seed=0)
    profiler = cProfile.Profile()
    seed = 0
    profiler.enable()
    for action in actions:
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            profiler.disable()
            seed += 1
            env.reset(seed=seed)
            profiler.enable()
    profiler.disable()
    stats = pstats.Stats(profiler)
    out = io.StringIO()
    stats.stream = out
    stats.sort_stats("tottime").print_stats(top)
    return out.getvalue()


class Timers:
    """Inclusive wall time and call count per label, collected by thin perf_counter wrappers."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = collections.defaultdict(float)
        self.calls: dict[str, int] = collections.defaultdict(int)
        self._undo: list[Callable[[], None]] = []

    def wrap(self, label: str, fn: Callable) -> Callable:
        clock, seconds, calls = time.perf_counter, self.seconds, self.calls

        @functools.wraps(fn)
        def timed(*args, **kwargs):
            start = clock()
            try:
                return fn(*args, **kwargs)
            finally:
                seconds[label] += clock() - start
                calls[label] += 1

        return timed

    def patch(self, owner: object, name: str, label: str) -> None:
        """Replace ``owner.name`` (module function, class or instance method) by a timed one."""
        original = getattr(owner, name)
        instance = not isinstance(owner, type | types.ModuleType)
        setattr(owner, name, self.wrap(label, original))
        if instance:
            self._undo.append(lambda: delattr(owner, name))
        else:
            self._undo.append(lambda: setattr(owner, name, original))

    def replace(self, owner: object, name: str, value: object) -> None:
        original = getattr(owner, name)
        setattr(owner, name, value)
        self._undo.append(lambda: setattr(owner, name, original))

    def restore(self) -> None:
        while self._undo:
            self._undo.pop()()


# (label, depth) of the in-situ breakdown; depth 1 = called by SiegeTask.step (or env.step).
BREAKDOWN = [
    ("env.step", 0),
    ("action_to_commands", 1),
    ("SiegeTask.step", 1),
    ("Evader.command", 2),
    ("MujocoBackend.step", 2),
    ("mujoco.mj_step", 3),
    ("MujocoBackend._raise_on_warning", 3),
    ("SiegeTask._read_state", 2),
    ("capture.geometry", 2),
    ("SiegeTask._geometry_info", 2),
    ("reward.reward_terms", 2),
    ("SiegeTask._observe", 2),
]


def instrumented_breakdown(
    env: SiegeEnv, actions: np.ndarray
) -> list[tuple[str, int, float, float]]:
    """(label, depth, calls/step, µs/step) measured inside real env steps (resets excluded)."""
    from siege_mj.envs import gym_env as env_module
    from siege_mj.task import capture as capture_module
    from siege_mj.task import evader as evader_module
    from siege_mj.task import task as task_module

    task = env.unwrapped.task
    backend = task.backend
    timers = Timers()
    patches = [
        (env_module, "action_to_commands", "action_to_commands"),
        (task, "step", "SiegeTask.step"),
        (task, "_read_state", "SiegeTask._read_state"),
        (evader_module.Evader, "command", "Evader.command"),
        (backend, "step", "MujocoBackend.step"),
        (mujoco, "mj_step", "mujoco.mj_step"),
        (backend, "_raise_on_warning", "MujocoBackend._raise_on_warning"),
        (task_module, "reward_terms", "reward.reward_terms"),
        (task, "_geometry_info", "SiegeTask._geometry_info"),
        (task, "_observe", "SiegeTask._observe"),
    ]
    for owner, name, label in patches:
        timers.patch(owner, name, label)
    # task.py calls capture.geometry through its module reference: time it through a proxy.
    proxy = types.SimpleNamespace(**vars(capture_module))
    proxy.geometry = timers.wrap("capture.geometry", capture_module.geometry)
    timers.replace(task_module, "capture", proxy)
    clock = time.perf_counter
    try:
        env.reset(seed=0)
        timers.seconds.clear()
        timers.calls.clear()
        seed = 0
        for action in actions:
            start = clock()
            _, _, terminated, truncated, _ = env.step(action)
            timers.seconds["env.step"] += clock() - start
            timers.calls["env.step"] += 1
            if terminated or truncated:
                saved = dict(timers.seconds), dict(timers.calls)
                seed += 1
                env.reset(seed=seed)
                timers.seconds.clear(), timers.calls.clear()
                timers.seconds.update(saved[0]), timers.calls.update(saved[1])
    finally:
        timers.restore()
    n = len(actions)
    return [
        (label, depth, timers.calls[label] / n, timers.seconds[label] / n * 1e6)
        for label, depth in BREAKDOWN
    ]


def print_breakdown(rows: list[tuple[str, int, float, float]]) -> None:
    us = {label: value for label, _, _, value in rows}
    print(
        f"  {'piece (inclusive; indented = called by the line above)':60s} "
        f"{'calls':>6s} {'µs/step':>8s}"
    )
    for label, depth, calls, value in rows:
        print(f"  {'  ' * depth + label:60s} {calls:6.2f} {value:8.1f}")
    step_children = sum(
        us[k]
        for k in (
            "Evader.command",
            "MujocoBackend.step",
            "SiegeTask._read_state",
            "capture.geometry",
            "SiegeTask._geometry_info",
            "reward.reward_terms",
            "SiegeTask._observe",
        )
    )
    backend_own = (
        us["MujocoBackend.step"] - us["mujoco.mj_step"] - us["MujocoBackend._raise_on_warning"]
    )
    print(
        f"  {'SiegeTask.step own lines (terminations, path length, info, StepResult)':60s}"
        f" {'':6s} {us['SiegeTask.step'] - step_children:8.1f}"
    )
    label = "MujocoBackend.step minus physics and warning check"
    print(f"  {label:60s} {'':6s} {backend_own:8.1f}")
    overhead = us["env.step"] - us["mujoco.mj_step"]
    print(
        f"  {'total Python overhead under instrumentation (env.step - mj_step)':60s} "
        f"{'':6s} {overhead:8.1f}"
    )


# -- main ------------------------------------------------------------------------------------


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--steps", type=int, default=500, help="control steps per round (default: 500)"
    )
    parser.add_argument("--rounds", type=int, default=7, help="timed rounds (default: 7)")
    parser.add_argument("--actions", choices=("random", "fixed"), default="random")
    parser.add_argument("--pursuers", type=int, default=3)
    parser.add_argument(
        "--profile", action="store_true", help="profile even if the ratio meets the target"
    )
    parser.add_argument("--top", type=int, default=25, help="cProfile rows to print")
    args = parser.parse_args()

    env = SiegeEnv(backend="mujoco", n_pursuers=args.pursuers)
    model = env.unwrapped.model
    task = env.unwrapped.task
    substeps = task.backend.substeps_for(task.config.control_dt_s)
    bare_data = mujoco.MjData(model)
    print(
        f"siege-mj MuJoCo env: {args.pursuers} pursuers + target, control step "
        f"{task.config.control_dt_s} s = {substeps} substeps of {model.opt.timestep * 1e3:g} ms, "
        f"nq={model.nq} nv={model.nv} nu={model.nu}; {args.actions} actions; "
        f"{args.rounds} rounds x {args.steps} steps (+1 warm-up round)"
    )

    env_us, bare_us, ratios = [], [], []
    for r in range(args.rounds + 1):
        actions = make_actions(args.actions, args.steps, args.pursuers, seed=r)
        t_env, controls, resets, env_qpos = env_round(env, actions, episode_seed=1000 * r)
        t_bare, bare_qpos = bare_round(model, bare_data, controls, resets, substeps)
        if not np.array_equal(env_qpos, bare_qpos):
            raise SystemExit(
                "bare replay diverged from the env trajectory: the comparison would be unfair"
            )
        if r == 0:
            continue  # warm-up
        env_us.append(t_env / args.steps * 1e6)
        bare_us.append(t_bare / args.steps * 1e6)
        ratios.append(t_env / t_bare)
        print(
            f"  round {r}: env.step {env_us[-1]:8.1f} µs   "
            f"bare mj_step {bare_us[-1]:8.1f} µs   ratio {ratios[-1]:.3f}"
        )

    env_med, bare_med, ratio_med = (statistics.median(x) for x in (env_us, bare_us, ratios))
    print(f"env.step            median {env_med:8.1f} µs per control step")
    print(f"bare mj_step x{substeps:<4d}  median {bare_med:8.1f} µs per control step")
    print(
        f"overhead            median {env_med - bare_med:8.1f} µs per control step; "
        f"ratio env/bare median {ratio_med:.3f}x (target <= {TARGET_RATIO:.2f}x): "
        f"{'OK' if ratio_med <= TARGET_RATIO else 'ABOVE TARGET'}"
    )

    if ratio_med <= TARGET_RATIO and not args.profile:
        return
    actions = make_actions(args.actions, args.steps, args.pursuers, seed=99)
    print(f"\ncProfile of {args.steps} env steps (resets excluded), by own time:")
    print(profile_steps(env, actions, args.top))
    print(
        f"In-situ breakdown over {args.steps} env steps: perf_counter wrappers (~0.3 µs per "
        "wrapped call) instead of cProfile, which inflates small Python functions several-fold:"
    )
    print_breakdown(instrumented_breakdown(env, actions))
    print(
        f"  (uninstrumented overhead measured above: {env_med - bare_med:.1f} µs per control step)"
    )
    print_cache_experiment(args.pursuers)


def print_cache_experiment(n_pursuers: int, steps: int = 1000, rounds: int = 3) -> None:
    """The same Python step path with mj_step replaced by (a) nothing, (b) a sweep over 3 MB of
    memory, which evicts the interpreter's working set from this CPU's 1 MB L2 as the 20 physics
    substeps do. If (b) costs like the in-situ overhead, that overhead is cache eviction."""
    import types

    from siege_mj.sim import backends

    env = SiegeEnv(
        backend="mujoco", n_pursuers=n_pursuers, evader={"strategy": "static"}, max_steps=10**9
    )
    env.reset(seed=0)
    action = np.full(2 * n_pursuers, -1.0, np.float32)  # stand still: no collisions, no resets
    sweep = np.zeros(3 * 2**20 // 8)
    spent = [0.0]

    def thrash(model: object, data: object, nstep: int = 1) -> None:
        start = time.perf_counter()
        sweep[::8] += 1.0  # one write per 64-byte cache line
        spent[0] += time.perf_counter() - start

    variants = {
        "physics stubbed out": lambda model, data, nstep=1: None,
        "3 MB memory sweep": thrash,
    }
    results: dict[str, list[float]] = {name: [] for name in variants}
    original = backends.mujoco
    try:
        for _ in range(rounds):
            for name, fn in variants.items():
                backends.mujoco = types.SimpleNamespace(**{**vars(mujoco), "mj_step": fn})
                spent[0] = 0.0
                start = time.perf_counter()
                for _ in range(steps):
                    env.step(action)
                results[name].append(((time.perf_counter() - start) - spent[0]) / steps * 1e6)
    finally:
        backends.mujoco = original
    print(
        "\nPython overhead per control step, physics replaced (median µs, excluding the replacement):"
    )
    for name, values in results.items():
        print(f"  {name:24s} {statistics.median(values):8.1f}")


if __name__ == "__main__":
    main()
