"""``siege-mj perf``: what the task costs over its physics, and what batching buys, in one run.

Every figure is a ratio of two measurements taken back to back in this run (absolute rates beside
them only), each the best of ``repeats`` timed windows, so that a shared machine's noise hits both
sides alike:

- **single env vs bare physics**: ``Siege-v0``'s ``step`` against the same trajectory stepped bare
  (the ctrl the env wrote, then ``mj_step(nstep)``), from the same start;
- **batched env vs bare ``Batch.step``**: 64 worlds of the task against the same worlds' physics
  stepped bare (their recorded ctrl, one ``Batch.step`` per control step);
- **thread scaling**: the batched task at 64 worlds on 1 and on all threads;
- **the kinematic twin** at 1, 64, 1024 and 4096 worlds (``SiegeVectorEnv``, random actions);
- **MuJoCo Warp** (``backend = "mujoco_warp"``, where installed) at 1024, 4096 and 16384 worlds
  on a GPU (4 and 64 on Warp's CPU device) against the C backend at 64;
- **evaluation**: 100 Traditional episodes batched vs one at a time, on both backends;
- **memory**: resident memory added by 1024 MuJoCo worlds;
- **training**: steps/s of each registered algorithm at ``n_envs`` 1 and 8 (team algorithms:
  ``n_envs`` worlds of each team size, their own step counts).
"""

from __future__ import annotations

import dataclasses
import os
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from siege_mj.config import TaskConfig

# Bare physics and the task see the same trajectories: slow, steady commands for MEASURE_STEPS, in
# a task whose episodes last that long (collision at 1 cm, too far at 10 m; the evader needs about
# 8 s to reach its endpoint). The rules do the same work whether or not an episode ends.
MEASURE_STEPS = 40
PERF_TASK = TaskConfig(collision_distance_m=0.01, too_far_distance_m=10.0)
SINGLE_EPISODES = 5  # the single env's window: these many episodes of MEASURE_STEPS steps
KINEMATIC_WORLDS = (1, 64, 1024, 4096)
WARP_WORLDS = (1024, 4096, 16384)  # on a GPU
# Warp's CPU device does about 100 env-steps/s (results/perf/warp_cpu.txt): 16,384 worlds would take
# an hour there
WARP_CPU_WORLDS = (4, 64)


@dataclasses.dataclass
class Row:
    """One comparison: ``ratio = numerator / denominator`` (rates, per second)."""

    what: str
    numerator: str
    numerator_rate: float
    denominator: str
    denominator_rate: float
    unit: str = "env-steps/s"
    target: str = ""

    @property
    def ratio(self) -> float:
        return self.numerator_rate / self.denominator_rate


def best_rate(run: Callable[[], int | tuple[int, float]], repeats: int) -> float:
    """The best of ``repeats`` calls of ``run`` in work per second.

    ``run`` returns the work it did, or (work, seconds) when it times itself (to leave out set-up
    such as resets).
    """
    best = 0.0
    for _ in range(repeats):
        start = time.perf_counter()
        result = run()
        elapsed = time.perf_counter() - start
        work, seconds = result if isinstance(result, tuple) else (result, elapsed)
        best = max(best, work / seconds)
    return best


