"""Evaluate a pursuer policy over seeded episodes: the episode loop, the Eval JSON, its summary.

Episode seed ``s`` is the same start (scenario) for every policy, so two policies evaluated on the
same seeds, scenarios, backend and physics face identical episodes. The metrics are defined in
:mod:`siege_mj.evaluation.statistics`; policies come from :mod:`siege_mj.evaluation.policies`.
"""

from __future__ import annotations

import dataclasses
import json
import os
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from siege_mj import __version__
from siege_mj.config import TaskConfig
from siege_mj.evaluation.policies import Policy, resolve_policy, world_policy
from siege_mj.evaluation.statistics import episode_record, summarize
from siege_mj.files import sha256_file, write_json_atomic
from siege_mj.task.scenarios import is_distribution
from siege_mj.task.task import SiegeTask
from siege_mj.task.worlds import SiegeWorlds

# Batched worlds of an evaluation: enough to keep every core busy and amortize the per-step cost.
DEFAULT_WORLDS = 100

# -- running ---------------------------------------------------------------------------------


def policy_commands(task: SiegeTask, policy: Policy, observation: np.ndarray) -> np.ndarray:
    """``policy``'s (n, 2) [v, ω] commands for ``task``'s current step: from the true state for
    a full-information policy, else from the measured one; a wrong shape is a ValueError."""
    state = task.true_state() if getattr(policy, "full_information", False) else task.state()
    commands = np.asarray(policy.commands(state, observation), dtype=float)
    if commands.shape != (task.n, 2):
        raise ValueError(
            f"the policy returned commands of shape {commands.shape}, expected {(task.n, 2)}"
        )
    return commands


def run_episode(
    task: SiegeTask, policy: Policy, seed: int, on_step: Callable[[], None] | None = None
) -> dict[str, Any]:
    """Play episode ``seed`` on ``task`` with ``policy``; returns the task's episode metrics.

    ``on_step`` (if given) is called after the reset and after every step, e.g. to record frames.
    """
    policy.reset()
    observation, _ = task.reset(seed)
    if on_step is not None:
        on_step()
    while True:
        result = task.step(policy_commands(task, policy, observation))
        observation = result.observation
        if on_step is not None:
            on_step()
        if result.terminated or result.truncated:
            return result.info["episode"]


def run_episodes(
    policy: Policy,
    task_config: TaskConfig,
    backend: str,
    seeds: Sequence[int],
    n_worlds: int,
    nthread: int | None = None,
    on_episode: Callable[[dict[str, Any]], None] | None = None,
) -> list[dict[str, Any]]:
    """Play one episode per seed on ``n_worlds`` batched worlds; the episode metrics, in seed order.

    A world that finishes takes the next seed, so the worlds stay busy until the last episodes.
    World w plays seed s exactly as :func:`run_episode` on a single task does (the batched task's
    worlds are the single task, bit for bit, and :func:`world_policy` makes each world act as the
    policy does alone). A world whose MuJoCo simulation fails ends with outcome ``diverged``.
    ``on_episode`` is called with each episode's metrics as it ends.
    """
    seeds = [int(s) for s in seeds]
    n_worlds = min(n_worlds, len(seeds))
    driver = world_policy(policy, n_worlds)
    if driver is None:
        raise ValueError(f"{type(policy).__name__} cannot act in several worlds (world_policy)")
    worlds = SiegeWorlds(task_config, backend, n_worlds, nthread)
    shape = (n_worlds, worlds.n, 2)
    episode_of = np.arange(n_worlds)  # which seed's episode each world plays
    results: list[dict[str, Any] | None] = [None] * len(seeds)
    ids = np.arange(n_worlds)
    worlds.reset(ids, seeds[:n_worlds])
    driver.reset(ids)
    next_episode = n_worlds
    active = np.ones(n_worlds, dtype=bool)
    commands = np.zeros(shape)
    while active.any():
        rows = np.flatnonzero(active)
        given = np.asarray(driver.commands(worlds, rows), dtype=float)
        if given.shape != (len(rows), *shape[1:]):
            raise ValueError(
                f"the policy returned commands of shape {given.shape[1:]}, expected {shape[1:]}"
            )
        commands[rows] = given
        worlds.step(commands, active=None if len(rows) == n_worlds else active)
        done = rows[worlds.ended[rows]]
        for world in done.tolist():
            metrics = worlds.episode_metrics(world)
            results[episode_of[world]] = metrics
            if on_episode is not None:
                on_episode(metrics)
        refill = done[: len(seeds) - next_episode]
        if refill.size:
            worlds.reset(refill, seeds[next_episode : next_episode + len(refill)])
            driver.reset(refill)
            episode_of[refill] = np.arange(next_episode, next_episode + len(refill))
            next_episode += len(refill)
        active[done[len(refill) :]] = False
    return [r for r in results if r is not None]


def _seed_block(seeds: Sequence[int]) -> dict[str, Any]:
    block: dict[str, Any] = {"first": int(seeds[0]), "count": len(seeds)}
    if list(seeds) != list(range(seeds[0], seeds[0] + len(seeds))):
        block["list"] = [int(s) for s in seeds]
    return block


def run_config(
    policy_name: str, task_config: TaskConfig, backend: str, seeds: Sequence[int]
) -> dict[str, Any]:
    """The Eval JSON's ``config`` block: which variant produced the results."""
    config: dict[str, Any] = {
        "policy": policy_name,
        "backend": backend,
        "scenarios": task_config.scenarios,
        "seeds": _seed_block(seeds),
        "observation": task_config.observation,
        "reward": task_config.reward.kind,
        "reward_angle_unit": task_config.reward.angle_unit,
        "evader_strategy": task_config.evader.strategy,
        "n_pursuers": task_config.n_pursuers,
        "physics": dataclasses.asdict(task_config.physics),
        "siege_mj_version": __version__,
    }
    if not is_distribution(task_config.scenarios):
        scenario_file = Path(task_config.scenarios)
        if scenario_file.is_file():
            config["scenarios_sha256"] = sha256_file(scenario_file)
    # Everything else (capture band, evader speeds, randomization ranges, ...), as JSON-native values.
    config["task"] = json.loads(json.dumps(dataclasses.asdict(task_config)))
    return config


