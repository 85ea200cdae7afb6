"""Throughput of siege-mj beside its peers, MPE2 and VMAS ``simple_tag``, measured in one run.

Every row is measured here, in this process, on this machine, so the ratios compare like with like.
Rows:

- MPE2 ``simple_tag`` (PettingZoo parallel API, continuous actions, 3 adversaries + 1 good agent +
  2 obstacles), one env;
- VMAS ``simple_tag`` on CPU, same team sizes, at ``--vmas-envs`` batched envs (default 1 64 1024),
  ``torch.set_num_threads(--threads)`` (default: every core this process may use; printed);
- siege-mj's kinematic twin as a single env, ``gymnasium.make("siege_mj/SiegeKinematic-v0")``;
- siege-mj's vectorized kinematic twin, ``gymnasium.make_vec("siege_mj/SiegeKinematic-v0",
  num_envs=N)``, at ``--siege-envs`` worlds (default 1 64 1024);
- siege-mj's MuJoCo batched env, ``gymnasium.make_vec("siege_mj/Siege-v0", num_envs=N)``, at
  ``--mujoco-envs`` worlds (default 64), on the reference physics and on the fast profile
  (``physics=PhysicsParams(profile="fast")``, benchmarks/fast_profile.py).

Every ratio is printed, the unflattering ones too: contact physics against VMAS's point masses.

A siege row that cannot be built prints a one-line note and the run goes on. ``make_vec`` is asked
for the registered ``vector_entry_point`` explicitly: Gymnasium would otherwise fall back silently
to a ``SyncVectorEnv`` of single envs, which is not the batched env this benchmark is about.

How env-steps are counted (throughput = envs × batched steps per second, summed over all envs):

- MPE2: one ``parallel_env.step(actions)`` advances its one env (all 4 agents) by one step: 1.
- VMAS: one ``env.step(actions)`` advances all ``num_envs`` envs by one step: ``num_envs``.
- siege single env: one ``env.step(action)`` (3 pursuers' commands, one 0.1 s control step): 1.
- siege ``make_vec``: one ``envs.step(actions)`` with actions of shape (N, 6): N.

Actions are random but drawn once before timing (per agent for the peers, per world for siege), so
drawing them is not timed. Episodes: MPE2 runs with ``max_cycles=10**9`` and resets if an episode
ever ends; VMAS ``simple_tag`` has no terminal condition and runs with ``max_steps=None``, so it
never resets; siege single env resets on ``terminated or truncated``; siege ``make_vec`` autoresets
finished worlds itself. Siege therefore pays for its resets inside the timing and the peers do not.

Method: per row, ``--warmup`` steps, then ``--repeats`` timed windows of ``--seconds`` wall-clock
each (``time.perf_counter``), keeping the best window: this machine is shared, and interference
only ever slows a window down.

Install the peers:  .venv/bin/pip install -e '.[peers]'
Run:                .venv/bin/python benchmarks/peers.py --json results/perf/peers.json
"""

from __future__ import annotations

import argparse
import importlib.metadata
import json
import os
import platform
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

INSTALL_HINT = "benchmarks/peers.py needs mpe2 and vmas: .venv/bin/pip install -e '.[peers]'"
KINEMATIC_ID = "siege_mj/SiegeKinematic-v0"
MUJOCO_ID = "siege_mj/Siege-v0"
VMAS_TAG_KWARGS = {"num_good_agents": 1, "num_adversaries": 3, "num_landmarks": 2}
MPE2_TAG_KWARGS = {"num_good": 1, "num_adversaries": 3, "num_obstacles": 2}
# Targets (≥, goal) of siege kinematic make_vec @N / VMAS @N, by N; every N both sides ran is printed.
VMAS_TARGETS: dict[int, tuple[float, float | None]] = {1024: (3.0, 10.0)}
MPE2_TARGET = 4.0  # siege kinematic single env (and make_vec @1) / MPE2 single env
# siege kinematic make_vec @N / the single twin env, by N (issue 29: >= 100x at 1024 worlds)
SINGLE_TARGETS: dict[int, float] = {1024: 100.0}
FAST_TARGET, FAST_GOAL_VMAS = 2.0, 1.0  # fast / reference MuJoCo @64; goal: ahead of VMAS @64

StepFn = Callable[[], None]


@dataclass
class Row:
    key: str
    what: str
    envs: int
    env_steps_per_s: float | None = None
    timed_steps: int | None = None  # batched steps in the best window
    note: str | None = None