def _steady_commands(n_worlds: int, n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    commands = np.empty((n_worlds, n, 2))
    commands[..., 0] = rng.uniform(0.05, 0.15, (n_worlds, n))
    commands[..., 1] = rng.uniform(-0.6, 0.6, (n_worlds, n))
    return commands


def single_env_vs_bare(task: TaskConfig, repeats: int) -> Row:
    """``Siege-v0``'s step against the same physics stepped bare (``mj_step(nstep)``)."""
    import mujoco

    from siege_mj.envs.gym_env import SiegeEnv
    from siege_mj.sim.dynamics import vehicle_dynamics

    env = SiegeEnv("mujoco", task=task)
    dynamics = vehicle_dynamics(task.vehicle)
    actions = [dynamics.commands_to_action(c) for c in _steady_commands(1, task.n_pursuers)]
    model, data = env.model, env.data
    substeps = env.task.backend.substeps_for(task.control_dt_s)
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    starts = [np.empty(mujoco.mj_stateSize(model, spec)) for _ in range(SINGLE_EPISODES)]
    ctrls: list[list[np.ndarray]] = [[] for _ in range(SINGLE_EPISODES)]

    def run_env() -> tuple[int, float]:
        elapsed = 0.0
        for seed, (start, episode) in enumerate(zip(starts, ctrls, strict=True)):
            env.reset(seed=seed)  # not timed: a reset (with 0.2 s of settling) is not a step
            mujoco.mj_getState(model, data, start, spec)
            episode.clear()
            for _ in range(MEASURE_STEPS):
                t0 = time.perf_counter()
                _, _, terminated, truncated, _ = env.step(actions[0])
                elapsed += time.perf_counter() - t0
                episode.append(data.ctrl.copy())
                if terminated or truncated:
                    raise RuntimeError("a perf episode ended early; MEASURE_STEPS is too long")
        return SINGLE_EPISODES * MEASURE_STEPS, elapsed

    def run_bare() -> tuple[int, float]:
        elapsed = 0.0
        for start, episode in zip(starts, ctrls, strict=True):
            mujoco.mj_setState(model, data, start, spec)
            t0 = time.perf_counter()
            for ctrl in episode:
                data.ctrl[:] = ctrl
                mujoco.mj_step(model, data, nstep=substeps)
            elapsed += time.perf_counter() - t0
        return SINGLE_EPISODES * MEASURE_STEPS, elapsed

    env_rate = best_rate(run_env, repeats)
    bare_rate = best_rate(run_bare, repeats)
    return Row(
        "single env overhead (bare / env time)",
        "bare physics",
        bare_rate,
        "Siege-v0 step",
        env_rate,
        "steps/s",
        "≤ 1.27× (goal 1.10×)",
    )


def _batched_task_and_bare(
    task: TaskConfig, n_worlds: int, nthread: int | None, repeats: int
) -> tuple[float, float]:
    """(task world-steps/s, bare world-steps/s) of ``n_worlds`` batched MuJoCo worlds."""
    from siege_mj.task.worlds import SiegeWorlds

    worlds = SiegeWorlds(task, "mujoco", n_worlds, nthread)
    backend = worlds.backend
    batch, ctrl = backend.batch, backend._ctrl
    commands = _steady_commands(n_worlds, task.n_pursuers)
    substeps = int(backend.substeps_for(task.control_dt_s)[0])
    ids = np.arange(n_worlds)
    recorded: list[np.ndarray] = []

    def run_task() -> tuple[int, float]:
        worlds.reset(ids, ids)  # not timed: a reset (with 0.2 s of settling) is not a step
        recorded.clear()
        elapsed = 0.0
        for _ in range(MEASURE_STEPS):
            t0 = time.perf_counter()
            worlds.step(commands)
            elapsed += time.perf_counter() - t0
            recorded.append(ctrl.copy())
            if worlds.ended.any():
                raise RuntimeError("a perf episode ended early; MEASURE_STEPS is too long")
        return MEASURE_STEPS * n_worlds, elapsed

    def run_bare() -> tuple[int, float]:
        worlds.reset(ids, ids)  # the same settled starts: the same trajectories, bit for bit
        t0 = time.perf_counter()
        for row in recorded:
            ctrl[:] = row
            batch.step(nstep=substeps)
        return MEASURE_STEPS * n_worlds, time.perf_counter() - t0

    return best_rate(run_task, repeats), best_rate(run_bare, repeats)


def batched_vs_bare(task: TaskConfig, n_worlds: int, repeats: int) -> Row:
    """The batched task at ``n_worlds`` against its physics stepped bare on the batch."""
    task_rate, bare_rate = _batched_task_and_bare(task, n_worlds, None, repeats)
    return Row(
        f"batched overhead at {n_worlds} worlds (bare / task time)",
        "bare Batch.step",
        bare_rate,
        "batched task",
        task_rate,
        "world-steps/s",
        "≤ 1.10× (goal 1.03×)",
    )


def thread_scaling(task: TaskConfig, n_worlds: int, repeats: int) -> Row:
    """The batched task at ``n_worlds`` on all cores against one thread."""
    threads = os.cpu_count() or 1
    one, _ = _batched_task_and_bare(task, n_worlds, 1, repeats)
    many, _ = _batched_task_and_bare(task, n_worlds, threads, repeats)
    return Row(
        f"thread scaling at {n_worlds} worlds",
        f"{threads} threads",
        many,
        "1 thread",
        one,
        "world-steps/s",
        "≥ 1.8× with 2 threads",
    )


def kinematic_rate(n_worlds: int, seconds: float, repeats: int) -> float:
    """World-steps/s of ``SiegeVectorEnv`` (kinematic) with uniformly random actions."""
    from siege_mj.envs.vector import SiegeVectorEnv

    env = SiegeVectorEnv(n_worlds, "kinematic")
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (64, n_worlds, env.single_action_space.shape[0]))

    def run() -> int:
        steps, start = 0, time.perf_counter()
        while time.perf_counter() - start < seconds:
            env.step(actions[steps % len(actions)])
            steps += 1
        return steps * n_worlds

    return best_rate(run, repeats)


