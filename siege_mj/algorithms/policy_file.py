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

The JSON's ``signature`` (:func:`siege_mj.files.file_signature`) covers the weights and every other
key of the JSON, so a file edited after it was written (an ``action_space`` widened to [-100, 100]
ran at 17 % success instead of 100 %) is refused by name; every field is then checked against its
range and reason (:data:`BOX_BOUNDS`, the rules of :mod:`siege_mj.config`). Files of the unsigned
format ``siege_mj.policy/1`` are refused with the command that signs them after a look
(``python scripts/ship_checkpoint.py --resign FILE.policy.pt``; docs/decisions.md).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import zipfile
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from siege_mj import algorithms
from siege_mj.config import (
    TASK_BOUNDS,
    Bound,
    ConfigError,
    check_choice,
    check_fields,
    from_mapping,
)
from siege_mj.files import SIGNATURE_KEY, file_signature, sha256_file, sign, write_json_atomic
from siege_mj.task import observations, rewards

if TYPE_CHECKING:
    from siege_mj.config import TaskConfig, TrainConfig

FORMAT = "siege_mj.policy/2"  # /2: the JSON is signed with the weights (``signature``)
UNSIGNED_FORMATS = ("siege_mj.policy/1",)
RESIGN_COMMAND = "python scripts/ship_checkpoint.py --resign"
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
    with np.errstate(over="raise"):  # a bound beyond the dtype (1e300 as float32) is not inf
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
    return weights, write_json_atomic(metadata_path(weights), sign(weights, metadata))


def check_signed(
    weights: Path, path: Path, metadata: Any, formats: tuple[str, ...], unsigned: tuple[str, ...]
) -> None:
    """Refuse, naming the file, a JSON of another format, an unsigned one, or one whose weights'
    checksum or signature (:func:`siege_mj.files.file_signature`) does not match.

    Shared by the policy files and the shared-actor files (``siege_mj/evaluation/shared.py``); the
    error is a :class:`PolicyFileError`, which the callers rename."""
    if not isinstance(metadata, dict):
        raise PolicyFileError(f"{path}: not a {formats[0]} description (not a JSON object)")
    found = metadata.get("format")
    if found in unsigned:
        raise PolicyFileError(
            f"{path}: format {found!r} is unsigned (its JSON is not covered by a checksum); if "
            f"you trust the file, check its fields and sign it: {RESIGN_COMMAND} {weights}"
        )
    if found not in formats:
        raise PolicyFileError(f"{path}: 'format' must be {formats[0]!r}, got {_short(found)}")
    if not weights.is_file():
        raise PolicyFileError(f"{weights}: not found")
    if sha256_file(weights) != metadata.get("weights_sha256"):
        raise PolicyFileError(f"{weights}: does not match the checksum in {path.name}")
    recorded = metadata.get(SIGNATURE_KEY)
    if not isinstance(recorded, str):
        raise PolicyFileError(f"{path}: 'signature' must be a JSON string, got {_short(recorded)}")
    try:
        expected = file_signature(weights, metadata)
    except ValueError as err:  # NaN or Infinity, which Python's json reads but JSON has not
        raise PolicyFileError(f"{path}: not valid JSON ({err})") from None
    if recorded != expected:
        raise PolicyFileError(
            f"{path}: 'signature' does not match {weights.name} and this JSON: the file was "
            f"edited or damaged after it was written (if you changed it on purpose, check it and "
            f"re-sign it: {RESIGN_COMMAND} {weights})"
        )


def read_json(path: Path, error: type[ValueError]) -> Any:
    """The JSON value of ``path``, or ``error`` naming the file."""
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, RecursionError) as err:
        raise error(f"{path}: missing or unreadable ({err})") from None


def read_metadata(weights: Path, *, verify: bool = True) -> dict[str, Any]:
    """The JSON beside ``weights``, checked for format, signature and every field's type and range
    (``verify=False`` skips the signature, for :func:`resign`)."""
    path = metadata_path(weights)
    metadata = read_json(path, PolicyFileError)
    if verify:
        check_signed(weights, path, metadata, (FORMAT,), UNSIGNED_FORMATS)
    check_policy_fields(path, metadata)
    return metadata