@dataclass
class Ratio:
    name: str
    value: float | None
    numerator: float | None
    denominator: float | None
    target: float | None
    goal: float | None


def best_rate(step: StepFn, envs: int, seconds: float, repeats: int, warmup: int) -> Row:
    """Best-of-repeats env-steps/s of ``step``; returns a Row with only the measurement filled."""
    for _ in range(warmup):
        step()
    best, best_steps = 0.0, 0
    for _ in range(repeats):
        n = 0
        start = time.perf_counter()
        deadline = start + seconds
        # perf_counter per step costs ~0.1 µs, far below any env step here.
        while True:
            step()
            n += 1
            now = time.perf_counter()
            if now >= deadline:
                break
        rate = n * envs / (now - start)
        if rate > best:
            best, best_steps = rate, n
    return Row(key="", what="", envs=envs, env_steps_per_s=best, timed_steps=best_steps)


def mpe2_case(seed: int) -> tuple[StepFn, Callable[[], None]]:
    from mpe2 import simple_tag_v4

    env = simple_tag_v4.parallel_env(**MPE2_TAG_KWARGS, max_cycles=10**9, continuous_actions=True)
    env.reset(seed=seed)
    actions = {}
    for i, agent in enumerate(env.agents):
        space = env.action_space(agent)
        space.seed(seed + i)
        actions[agent] = space.sample()

    def step() -> None:
        _, _, terminations, truncations, _ = env.step(actions)
        # An ended episode empties env.agents; any() also catches a partial end.
        if not env.agents or any(terminations.values()) or any(truncations.values()):
            env.reset()

    return step, env.close


def vmas_case(num_envs: int, seed: int) -> tuple[StepFn, Callable[[], None]]:
    import torch
    import vmas

    env = vmas.make_env(
        "simple_tag",
        num_envs=num_envs,
        device="cpu",
        continuous_actions=True,
        max_steps=None,  # simple_tag has no done of its own: it never ends, never resets
        seed=seed,
        **VMAS_TAG_KWARGS,
    )
    env.reset()
    gen = torch.Generator().manual_seed(seed)
    # u_range is 1.0 for simple_tag's agents: uniform in [-1, 1] is in range.
    actions = [
        torch.rand((num_envs, env.get_agent_action_size(a)), generator=gen) * 2.0 - 1.0
        for a in env.agents
    ]

    def step() -> None:
        env.step(actions)

    return step, lambda: None


def siege_single_case(seed: int) -> tuple[StepFn, Callable[[], None]]:
    import gymnasium

    env = gymnasium.make(KINEMATIC_ID)
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    action = rng.uniform(-1.0, 1.0, env.action_space.shape).astype(np.float32)

    def step() -> None:
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()

    return step, env.close


def siege_vec_case(
    env_id: str, num_envs: int, seed: int, **options: Any
) -> tuple[StepFn, Callable[[], None]]:
    import gymnasium

    # Explicit mode: no silent SyncVectorEnv fallback if the id has no vector_entry_point.
    envs = gymnasium.make_vec(
        env_id, num_envs=num_envs, vectorization_mode="vector_entry_point", **options
    )
    if not isinstance(envs, gymnasium.vector.VectorEnv) or envs.num_envs != num_envs:
        raise TypeError(f"make_vec gave {type(envs).__name__} with num_envs={envs.num_envs}")
    envs.reset(seed=seed)
    rng = np.random.default_rng(seed)
    shape = (num_envs, *envs.single_action_space.shape)
    actions = rng.uniform(-1.0, 1.0, shape).astype(np.float32)

    def step() -> None:
        envs.step(actions)  # autoresets finished worlds itself

    return step, envs.close


def run_row(
    key: str,
    what: str,
    envs: int,
    build: Callable[[], tuple[StepFn, Callable[[], None]]],
    args: argparse.Namespace,
    catch: bool,
) -> Row:
    """Build and time one row; with ``catch``, a failure becomes the row's one-line note."""
    try:
        step, close = build()
        try:
            row = best_rate(step, envs, args.seconds, args.repeats, args.warmup)
        finally:
            close()
    except Exception as exc:
        if not catch:
            raise
        message = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
        row = Row(
            key=key, what=what, envs=envs, note=f"not measured: {type(exc).__name__}: {message}"
        )
        print(f"  {what} @{envs}: {row.note}", flush=True)
        return row
    row.key, row.what = key, what
    print(f"  {what} @{envs}: {row.env_steps_per_s:,.0f} env-steps/s", flush=True)
    return row