def kinematic_rows(worlds: Sequence[int], seconds: float, repeats: int) -> list[Row]:
    """The kinematic twin at each of ``worlds``, relative to one world."""
    rates = {w: kinematic_rate(w, seconds, repeats) for w in worlds}
    base = rates[worlds[0]]
    return [
        Row(f"kinematic twin at {w} worlds", f"{w} worlds", r, f"{worlds[0]} world", base)
        for w, r in rates.items()
    ]


def _task_rate(backend: str, n_worlds: int, repeats: int) -> float:
    """Env-steps/s of ``n_worlds`` worlds of the perf task on ``backend`` (steady commands, the
    resets with their settling not timed)."""
    from siege_mj.task.worlds import SiegeWorlds

    worlds = SiegeWorlds(PERF_TASK, backend, n_worlds)
    commands = _steady_commands(n_worlds, PERF_TASK.n_pursuers)
    ids = np.arange(n_worlds)
    steps = MEASURE_STEPS // 4  # 1 s of task time: at 16,384 worlds on a CPU it is minutes

    def run() -> tuple[int, float]:
        worlds.reset(ids, ids)
        t0 = time.perf_counter()
        for _ in range(steps):
            worlds.step(commands)
        return steps * n_worlds, time.perf_counter() - t0

    return best_rate(run, repeats)


def warp_rows(worlds: Sequence[int] | None, reference_worlds: int, repeats: int) -> list[Row]:
    """The task on MuJoCo Warp (its default device) at each of ``worlds`` (default
    :data:`WARP_WORLDS` on a GPU, :data:`WARP_CPU_WORLDS` on the CPU) against the C backend
    (``mujoco.batch`` on every core) at ``reference_worlds``; none where ``mujoco_warp`` is not
    installed."""
    from siege_mj.sim.warp_backend import default_device, warp_available

    if not warp_available():
        return []
    device = default_device()
    if worlds is None:
        worlds = WARP_WORLDS if device == "cuda" else WARP_CPU_WORLDS
    reference = _task_rate("mujoco", reference_worlds, repeats)
    return [
        Row(
            f"MuJoCo Warp ({device}) at {w} worlds",
            f"{w} Warp worlds",
            _task_rate("mujoco_warp", w, repeats),
            f"{reference_worlds} C worlds",
            reference,
            target="goal ≥ 100,000 env-steps/s on one GPU" if device == "cuda" else "",
        )
        for w in worlds
    ]


def evaluation_rows(episodes: int, repeats: int) -> list[Row]:
    """``episodes`` Traditional episodes batched against one at a time, on both backends."""
    from siege_mj.evaluation.runner import evaluate

    task = TaskConfig(scenarios="random")
    seeds = range(episodes)
    rows = []
    for backend in ("mujoco", "kinematic"):

        def run(n_worlds: int, backend: str = backend) -> Callable[[], int]:
            return lambda: len(
                evaluate("traditional", task, backend, seeds, False, n_worlds=n_worlds).per_episode
            )

        loop = best_rate(run(1), repeats)
        batched = best_rate(run(episodes), repeats)
        rows.append(
            Row(
                f"{episodes} Traditional episodes, {backend}",
                f"{episodes} batched worlds",
                batched,
                "one at a time",
                loop,
                "episodes/s",
                "≥ 5×",
            )
        )
    return rows