def resign(weights: Path) -> Path:
    """Sign the JSON of ``weights`` (an unsigned ``/1`` file or an edited one) after checking its
    weights' checksum and every field; the weights' bytes are left as they are."""
    path = metadata_path(weights)
    metadata = read_json(path, PolicyFileError)
    if not isinstance(metadata, dict) or metadata.get("format") not in (FORMAT, *UNSIGNED_FORMATS):
        raise PolicyFileError(f"{path}: not a {FORMAT} policy description")
    if not weights.is_file():
        raise PolicyFileError(f"{weights}: not found")
    if sha256_file(weights) != metadata.get("weights_sha256"):
        raise PolicyFileError(f"{weights}: does not match the checksum in {path.name}")
    metadata["format"] = FORMAT
    check_policy_fields(path, metadata)
    return write_json_atomic(path, sign(weights, metadata))


# -- the fields of NAME.policy.json: types, ranges and reasons, as the configs' ------------------

_HEX64 = frozenset("0123456789abcdef")
BOX_BOUNDS = {
    "shape": Bound(1, 65_536, "the length of an observation or action vector"),
    # the env's bounds: observations within the arena's distances, actions in [-1, 1]
    "low": Bound(-1e6, 1e6, "a finite bound of a policy's space"),
    "high": Bound(-1e6, 1e6, "a finite bound of a policy's space"),
}
BOX_DTYPES = ("float32", "float64")


@dataclasses.dataclass(frozen=True)
class BoxFields:
    """An ``observation_space`` or ``action_space`` entry of a policy JSON."""

    shape: tuple[int, ...]
    dtype: str
    low: tuple[float, ...]
    high: tuple[float, ...]

    def __post_init__(self) -> None:
        check_fields(self, "space", BOX_BOUNDS)
        check_choice("space", "dtype", self.dtype, BOX_DTYPES)
        if len(self.shape) != 1:
            raise ConfigError(f"space.shape must list one length, got {list(self.shape)}")
        for name in ("low", "high"):
            if len(getattr(self, name)) != self.shape[0]:
                raise ConfigError(
                    f"space.{name} must list shape[0] = {self.shape[0]} values, got "
                    f"{len(getattr(self, name))}"
                )
        if not all(lo <= hi for lo, hi in zip(self.low, self.high, strict=True)):
            raise ConfigError("space.low must be <= space.high value by value")


@dataclasses.dataclass(frozen=True)
class TrainedOn:
    """The ``trained_on`` entry of a policy JSON: what the evaluation checks the task against."""

    observation: str
    n_pursuers: int
    reward: str

    def __post_init__(self) -> None:
        check_fields(self, "trained_on", {"n_pursuers": TASK_BOUNDS["n_pursuers"]})
        check_choice("trained_on", "observation", self.observation, observations.names())
        check_choice("trained_on", "reward", self.reward, rewards.names())


def check_hex_digest(path: Path, key: str, value: object) -> None:
    """``value`` must be a sha256 as 64 lowercase hex digits."""
    if not (isinstance(value, str) and len(value) == 64 and set(value) <= _HEX64):
        raise PolicyFileError(
            f"{path}: {key!r} must be a sha256 (64 lowercase hex digits), got {_short(value)}"
        )


def check_policy_fields(path: Path, metadata: dict[str, Any]) -> None:
    """Every field of a policy JSON: its JSON type, and its range and reason where it has one."""
    for key, kind in _REQUIRED.items():
        if not isinstance(metadata.get(key), kind):
            raise PolicyFileError(
                f"{path}: {key!r} must be a JSON {_JSON_NAMES[kind]}, got {_short(metadata.get(key))}"
            )
    unknown = sorted(set(metadata) - set(_KNOWN))
    if unknown:
        raise PolicyFileError(
            f"{path}: unknown key {unknown[0]!r} (known keys: {', '.join(sorted(_KNOWN))})"
        )
    check_hex_digest(path, "weights_sha256", metadata.get("weights_sha256"))
    if metadata.get("contents", "actor") != "actor":
        raise PolicyFileError(
            f"{path}: 'contents' must be 'actor', got {_short(metadata['contents'])}"
        )
    try:
        boxes = {key: from_mapping(BoxFields, metadata[key], key) for key in _SPACES}
        from_mapping(TrainedOn, metadata["trained_on"], "trained_on")
    except ConfigError as err:
        raise PolicyFileError(f"{path}: {err}".replace(": space.", ".")) from None
    action = boxes["action_space"]
    if set(action.low) != {-1.0} or set(action.high) != {1.0}:
        # the env's actions (siege_mj.sim.dynamics.DifferentialDrive.actions_to_commands); the policy's output is scaled
        # from this box, so a wider one drives the robots with clipped, wrong commands
        raise PolicyFileError(
            f"{path}: action_space must be [-1, 1] in every value (the env's action space), got "
            f"low {_short(list(action.low))}, high {_short(list(action.high))}"
        )