def compute_ratios(rows: list[Row]) -> list[Ratio]:
    """Siege / peer for every pair this run has; keys are Row.key."""
    rates = {r.key: r.env_steps_per_s for r in rows}
    pairs: list[tuple[str, str, float | None, float | None]] = []
    common = {r.envs for r in rows if r.key.startswith("vmas@")} & {
        r.envs for r in rows if r.key.startswith("siege_kinematic_vec@")
    }
    # The largest batch first: it is the headline comparison.
    for n in sorted(common, reverse=True):
        target, goal = VMAS_TARGETS.get(n, (None, None))
        pairs.append((f"siege_kinematic_vec@{n}", f"vmas@{n}", target, goal))
    pairs.append(("siege_kinematic_single@1", "mpe2@1", MPE2_TARGET, None))
    if "siege_kinematic_vec@1" in rates:
        pairs.append(("siege_kinematic_vec@1", "mpe2@1", MPE2_TARGET, None))
    for n in sorted(r.envs for r in rows if r.key.startswith("siege_kinematic_vec@")):
        pairs.append(
            (f"siege_kinematic_vec@{n}", "siege_kinematic_single@1", SINGLE_TARGETS.get(n), None)
        )
    for n in sorted(r.envs for r in rows if r.key.startswith("siege_mujoco_vec@")):
        pairs.append((f"siege_mujoco_fast_vec@{n}", f"siege_mujoco_vec@{n}", FAST_TARGET, None))
        for key in (f"siege_mujoco_vec@{n}", f"siege_mujoco_fast_vec@{n}"):
            goal = FAST_GOAL_VMAS if "fast" in key else None
            pairs.append((key, f"vmas@{n}", goal, None))
    out = []
    for num, den, target, goal in pairs:
        a, b = rates.get(num), rates.get(den)
        value = a / b if a is not None and b else None
        out.append(Ratio(f"{label(num)} / {label(den)}", value, a, b, target, goal))
    return out


def label(key: str) -> str:
    name, envs = key.split("@")
    names = {
        "siege_kinematic_vec": "siege kinematic make_vec",
        "siege_kinematic_single": "siege kinematic single env",
        "siege_mujoco_vec": "siege MuJoCo make_vec",
        "siege_mujoco_fast_vec": "siege MuJoCo make_vec, fast profile",
        "mpe2": "MPE2",
        "vmas": "VMAS",
    }
    return names[name] if name in ("siege_kinematic_single", "mpe2") else f"{names[name]} @{envs}"


def fmt_rate(rate: float | None) -> str:
    return "—" if rate is None else f"{rate:,.0f}"


def print_report(rows: list[Row], ratios: list[Ratio]) -> None:
    width = max(len(r.what) for r in rows)
    print()
    print(f"| {'what':<{width}} | {'envs':>5} | {'env-steps/s':>12} | note")
    print(f"|{'-' * (width + 2)}|{'-' * 7}|{'-' * 14}|------")
    for r in rows:
        print(
            f"| {r.what:<{width}} | {r.envs:>5} | {fmt_rate(r.env_steps_per_s):>12} | {r.note or ''}"
        )
    if not ratios:
        return
    width = max(len(q.name) for q in ratios)
    print()
    print(f"| {'ratio':<{width}} | {'value':>7} | {'numerator / denominator':>27} | target")
    print(f"|{'-' * (width + 2)}|{'-' * 9}|{'-' * 29}|-------")
    for q in ratios:
        value = "—" if q.value is None else f"{q.value:.2f}×"
        parts = f"{fmt_rate(q.numerator)} / {fmt_rate(q.denominator)}"
        target = ""
        if q.target is not None:
            target = f"≥ {q.target:g}×" + (f" (goal {q.goal:g}×)" if q.goal is not None else "")
            if q.value is not None:
                met = "goal met" if q.goal is not None and q.value >= q.goal else None
                met = met or ("met" if q.value >= q.target else "NOT met")
                target += f": {met}"
        print(f"| {q.name:<{width}} | {value:>7} | {parts:>27} | {target}")


def versions() -> dict[str, str]:
    out = {}
    for dist in ("siege-mj", "mpe2", "vmas", "torch", "gymnasium", "pettingzoo", "mujoco", "numpy"):
        try:
            out[dist] = importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            out[dist] = "not installed"
    return out