def resident_memory_mb() -> float:
    """This process's resident set size now, MB (Linux /proc; 0 where it is unavailable)."""
    try:
        with open("/proc/self/status") as status:
            for line in status:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024
    except OSError:
        pass
    return 0.0


def memory_row(n_worlds: int) -> dict[str, float]:
    """Resident memory added by ``n_worlds`` MuJoCo worlds of the task (built, reset, stepped).

    Measured in a fresh interpreter: in this one, memory freed by the other parts would be reused
    and hide the worlds' cost.
    """
    import json
    import subprocess
    import sys

    code = f"from siege_mj.reporting.perf import _memory_child; _memory_child({int(n_worlds)})"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def _memory_child(n_worlds: int) -> None:
    """Print the JSON of :func:`memory_row`, measured in this (fresh) process."""
    import json

    from siege_mj.task.worlds import SiegeWorlds

    SiegeWorlds(TaskConfig(), "mujoco", 1).reset([0], [0])  # imports and compiled kernels first
    before = resident_memory_mb()
    worlds = SiegeWorlds(TaskConfig(), "mujoco", n_worlds)
    ids = np.arange(n_worlds)
    worlds.reset(ids, ids)
    worlds.step(_steady_commands(n_worlds, worlds.n))
    after = resident_memory_mb()
    print(json.dumps({"worlds": n_worlds, "rss_added_mb": after - before, "rss_mb": after}))


def training_rate(
    algo: str, n_envs: int, steps: int, threads: int = 1, warmup_steps: int = 1000
) -> float:
    """Steps/s of ``algo`` learning ``steps`` steps on ``n_envs`` worlds (of each team size, for a
    team algorithm) with its baseline hyperparameters, after a warm-up that is not timed:
    ``warmup_steps`` random steps for an off-policy algorithm, for a team algorithm PPO's first
    rollout and update, or SAC's random steps (at most ``warmup_steps``). Steps are what the
    algorithm counts (:func:`training_unit`).
    """
    import tempfile
    from pathlib import Path

    import torch

    from siege_mj import algorithms
    from siege_mj.config import load_train_config
    from siege_mj.training.registry import is_team_algorithm, training_run
    from siege_mj.training.run import build_model, make_vec_env

    train, task = load_train_config(algorithms.get(algo).baseline_config)
    torch.set_num_threads(threads)
    with tempfile.TemporaryDirectory(prefix="siege-perf-") as folder:
        if is_team_algorithm(algo):
            changes = {"n_envs": n_envs, "torch_threads": threads, "vf_warmup_steps": 0}
            if hasattr(train.hp, "learning_starts"):  # off-policy (team_sac); PPO has none
                changes["learning_starts"] = min(train.hp.learning_starts, warmup_steps)
            train = dataclasses.replace(train, **changes)
            run = training_run(train, task, Path(folder) / "run", 0, False, lambda _: None)
            model = run.build(run.make_env(0))
            # SAC's random steps before it learns; PPO (no such phase) one rollout and update
            model.learn(total_timesteps=max(getattr(model, "learning_starts", 0), steps))
        else:
            train = dataclasses.replace(
                train, learning_starts=warmup_steps, demo_transitions=0, n_envs=n_envs,
                torch_threads=threads,
            )  # fmt: skip
            model = build_model(train, task, make_vec_env(train, task, 0, None), 0, None)
            model.learn(total_timesteps=train.hp.learning_starts)
        done = model.num_timesteps
        start = time.perf_counter()
        model.learn(total_timesteps=steps, reset_num_timesteps=False)
        return (model.num_timesteps - done) / (time.perf_counter() - start)