# The fields a rebuild and its checks (evaluation/policies.py) read; a hand-edited or truncated
# JSON without them would otherwise raise KeyError or TypeError deep inside SB3.
_REQUIRED: dict[str, type] = {
    "algorithm": str,
    "policy_options": dict,
    "policy_kwargs": dict,
    "observation_space": dict,
    "action_space": dict,
    "trained_on": dict,
}
_JSON_NAMES = {str: "string", dict: "object", int: "integer"}
_SPACES = ("observation_space", "action_space")
# Also recorded, and covered by the signature: the rest of what save_policy_file writes.
_KNOWN = (
    *_REQUIRED,
    "format",
    "policy_class",
    "contents",
    "weights",
    "weights_sha256",
    "source",
    "command",
    "versions",
    SIGNATURE_KEY,
)


def one_line(err: BaseException, limit: int = 300) -> str:
    """An exception's message on one line (torch's span several), cut at ``limit`` characters."""
    text = " ".join(str(err).split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _short(value: object) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _check_widths(where: str, options: dict[str, Any], state: dict[str, Any]) -> None:
    """Every ``net_arch`` width must be an integer no larger than the weights' largest dimension.

    A legitimate width is some tensor's dimension; checking before the rebuild keeps a typo such as
    ``[1000000000]`` from allocating gigabytes (or being killed for memory) before the mismatch shows.
    """
    largest = max((max(t.shape, default=1) for t in state.values()), default=0)
    arch = options.get("net_arch")
    if arch is None:
        return
    # SB3 takes one list for actor and critic, or {"pi": [...], "qf": [...]} (attn_sac's kwargs)
    lists = list(arch.values()) if isinstance(arch, dict) else [arch]
    if not all(
        isinstance(widths, list)
        and all(
            isinstance(w, int) and not isinstance(w, bool) and 1 <= w <= largest for w in widths
        )
        for widths in lists
    ):
        raise PolicyFileError(
            f"{where}.net_arch must list layer widths in [1, {largest}] (the weights' largest "
            f"dimension), got {_short(arch)}"
        )


def load_policy_file(weights: Path) -> tuple[Any, dict[str, Any]]:
    """(the rebuilt SB3 policy in eval mode, its metadata) of ``NAME.policy.pt``.

    The policy class comes from the registry entry the JSON names, the constructor kwargs from the
    JSON; the weights load strictly (every actor parameter, nothing else).
    """
    import torch

    metadata = read_metadata(weights)
    path = metadata_path(weights)
    try:
        algorithm = algorithms.get(metadata["algorithm"])
    except algorithms.UnknownAlgorithmError as err:
        raise PolicyFileError(f"{path}: {err}") from None
    try:
        state = torch.load(weights, map_location="cpu", weights_only=True)
    except Exception as err:  # torch raises several kinds on a corrupt file
        raise PolicyFileError(
            f"{weights}: cannot load the actor weights ({one_line(err)})"
        ) from None
    if not isinstance(state, dict) or not all(isinstance(t, torch.Tensor) for t in state.values()):
        raise PolicyFileError(f"{weights}: not a state dict of tensors")
    _check_widths(f"{path}: policy_options", metadata["policy_options"], state)
    _check_widths(f"{path}: policy_kwargs", metadata["policy_kwargs"], state)
    spaces = {}
    for key in ("observation_space", "action_space"):
        try:
            spaces[key] = _box(metadata[key])
        except (KeyError, TypeError, ValueError, ArithmeticError, AssertionError) as err:
            raise PolicyFileError(f"{path}: {key!r} is not a valid Box ({err!r})") from None
    # The options and kwargs are JSON values of any shape: the registry's policy_spec and SB3's
    # constructor reject wrong ones with whatever error they raise, named here as the file's fault.
    try:
        policy_class, _ = algorithm.policy_spec(metadata["policy_options"])
        policy = policy_class(
            spaces["observation_space"],
            spaces["action_space"],
            lambda _progress: 0.0,  # optimizers are built but never step: the policy only acts
            **metadata["policy_kwargs"],
        )
    except (KeyError, TypeError, ValueError, AttributeError, AssertionError, RuntimeError) as err:
        raise PolicyFileError(
            f"{path}: policy_options/policy_kwargs do not build a {metadata['algorithm']} policy "
            f"({type(err).__name__}: {one_line(err)})"
        ) from None
    try:
        policy.actor.load_state_dict(state)
    except Exception as err:  # missing, unexpected or mis-shaped tensors
        raise PolicyFileError(
            f"{weights}: cannot load the actor weights ({one_line(err)})"
        ) from None
    policy.set_training_mode(False)
    return policy, metadata