def write_json(path: Path, payload: dict[str, Any]) -> None:
    """Temp file in the same folder then os.replace: a reader never sees half a file."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as f:
            json.dump(payload, f, indent=2)
            f.write("\n")
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "--seconds", type=float, default=3.0, help="wall-clock length of one timed window (3)"
    )
    parser.add_argument(
        "--repeats", type=int, default=3, help="timed windows per row; the best is kept (3)"
    )
    parser.add_argument("--warmup", type=int, default=10, help="untimed steps before timing (10)")
    parser.add_argument(
        "--vmas-envs", type=int, nargs="+", default=[1, 64, 1024], help="VMAS num_envs (1 64 1024)"
    )
    parser.add_argument(
        "--siege-envs",
        type=int,
        nargs="*",
        default=[1, 64, 1024, 4096],
        help="worlds for the siege kinematic make_vec rows (1 64 1024 4096); give none to skip them",
    )
    parser.add_argument(
        "--mujoco-envs",
        type=int,
        nargs="*",
        default=[64],
        help="worlds for the siege MuJoCo make_vec rows (64); give none to skip them",
    )
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    parser.add_argument(
        "--threads",
        type=int,
        default=cores or 1,
        help=f"torch.set_num_threads for VMAS (default: every core this process may use, {cores})",
    )
    parser.add_argument("--seed", type=int, default=0, help="seed for resets and the fixed actions")
    parser.add_argument(
        "--json", type=Path, metavar="OUT", help="also write rows and ratios as JSON to OUT"
    )
    args = parser.parse_args(argv)
    if args.seconds <= 0 or args.repeats < 1 or args.warmup < 0 or args.threads < 1:
        parser.error("need --seconds > 0, --repeats >= 1, --warmup >= 0, --threads >= 1")
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    try:
        import mpe2.simple_tag_v4  # noqa: F401
        import torch
        import vmas  # noqa: F401
    except ImportError:
        print(INSTALL_HINT, file=sys.stderr)
        return 2
    import siege_mj  # noqa: F401  (registers the gymnasium ids)

    torch.set_num_threads(args.threads)
    info = versions()
    print(
        f"torch threads: {torch.get_num_threads()} (cores usable: {os.cpu_count()}); "
        f"{args.repeats} × {args.seconds:g} s per row, best kept; "
        + ", ".join(f"{k} {v}" for k, v in info.items()),
        flush=True,
    )
    seed = args.seed
    rows: list[Row] = [
        run_row("mpe2@1", "MPE2 simple_tag", 1, lambda: mpe2_case(seed), args, catch=False)
    ]
    for n in args.vmas_envs:
        rows.append(
            run_row(
                f"vmas@{n}",
                "VMAS simple_tag (cpu)",
                n,
                lambda n=n: vmas_case(n, seed),
                args,
                catch=False,
            )
        )
    # Siege rows depend on work landing elsewhere: each failure is that row's note only.
    rows.append(
        run_row(
            "siege_kinematic_single@1",
            "siege kinematic single env",
            1,
            lambda: siege_single_case(seed),
            args,
            catch=True,
        )
    )
    for n in args.siege_envs:
        rows.append(
            run_row(
                f"siege_kinematic_vec@{n}",
                "siege kinematic make_vec",
                n,
                lambda n=n: siege_vec_case(KINEMATIC_ID, n, seed),
                args,
                catch=True,
            )
        )
    from siege_mj.config import PhysicsParams

    for n in args.mujoco_envs:
        for key, what, options in (
            ("siege_mujoco_vec", "siege MuJoCo make_vec", {}),
            (
                "siege_mujoco_fast_vec",
                "siege MuJoCo make_vec, fast profile",
                {"physics": PhysicsParams(profile="fast")},
            ),
        ):
            rows.append(
                run_row(
                    f"{key}@{n}",
                    what,
                    n,
                    lambda n=n, options=options: siege_vec_case(MUJOCO_ID, n, seed, **options),
                    args,
                    catch=True,
                )
            )
    ratios = compute_ratios(rows)
    print_report(rows, ratios)
    if args.json is not None:
        meta = {
            "seconds": args.seconds,
            "repeats": args.repeats,
            "warmup": args.warmup,
            "seed": seed,
            "torch_threads": torch.get_num_threads(),
            "cpu_count": os.cpu_count(),
            "platform": platform.platform(),
            "python": platform.python_version(),
            "versions": info,
        }
        payload = {
            "meta": meta,
            "rows": [asdict(r) for r in rows],
            "ratios": [asdict(q) for q in ratios],
        }
        write_json(args.json, payload)
        print(f"\nwrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