@dataclasses.dataclass(frozen=True)
class EvalResult:
    """Per-episode records and the run configuration; :meth:`to_json` is the Eval JSON."""

    per_episode: list[dict[str, Any]]
    config: dict[str, Any]

    @property
    def summary(self) -> dict[str, Any]:
        return summarize(self.per_episode)

    def to_json(self) -> dict[str, Any]:
        """The Eval JSON: :data:`SUMMARY_KEYS`, then ``per_episode`` and ``config``."""
        return {**self.summary, "per_episode": self.per_episode, "config": self.config}

    def write_json(self, path: str | Path) -> Path:
        """Write :meth:`to_json` atomically (temporary file in the same folder + ``os.replace``)."""
        return write_json_atomic(path, self.to_json())

    def format_summary(self) -> str:
        """A short human summary."""
        return format_summary(self.summary, self.config, self.per_episode)


def evaluate(
    policy: Policy | str,
    task_config: TaskConfig,
    backend: str = "mujoco",
    seeds: Iterable[int] = range(100),
    progress: bool = True,
    policy_name: str | None = None,
    trust: bool = False,
    n_worlds: int | None = None,
    nthread: int | None = None,
) -> EvalResult:
    """Run one episode per seed, on ``n_worlds`` batched worlds (default: up to
    :data:`DEFAULT_WORLDS`; 1, or a policy :func:`world_policy` cannot spread over worlds: a single
    :class:`SiegeTask`, reset per episode).

    Either way the per-episode records are the same (:func:`run_episodes`). ``nthread``: the
    batched MuJoCo backend's threads (default: :func:`siege_mj.cores.default_threads`). ``policy`` is a :class:`Policy` or a
    name/path for :func:`resolve_policy` (``trust``: let it load an SB3 zip). The progress bar is
    shown only when ``progress`` is true and stderr is a terminal.
    """
    from tqdm import tqdm

    seeds = [int(s) for s in seeds]
    if not seeds:
        raise ValueError("evaluate needs at least one seed")
    if isinstance(policy, str | os.PathLike):
        policy_name = policy_name or os.fspath(policy)
        policy = resolve_policy(policy, task_config, trust=trust)
    policy_name = policy_name or type(policy).__name__
    if n_worlds is not None and (isinstance(n_worlds, bool) or n_worlds < 1):
        raise ValueError(f"n_worlds must be an integer >= 1, got {n_worlds!r}")
    n_worlds = min(n_worlds or DEFAULT_WORLDS, len(seeds))
    successes = 0
    with tqdm(
        total=len(seeds), desc=f"eval {policy_name}", unit="ep", disable=None if progress else True
    ) as bar:

        def count(metrics: dict[str, Any]) -> None:
            nonlocal successes
            successes += metrics["outcome"] == "captured"
            bar.update()
            bar.set_postfix(success=f"{successes}/{bar.n}", refresh=False)

        if n_worlds == 1 or world_policy(policy, n_worlds) is None:
            task = SiegeTask(task_config, backend)
            episodes = []
            for seed in seeds:
                episodes.append(run_episode(task, policy, seed))
                count(episodes[-1])
        else:
            episodes = run_episodes(
                policy, task_config, backend, seeds, n_worlds, nthread, on_episode=count
            )
    records = [episode_record(e) for e in episodes]
    return EvalResult(records, run_config(policy_name, task_config, backend, seeds))


# -- output ----------------------------------------------------------------------------------


def _seconds(value: float | None) -> str:
    return "n/a" if value is None else f"{value:.2f} s"


def format_summary(
    summary: dict[str, Any],
    config: dict[str, Any],
    per_episode: Sequence[dict[str, Any]] | None = None,
) -> str:
    """Human-readable lines for a summary, its config block and (for counts) its records."""
    n = summary["episodes"]
    successes = round(summary["success_rate"] * n)
    low, high = summary["success_rate_ci95"]
    seeds = config["seeds"]
    last = seeds["first"] + seeds["count"] - 1
    seed_text = (
        f"seeds {seeds['first']}..{last}" if "list" not in seeds else f"{seeds['count']} seeds"
    )
    formed = (
        f"{sum(r['formation_time_s'] is not None for r in per_episode)} of {n} episode(s)"
        if per_episode is not None
        else "episodes with a formation"
    )
    rates = "  ".join(
        f"{label} {summary[key]:.0%}"
        for label, key in (
            ("collision", "collision_rate"),
            ("too_far", "too_far_rate"),
            ("escaped", "escape_rate"),
            ("timeout", "timeout_rate"),
        )
    )
    return "\n".join(
        [
            f"{config['policy']}: {n} episode(s), {config['scenarios']} scenarios, "
            f"{config['backend']} backend, {seed_text}",
            f"  success        {summary['success_rate']:.1%} ({successes}/{n}), "
            f"95% CI [{low:.1%}, {high:.1%}]",
            f"  capture time   {_seconds(summary['capture_time_s'])} "
            f"(mean over {successes} success{'es' if successes != 1 else ''})",
            f"  formation time {_seconds(summary['formation_time_s'])} (mean over {formed})",
            f"  path length    {summary['path_length_m']:.2f} m (mean per pursuer)",
            f"  outcomes       captured {summary['success_rate']:.0%}  {rates}",
        ]
    )