def training_unit(algo: str) -> str:
    """What ``algo``'s training counts as a step, per second (its ``Algorithm.step_unit``)."""
    from siege_mj import algorithms

    return f"{algorithms.get(algo).step_unit}/s"


def training_rows(
    steps: int,
    algorithms_: Sequence[str],
    repeats: int,
    warmup_steps: int = 1000,
    n_envs: int = 8,
) -> list[Row]:
    """Training steps/s of each algorithm at ``n_envs`` (8) against 1."""
    rows = []
    for name in algorithms_:
        one = max(training_rate(name, 1, steps, 1, warmup_steps) for _ in range(repeats))
        many = max(training_rate(name, n_envs, steps, 1, warmup_steps) for _ in range(repeats))
        rows.append(
            Row(f"training {name}", f"n_envs {n_envs}", many, "n_envs 1", one, training_unit(name))
        )
    return rows


def run_perf(
    quick: bool = False,
    repeats: int = 3,
    progress: bool = True,
    sections: Sequence[str] | None = None,
    warp_worlds: Sequence[int] | None = None,
) -> dict[str, Any]:
    """Every measurement of the module docstring; ``quick`` shrinks each one (for tests);
    ``warp_worlds``: the MuJoCo Warp world counts (default: :func:`warp_rows`'s)."""
    from tqdm import tqdm

    from siege_mj import algorithms

    task = PERF_TASK
    worlds64 = 8 if quick else 64
    plan: list[tuple[str, Callable[[], Any]]] = [
        ("single", lambda: [single_env_vs_bare(task, repeats)]),
        ("batched", lambda: [batched_vs_bare(task, worlds64, repeats)]),
        ("threads", lambda: [thread_scaling(task, worlds64, repeats)]),
        (
            "kinematic",
            lambda: kinematic_rows(
                (1, 16) if quick else KINEMATIC_WORLDS, 0.2 if quick else 2.0, repeats
            ),
        ),
        (
            "warp",
            lambda: warp_rows(
                (2,) if quick and not warp_worlds else warp_worlds, worlds64, repeats
            ),
        ),
        ("eval", lambda: evaluation_rows(6 if quick else 100, 1 if quick else repeats)),
        ("memory", lambda: memory_row(16 if quick else 1024)),
        (
            "train",
            lambda: training_rows(
                16 if quick else 1024,
                algorithms.names(),
                1,
                16 if quick else 1000,
                2 if quick else 8,
            ),
        ),
    ]
    chosen = [(name, fn) for name, fn in plan if sections is None or name in sections]
    rows: list[Row] = []
    memory: dict[str, float] | None = None
    for name, measure in tqdm(chosen, desc="perf", unit="part", disable=None if progress else True):
        result = measure()
        if name == "memory":
            memory = result
        else:
            rows.extend(result)
    return {
        "cpu_count": os.cpu_count(),
        "repeats": repeats,
        "quick": quick,
        "rows": [{**dataclasses.asdict(r), "ratio": r.ratio} for r in rows],
        "memory": memory,
    }


def format_perf(results: dict[str, Any]) -> str:
    """The results as a table: ratios first, the two rates beside them."""
    lines = [
        f"{'what':52} {'ratio':>8}  {'numerator':>26}  {'denominator':>26}  target",
    ]
    for r in results["rows"]:
        lines.append(
            f"{r['what']:52} {r['ratio']:7.2f}×  "
            f"{r['numerator']:>14} {r['numerator_rate']:>11,.0f}  "
            f"{r['denominator']:>14} {r['denominator_rate']:>11,.0f}  {r['target']}"
        )
    memory = results.get("memory")
    if memory:
        lines.append(
            f"memory: {memory['worlds']} MuJoCo worlds add {memory['rss_added_mb']:.0f} MB resident "
            f"({memory['rss_added_mb'] / memory['worlds'] * 1024:.0f} KB a world; "
            f"process {memory['rss_mb']:.0f} MB)"
        )
    units = sorted({r["unit"] for r in results["rows"]})
    if units:
        lines.append(
            f"rates in {', '.join(units)}; best of {results['repeats']} per figure, "
            f"{results['cpu_count']} cores"
        )
    return "\n".join(lines)
