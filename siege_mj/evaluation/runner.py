"""Evaluate a pursuer policy over seeded episodes: metrics, the Eval JSON and policy resolution.

Episode seed ``s`` is the same start (scenario) for every policy, so two policies evaluated on the
same seeds, scenarios, backend and physics face identical episodes.

Metric definitions (DESIGN.md section 1; the paper gives none):

- ``success_rate``: fraction of episodes ending in ``captured``, with the 95% Wilson score interval;
- ``capture_time_s``: mean time to capture over the successful episodes;
- ``formation_time_s``: mean, over the episodes where it occurred, of the first time the
  encirclement holds (every neighbour angle within 360°/n ± tolerance with T inside the
  pursuers' polygon, :func:`siege_mj.task.capture.encircled`) — not merely "T inside the polygon":
  the paper scenario starts with T inside the triangle;
- ``path_length_m``: mean over episodes of the mean path length driven per pursuer;
- ``collision_rate``, ``escape_rate``, ``timeout_rate``, ``too_far_rate``: fractions of episodes
  with that outcome.

A time with no data (no success, no formation) is ``None`` (``null`` in JSON).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import zipfile
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np

from siege_mj import __version__
from siege_mj.config import TaskConfig, VehicleSpec
from siege_mj.files import sha256_file, write_json_atomic
from siege_mj.resources import checkpoint_dir
from siege_mj.sim.drive import NOMINAL_VEHICLE, action_to_commands
from siege_mj.task.observation import observation_size, observe
from siege_mj.task.scenarios import BUILTIN_SCENARIOS
from siege_mj.task.task import SiegeState, SiegeTask

Z_95 = 1.959963984540054  # two-sided 95% standard-normal quantile

# Keys of the Eval JSON (DESIGN.md section 2), in the order they are written.
SUMMARY_KEYS = (
    "episodes",
    "success_rate",
    "success_rate_ci95",
    "capture_time_s",
    "formation_time_s",
    "path_length_m",
    "collision_rate",
    "escape_rate",
    "timeout_rate",
    "too_far_rate",
)
PER_EPISODE_KEYS = (
    "seed",
    "outcome",
    "success",
    "capture_time_s",
    "formation_time_s",
    "path_length_m",
    "steps",
)
# Outcome (task.OUTCOMES) counted by each rate key.
RATE_OUTCOMES = {
    "collision_rate": "collision",
    "escape_rate": "escaped",
    "timeout_rate": "timeout",
    "too_far_rate": "too_far",
}


class PolicyError(ValueError):
    """A policy name or checkpoint cannot be resolved or loaded; the message says why."""


# -- policies --------------------------------------------------------------------------------


@runtime_checkable
class Policy(Protocol):
    """What :func:`evaluate` drives: reset at episode start, then (n, 2) [v, ω] per control step."""

    def reset(self) -> None:
        """Forget any per-episode state (called before every episode)."""

    def commands(self, state: SiegeState, observation: np.ndarray) -> np.ndarray:
        """(n, 2) pursuer commands [v m/s, ω rad/s] for ``state`` / its ``observation``."""


class ScriptedPolicy:
    """Adapter for a scripted controller (``.reset()``, ``.commands(state)``); no observation."""

    def __init__(self, controller: Any) -> None:
        self.controller = controller

    def reset(self) -> None:
        self.controller.reset()

    def commands(self, state: SiegeState, observation: np.ndarray) -> np.ndarray:
        return np.asarray(self.controller.commands(state), dtype=float)


class ActionPolicy:
    """Adapter for ``fn(observation) -> flat action`` in [-1, 1]^(2n), as the Gymnasium env takes.

    Example: ``ActionPolicy(lambda obs: model.predict(obs, deterministic=True)[0])`` for an SB3
    model. Actions map to commands with :func:`siege_mj.sim.drive.action_to_commands` (the env's map).
    """

    def __init__(
        self,
        fn: Callable[[np.ndarray], np.ndarray],
        vehicle_spec: VehicleSpec = NOMINAL_VEHICLE,
        reset_fn: Callable[[], None] | None = None,
    ) -> None:
        self.fn = fn
        self.vehicle_spec = vehicle_spec
        self.reset_fn = reset_fn

    def reset(self) -> None:
        if self.reset_fn is not None:
            self.reset_fn()

    def commands(self, state: SiegeState, observation: np.ndarray) -> np.ndarray:
        return action_to_commands(self.fn(observation), self.vehicle_spec)


class SB3Policy(ActionPolicy):
    """A loaded SB3 model (``.model``) acting deterministically: ``model.predict(obs, True)[0]``.

    ``observation_kind`` is the observation the model was trained on; when given, the policy builds
    it from the state itself, so that it can run in a task configured with another observation.
    """

    def __init__(
        self,
        model: Any,
        vehicle_spec: VehicleSpec = NOMINAL_VEHICLE,
        observation_kind: str | None = None,
    ) -> None:
        super().__init__(lambda obs: model.predict(obs, deterministic=True)[0], vehicle_spec)
        self.model = model
        self.observation_kind = observation_kind

    def commands(self, state: SiegeState, observation: np.ndarray) -> np.ndarray:
        if self.observation_kind is not None:
            observation = observe(
                self.observation_kind,
                state.target_pose,
                state.pursuer_poses,
                float(state.target_velocity[0]),
                state.pursuer_velocities[:, 0],
            )
        return super().commands(state, observation)


def _traditional(task: TaskConfig) -> Policy:
    try:
        from siege_mj.control.traditional import TraditionalController
    except ImportError as err:
        raise PolicyError(f"the traditional controller is unavailable ({err})") from None
    return ScriptedPolicy(TraditionalController(task))


# Built-in policies: name -> factory(task). Tests and plugins may add entries.
POLICY_FACTORIES: dict[str, Callable[[TaskConfig], Policy]] = {"traditional": _traditional}

# Shipped learned policies: baselines/checkpoints/<name>.zip, each with <name>.toml beside it (the
# training run's config.toml: the observation it was trained on). SIEGE_MJ_CHECKPOINTS overrides the
# folder (e.g. for an installed wheel, which does not carry baselines/).
CHECKPOINT_DIR = checkpoint_dir()
SHIPPED_POLICIES: dict[str, Path] = {p.stem: p for p in sorted(CHECKPOINT_DIR.glob("*.zip"))}


def training_config_of(checkpoint: Path) -> Path | None:
    """The training configuration that produced ``checkpoint``, if it can be found.

    Looked for as ``<stem>.toml`` beside it (shipped checkpoints), then ``config.toml`` in its folder
    or up to two folders above (a run folder's best/final models and its checkpoints/step_N/model.zip).
    """
    sidecar = checkpoint.with_suffix(".toml")
    if sidecar.exists():
        return sidecar
    for folder in (checkpoint.parent, *list(checkpoint.parents)[1:3]):
        if (folder / "config.toml").exists():
            return folder / "config.toml"
    return None


SB3_ALGORITHMS = ("SAC", "TD3")


def known_policy_names() -> list[str]:
    """Names :func:`resolve_policy` accepts besides checkpoint paths."""
    return sorted(POLICY_FACTORIES) + sorted(SHIPPED_POLICIES)


def _sb3_algorithm_hint(path: Path) -> str | None:
    """SAC or TD3 judged from the attributes SB3 saved in the zip's ``data`` entry, if clear."""
    try:
        with zipfile.ZipFile(path) as archive:
            data = json.loads(archive.read("data"))
    except (OSError, KeyError, ValueError, zipfile.BadZipFile):
        return None
    if not isinstance(data, dict):
        return None
    if "ent_coef" in data or "target_entropy" in data:
        return "SAC"
    if "target_policy_noise" in data or "policy_delay" in data:
        return "TD3"
    return None


def load_sb3_policy(
    path: str | Path, task: TaskConfig, vehicle_spec: VehicleSpec = NOMINAL_VEHICLE
) -> Policy:
    """An SB3 SAC or TD3 checkpoint as an :class:`ActionPolicy` (deterministic actions).

    The algorithm is read from the zip's saved attributes; if unclear, SAC then TD3 are tried. The
    model's observation and action sizes must match ``task``.
    """
    path = Path(path)
    if not zipfile.is_zipfile(path):
        raise PolicyError(f"{path}: not a stable-baselines3 checkpoint (.zip)")
    try:
        import stable_baselines3
    except ImportError:
        raise PolicyError(
            f"{path}: loading a checkpoint needs stable-baselines3 (pip install 'siege-mj[rl]')"
        ) from None
    hint = _sb3_algorithm_hint(path)
    order = [hint, *(a for a in SB3_ALGORITHMS if a != hint)] if hint else list(SB3_ALGORITHMS)
    errors = []
    model = None
    for name in order:
        try:
            model = getattr(stable_baselines3, name).load(path, device="cpu")
            break
        except Exception as err:  # SB3 raises many kinds on a mismatched or corrupt file
            first_line = (str(err).strip().splitlines() or [""])[0]
            errors.append(f"{name}: {type(err).__name__}: {first_line}")
    if model is None:
        raise PolicyError(
            f"{path}: cannot load as an SB3 {' or '.join(order)} checkpoint ({'; '.join(errors)})"
        )
    observation_kind = task.observation
    config_path = training_config_of(path)
    if config_path is not None:
        from siege_mj.config import load_train_config

        trained_task = load_train_config(config_path)[1]
        if trained_task.n_pursuers != task.n_pursuers:
            raise PolicyError(
                f"{path} was trained with {trained_task.n_pursuers} pursuers ({config_path}); "
                f"the task has {task.n_pursuers}"
            )
        observation_kind = trained_task.observation
    n_obs = observation_size(observation_kind, task.n_pursuers)
    obs_shape = tuple(model.observation_space.shape or ())
    if obs_shape != (n_obs,):
        raise PolicyError(
            f"{path}: the model observes shape {obs_shape}, but the {observation_kind!r} "
            f"observation with {task.n_pursuers} pursuers has shape ({n_obs},)"
        )
    act_shape = tuple(model.action_space.shape or ())
    if act_shape != (2 * task.n_pursuers,):
        raise PolicyError(
            f"{path}: the model acts with shape {act_shape}, "
            f"the task needs ({2 * task.n_pursuers},)"
        )

    return SB3Policy(model, vehicle_spec, observation_kind=observation_kind)


def resolve_policy(name_or_path: str | os.PathLike[str], task: TaskConfig) -> Policy:
    """``traditional`` (or another built-in name), a shipped name, or a path to an SB3 ``.zip``."""
    text = os.fspath(name_or_path)
    if text in POLICY_FACTORIES:
        return POLICY_FACTORIES[text](task)
    if text in SHIPPED_POLICIES:
        return load_sb3_policy(SHIPPED_POLICIES[text], task)
    path = Path(text)
    candidates = (path, path.with_name(path.name + ".zip")) if path.name else ()
    for candidate in candidates:
        if candidate.is_file():
            return load_sb3_policy(candidate, task)
    known = ", ".join(known_policy_names())
    if path.suffix == ".zip" or os.sep in text:
        raise PolicyError(f"policy checkpoint {text!r} not found (known policy names: {known})")
    raise PolicyError(
        f"unknown policy {text!r}: expected one of {known}, "
        "or a path to an SB3 SAC/TD3 .zip checkpoint"
    )


# -- metrics (pure functions) ----------------------------------------------------------------


def wilson_interval(successes: int, n: int, z: float = Z_95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion ``successes / n`` (z = 1.96: 95%).

    0/n gives a lower bound of exactly 0 and n/n an upper bound of exactly 1.
    """
    if n <= 0:
        raise ValueError(f"the Wilson interval needs n >= 1 trials, got {n}")
    if not 0 <= successes <= n:
        raise ValueError(f"successes must be in [0, {n}], got {successes}")
    p = successes / n
    z2 = z * z
    denominator = 1.0 + z2 / n
    centre = (p + z2 / (2 * n)) / denominator
    half = z / denominator * math.sqrt(p * (1.0 - p) / n + z2 / (4 * n * n))
    low = 0.0 if successes == 0 else max(0.0, centre - half)
    high = 1.0 if successes == n else min(1.0, centre + half)
    return low, high


def _mean_or_none(values: Iterable[float | None]) -> float | None:
    data = [float(v) for v in values if v is not None]
    return float(np.mean(data)) if data else None


def episode_record(metrics: dict[str, Any]) -> dict[str, Any]:
    """One ``per_episode`` entry from a task's ``info["episode"]`` metrics (JSON-ready types)."""
    paths = metrics["path_length_m"]
    path = float(np.mean(paths)) if np.ndim(paths) else float(paths)
    capture = metrics["capture_time_s"]
    formation = metrics["formation_time_s"]
    return {
        "seed": int(metrics["seed"]),
        "outcome": str(metrics["outcome"]),
        "success": bool(metrics["success"]),
        "capture_time_s": None if capture is None else float(capture),
        "formation_time_s": None if formation is None else float(formation),
        "path_length_m": path,
        "steps": int(metrics["steps"]),
    }


def summarize(records: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """The Eval JSON's summary keys (:data:`SUMMARY_KEYS`) from ``per_episode`` records."""
    n = len(records)
    if n == 0:
        raise ValueError("cannot summarize zero episodes")
    successes = sum(bool(r["success"]) for r in records)
    low, high = wilson_interval(successes, n)
    summary: dict[str, Any] = {
        "episodes": n,
        "success_rate": successes / n,
        "success_rate_ci95": [low, high],
        "capture_time_s": _mean_or_none(r["capture_time_s"] for r in records if r["success"]),
        "formation_time_s": _mean_or_none(r["formation_time_s"] for r in records),
        "path_length_m": float(np.mean([r["path_length_m"] for r in records])),
    }
    for key, outcome in RATE_OUTCOMES.items():
        summary[key] = sum(r["outcome"] == outcome for r in records) / n
    return summary


# -- running ---------------------------------------------------------------------------------


def run_episode(
    task: SiegeTask, policy: Policy, seed: int, on_step: Callable[[], None] | None = None
) -> dict[str, Any]:
    """Play episode ``seed`` on ``task`` with ``policy``; returns the task's episode metrics.

    ``on_step`` (if given) is called after the reset and after every step, e.g. to record frames.
    """
    policy.reset()
    observation, _ = task.reset(seed)
    shape = (task.n, 2)
    if on_step is not None:
        on_step()
    while True:
        commands = np.asarray(policy.commands(task.state(), observation), dtype=float)
        if commands.shape != shape:
            raise ValueError(
                f"the policy returned commands of shape {commands.shape}, expected {shape}"
            )
        result = task.step(commands)
        observation = result.observation
        if on_step is not None:
            on_step()
        if result.terminated or result.truncated:
            return result.info["episode"]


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
    if task_config.scenarios not in BUILTIN_SCENARIOS:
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
) -> EvalResult:
    """Run one episode per seed on a single :class:`SiegeTask` (reset per episode).

    ``policy`` is a :class:`Policy` or a name/path for :func:`resolve_policy`. The progress bar is
    shown only when ``progress`` is true and stderr is a terminal.
    """
    from tqdm import tqdm

    seeds = [int(s) for s in seeds]
    if not seeds:
        raise ValueError("evaluate needs at least one seed")
    if isinstance(policy, str | os.PathLike):
        policy_name = policy_name or os.fspath(policy)
        policy = resolve_policy(policy, task_config)
    policy_name = policy_name or type(policy).__name__
    task = SiegeTask(task_config, backend)
    records: list[dict[str, Any]] = []
    successes = 0
    with tqdm(
        seeds, desc=f"eval {policy_name}", unit="ep", disable=None if progress else True
    ) as bar:
        for seed in bar:
            record = episode_record(run_episode(task, policy, seed))
            records.append(record)
            successes += record["success"]
            bar.set_postfix(success=f"{successes}/{len(records)}", refresh=False)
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
