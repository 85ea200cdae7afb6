"""The algorithm registry: every learned algorithm, by name, and how to build, load and rebuild it.

Each algorithm is one module here that calls :func:`register` on import (``attn_sac``, ``sac``,
``td3``, ``team_ppo``, ``team_sac``, ``mappo``); this package imports them once, below. Adding an
algorithm is one module, its import line below and its ``baselines/NAME.toml``; it declares its
training loop, its ``[train]`` settings (a frozen ``Config`` with their bounds, composed from
:mod:`siege_mj.algorithms.hyperparameters`) and what its runs count as a step. Training
(:mod:`siege_mj.training.run`), checkpoint loading (:mod:`siege_mj.evaluation.policies`), the
bench's default list and the ``train`` command's choices all read the registry instead of
spelling out names.

SB3 and torch are imported inside the functions an :class:`Algorithm` holds, so importing the
registry (e.g. for ``siege-mj --help``) stays cheap.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from siege_mj.config import ALGORITHM_CONFIGS, AlgorithmConfig, ConfigError

if TYPE_CHECKING:
    from siege_mj.config import TaskConfig, TrainConfig

# baselines/ of a source checkout: the hyperparameter file behind each shipped checkpoint.
BASELINES_DIR = Path(__file__).resolve().parents[2] / "baselines"


class UnknownAlgorithmError(ConfigError, KeyError):
    """No algorithm of that name is registered; the message lists the registered ones."""

    def __str__(self) -> str:  # KeyError would repr() the message
        return str(self.args[0]) if self.args else ""


@dataclasses.dataclass(frozen=True)
class Algorithm:
    """One learned algorithm.

    - ``config``: its ``[train]`` settings, a frozen :class:`~siege_mj.config.AlgorithmConfig`
      whose fields are the keys it takes (``train.hp`` of a run);
    - ``model_class()``: the SB3 algorithm class whose ``load`` reads its training checkpoints;
    - ``policy_options(train, task)``: JSON-native options that fix the policy network (net_arch,
      ...), recorded in a policy-only file (:mod:`siege_mj.algorithms.policy_file`);
    - ``policy_spec(options)``: the SB3 policy class and its constructor kwargs for those options,
      shared by training and by rebuilding a shipped policy, so the two cannot drift apart;
    - ``model_kwargs(train, vec_env)``: the algorithm's own constructor arguments (entropy
      coefficient, exploration noise, ...), beside the ones every off-policy algorithm takes
      (:func:`off_policy_kwargs`);
    - ``baseline_config``: ``baselines/NAME.toml``, the default ``siege-mj train NAME`` config;
    - ``loop``: the name of the training loop that trains it, a run class of
      :mod:`siege_mj.training` registered under that name (training sits above this registry and
      registers its loops itself); the default, ``off_policy``, is the SB3 run on whole-team envs
      that writes SB3 policy files. Another loop makes ``build`` and ``model_kwargs`` its business;
    - ``step_unit``: what its runs count as a step; ``team``: whether it trains one shared
      per-agent actor (its runs export ``.agent.pt`` files).
    """

    name: str
    summary: str
    config: type[AlgorithmConfig]
    model_class: Callable[[], type]
    policy_options: Callable[[TrainConfig, TaskConfig], dict[str, Any]]
    policy_spec: Callable[[Mapping[str, Any]], tuple[type, dict[str, Any]]]
    model_kwargs: Callable[[TrainConfig, Any], dict[str, Any]] = lambda train, vec_env: {}
    baseline_config: Path | None = None
    loop: str = "off_policy"
    step_unit: str = "env-steps"
    team: bool = False

    def build(
        self,
        train: TrainConfig,
        task: TaskConfig,
        vec_env: Any,
        seed: int,
        tensorboard_dir: Path | None,
    ) -> Any:
        """A fresh SB3 model for a run of ``train`` on ``task``."""
        policy_class, policy_kwargs = self.policy_spec(self.policy_options(train, task))
        return self.model_class()(
            policy_class,
            vec_env,
            policy_kwargs=policy_kwargs,
            **self.model_kwargs(train, vec_env),
            **off_policy_kwargs(train, seed, tensorboard_dir),
        )


_REGISTRY: dict[str, Algorithm] = {}


def register(algorithm: Algorithm) -> Algorithm:
    """Add ``algorithm`` under its name; a second algorithm with a taken name is an error."""
    if algorithm.name in _REGISTRY and _REGISTRY[algorithm.name] is not algorithm:
        raise ValueError(f"algorithm {algorithm.name!r} is already registered")
    _REGISTRY[algorithm.name] = algorithm
    ALGORITHM_CONFIGS[algorithm.name] = algorithm.config  # what TrainConfig reads [train] with
    return algorithm


def get(name: str) -> Algorithm:
    """The registered algorithm ``name``; :class:`UnknownAlgorithmError` lists the known names."""
    try:
        return _REGISTRY[name]
    except KeyError:
        raise UnknownAlgorithmError(
            f"unknown algorithm {name!r}: expected one of {', '.join(names())}"
        ) from None


def names() -> tuple[str, ...]:
    """Registered algorithm names, in registration order (the bench's report order)."""
    return tuple(_REGISTRY)


def team_sizes(train: TrainConfig, task: TaskConfig) -> tuple[int, ...]:
    """The team sizes a run trains on: a team algorithm's ``[train] team_sizes``, or the task's
    ``n_pursuers``."""
    return getattr(train.hp, "team_sizes", ()) or (task.n_pursuers,)


def off_policy_kwargs(
    train: TrainConfig, seed: int, tensorboard_dir: Path | None
) -> dict[str, Any]:
    """Keyword arguments every SB3 off-policy algorithm here takes from ``[train]``
    (:class:`~siege_mj.algorithms.hyperparameters.OffPolicy`)."""
    hp = train.hp
    return {
        "learning_rate": hp.learning_rate,
        "buffer_size": hp.buffer_size,
        "batch_size": hp.batch_size,
        "gamma": hp.gamma,
        "tau": hp.tau,
        "train_freq": hp.train_freq,
        "gradient_steps": hp.gradient_steps,
        "learning_starts": hp.learning_starts,
        "seed": seed,
        "verbose": 0,
        "device": "cpu",
        "tensorboard_log": str(tensorboard_dir) if tensorboard_dir else None,
    }


def sb3_class(name: str) -> Callable[[], type]:
    """``model_class`` of an algorithm stable-baselines3 ships (imported when first needed)."""

    def model_class() -> type:
        import stable_baselines3

        return getattr(stable_baselines3, name)

    return model_class


def mlp_options(train: TrainConfig, task: TaskConfig) -> dict[str, Any]:
    """``policy_options`` of an MLP policy: the ``[train] net_arch`` widths."""
    return {"net_arch": list(train.hp.net_arch)}


def baseline_path(name: str) -> Path | None:
    """``baselines/NAME.toml`` if the source checkout has it (an installed wheel does not)."""
    path = BASELINES_DIR / f"{name}.toml"
    return path if path.exists() else None


# The built-in algorithms, imported after the names they use are defined; order = report order.
from siege_mj.algorithms import attn_sac, sac, td3, team_ppo, team_sac  # noqa: E402, I001
from siege_mj.algorithms import mappo  # noqa: E402  (after team_ppo, whose network it shares)

__all__ = [
    "Algorithm",
    "UnknownAlgorithmError",
    "attn_sac",
    "baseline_path",
    "get",
    "mappo",
    "mlp_options",
    "names",
    "off_policy_kwargs",
    "register",
    "sac",
    "sb3_class",
    "td3",
    "team_ppo",
    "team_sac",
    "team_sizes",
]
