"""Policy-only checkpoints: ``NAME.policy.pt`` (actor weights) beside ``NAME.policy.json``.

A training checkpoint (SB3 ``.zip``) pickles the whole algorithm: optimizer states, entropy
coefficient, hyperparameters. Acting needs only ``policy.predict(obs, deterministic=True)``, which
runs the actor alone (SAC: tanh of the Gaussian mean; TD3: the deterministic actor), so the shipped
file holds ``policy.actor.state_dict()`` and nothing else. It is read with
``torch.load(..., weights_only=True)``: no pickled code runs.

``NAME.policy.json`` says how to rebuild the policy around those weights: the registry's algorithm
name and policy options (:class:`siege_mj.algorithms.Algorithm`), the exact constructor kwargs,
the observation and action spaces, what the policy was trained on, the source checkpoint's sha256
and the command that wrote the files. The critic of a rebuilt policy keeps its random
initialisation: these files are for acting, not for further training.
"""

from __future__ import annotations

import hashlib
import json
import zipfile
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from siege_mj import algorithms
from siege_mj.files import sha256_file, write_json_atomic

if TYPE_CHECKING:
    from siege_mj.config import TaskConfig, TrainConfig

FORMAT = "siege_mj.policy/1"
WEIGHTS_SUFFIX = ".policy.pt"
METADATA_SUFFIX = ".policy.json"


class PolicyFileError(ValueError):
    """A policy-only file is missing, inconsistent or corrupt; the message names the file."""


def zip_policy_sha256(model_zip: Path) -> str:
    """sha256 of the policy weights (``policy.pth``) inside an SB3 zip: the same for two zips of
    the same network, whatever else (optimizer state, counters) they hold."""
    with zipfile.ZipFile(model_zip) as archive:
        return hashlib.sha256(archive.read("policy.pth")).hexdigest()


def metadata_path(weights: Path) -> Path:
    """``NAME.policy.json`` beside ``NAME.policy.pt``."""
    return weights.with_name(weights.name.removesuffix(WEIGHTS_SUFFIX) + METADATA_SUFFIX)


def _box_json(space: Any) -> dict[str, Any]:
    return {
        "shape": list(space.shape),
        "dtype": str(space.dtype),
        "low": [float(v) for v in np.asarray(space.low).ravel()],
        "high": [float(v) for v in np.asarray(space.high).ravel()],
    }


def _box(entry: dict[str, Any]) -> Any:
    from gymnasium import spaces

    dtype = np.dtype(entry["dtype"])
    shape = tuple(entry["shape"])
    low = np.asarray(entry["low"], dtype=dtype).reshape(shape)
    high = np.asarray(entry["high"], dtype=dtype).reshape(shape)
    return spaces.Box(low=low, high=high, shape=shape, dtype=dtype)


def save_policy_file(
    model: Any,
    train: TrainConfig,
    task: TaskConfig,
    weights: Path,
    source: dict[str, Any],
    command: str,
) -> tuple[Path, Path]:
    """Write ``model``'s actor weights to ``weights`` (``NAME.policy.pt``) and its JSON beside it.

    ``train`` and ``task`` are the run's configuration (its ``config.toml``); ``source`` describes
    the checkpoint the model came from (``file``, ``sha256``); ``command`` is recorded as given.
    """
    import stable_baselines3
    import torch

    if not weights.name.endswith(WEIGHTS_SUFFIX):
        raise PolicyFileError(f"{weights}: a policy file's name ends in {WEIGHTS_SUFFIX}")
    algorithm = algorithms.get(train.algo)
    options = algorithm.policy_options(train, task)
    policy_class, _ = algorithm.policy_spec(options)
    if type(model.policy) is not policy_class:
        raise PolicyFileError(
            f"{source.get('file')}: the model's policy is {type(model.policy).__name__}, but "
            f"{train.algo} with {options} builds {policy_class.__name__}"
        )
    weights.parent.mkdir(parents=True, exist_ok=True)
    torch.save(model.policy.actor.state_dict(), weights)
    metadata = {
        "format": FORMAT,
        "algorithm": train.algo,
        "policy_class": f"{policy_class.__module__}.{policy_class.__qualname__}",
        "policy_options": options,
        # What SB3 constructed the policy with (SB3 adds e.g. use_sde): the rebuild passes these.
        "policy_kwargs": json.loads(json.dumps(model.policy_kwargs)),
        "contents": "actor",
        "weights": weights.name,
        "weights_sha256": sha256_file(weights),
        "observation_space": _box_json(model.observation_space),
        "action_space": _box_json(model.action_space),
        "trained_on": {
            "observation": task.observation,
            "n_pursuers": task.n_pursuers,
            "reward": task.reward.kind,
        },
        "source": source,
        "command": command,
        "versions": {
            "stable_baselines3": stable_baselines3.__version__,
            "torch": torch.__version__.split("+")[0],
        },
    }
    return weights, write_json_atomic(metadata_path(weights), metadata)


def read_metadata(weights: Path) -> dict[str, Any]:
    """The JSON beside ``weights``, checked for format and the weights' checksum."""
    path = metadata_path(weights)
    try:
        metadata = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as err:
        raise PolicyFileError(f"{path}: missing or unreadable ({err})") from None
    if not isinstance(metadata, dict) or metadata.get("format") != FORMAT:
        raise PolicyFileError(f"{path}: not a {FORMAT} policy description")
    if not weights.is_file():
        raise PolicyFileError(f"{weights}: not found")
    if sha256_file(weights) != metadata.get("weights_sha256"):
        raise PolicyFileError(f"{weights}: does not match the checksum in {path.name}")
    return metadata


def load_policy_file(weights: Path) -> tuple[Any, dict[str, Any]]:
    """(the rebuilt SB3 policy in eval mode, its metadata) of ``NAME.policy.pt``.

    The policy class comes from the registry entry the JSON names, the constructor kwargs from the
    JSON; the weights load strictly (every actor parameter, nothing else).
    """
    import torch

    metadata = read_metadata(weights)
    try:
        algorithm = algorithms.get(metadata["algorithm"])
    except algorithms.UnknownAlgorithmError as err:
        raise PolicyFileError(f"{metadata_path(weights)}: {err}") from None
    policy_class, _ = algorithm.policy_spec(metadata["policy_options"])
    policy = policy_class(
        _box(metadata["observation_space"]),
        _box(metadata["action_space"]),
        lambda _progress: 0.0,  # optimizers are built but never step: the policy only acts
        **metadata["policy_kwargs"],
    )
    try:
        state = torch.load(weights, map_location="cpu", weights_only=True)
        policy.actor.load_state_dict(state)
    except Exception as err:  # torch raises several kinds on a corrupt or mismatched file
        raise PolicyFileError(f"{weights}: cannot load the actor weights ({err})") from None
    policy.set_training_mode(False)
    return policy, metadata
