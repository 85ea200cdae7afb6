"""Files of shared per-agent actors (``NAME.agent.pt`` + ``NAME.agent.json``), which
:func:`siege_mj.evaluation.policies.resolve_policy` loads as an ``AgentPolicy`` for any team size.

The ``.pt`` holds the :class:`~siege_mj.policies.ego_set.SharedActor`'s ``state_dict``, read with
``torch.load(weights_only=True)`` (no pickled code runs); the JSON holds the actor's options, its
sha256, what it was trained on, the command that wrote it and a ``signature`` over the weights and
every other key (:func:`siege_mj.files.file_signature`): a file edited after it was written is
refused by name, and so is the unsigned format ``siege_mj.agent_actor/1`` (``python
scripts/ship_checkpoint.py --resign FILE.agent.pt`` signs one after a look). Every field of
``actor`` is checked against its range and reason (:data:`ACTOR_BOUNDS`, the rules of
:mod:`siege_mj.config`) before a network is built.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

from siege_mj.algorithms.hyperparameters import LAYER_WIDTH, SAFETY_HORIZON
from siege_mj.config import (
    VEHICLE_BOUNDS,
    Bound,
    ConfigError,
    check_choice,
    check_fields,
    from_mapping,
)
from siege_mj.files import SIGNATURE_KEY, sha256_file, sign, write_json_atomic

if TYPE_CHECKING:
    from siege_mj.config import TaskConfig

FORMAT = "siege_mj.agent_actor/2"  # /2: the JSON is signed with the weights (``signature``)
UNSIGNED_FORMATS = ("siege_mj.agent_actor/1",)
WEIGHTS_SUFFIX = ".agent.pt"
METADATA_SUFFIX = ".agent.json"


class AgentFileError(ValueError):
    """A shared-actor file is missing, inconsistent or corrupt; the message names the file."""


def metadata_path(weights: Path) -> Path:
    return weights.with_name(weights.name.removesuffix(WEIGHTS_SUFFIX) + METADATA_SUFFIX)


_WIDTH = LAYER_WIDTH
_BLOCK = Bound(1, 1024, "values of one block of the ego observation")
ACTOR_BOUNDS = {
    "own_features": _BLOCK,
    "mate_features": _BLOCK,
    "embedding": _WIDTH,
    "hidden": _WIDTH,
}
SAFETY_BOUNDS = {
    # > 0: a layer of 0 m is no layer (the file then has no "safety")
    "keep_distance_m": Bound(0.0, 10.0, "a distance between vehicles", "m", low_open=True),
    "horizon_s": SAFETY_HORIZON,
    "max_speed_mps": VEHICLE_BOUNDS["max_speed_mps"],
    "own_features": _BLOCK,
    "mate_features": _BLOCK,
}


@dataclasses.dataclass(frozen=True)
class SafetyFields:
    """``actor.safety`` of an agent JSON: :class:`siege_mj.policies.safety.SafetyLayer`'s fields."""

    keep_distance_m: float
    horizon_s: float
    max_speed_mps: float
    own_features: int = 7
    mate_features: int = 8

    def __post_init__(self) -> None:
        check_fields(self, "actor.safety", SAFETY_BOUNDS)


@dataclasses.dataclass(frozen=True)
class ActorFields:
    """``actor`` of an agent JSON: :class:`siege_mj.policies.ego_set.SharedActor`'s options
    (``squash`` and ``safety`` may be left out: team_bc's file predates them)."""

    own_features: int
    mate_features: int
    embedding: int
    hidden: int
    squash: str = "tanh"

    def __post_init__(self) -> None:
        check_fields(self, "actor", ACTOR_BOUNDS)
        check_choice("actor", "squash", self.squash, ("tanh", "clip"))


def check_agent_fields(path: Path, metadata: dict[str, Any]) -> dict[str, Any]:
    """The ``actor`` options of an agent JSON, every field checked (errors name file and key)."""
    from siege_mj.algorithms.policy_file import check_hex_digest

    unknown = sorted(set(metadata) - set(_KNOWN))
    if unknown:
        raise AgentFileError(
            f"{path}: unknown key {unknown[0]!r} (known keys: {', '.join(sorted(_KNOWN))})"
        )
    for key, kind, name in _TOP_LEVEL:
        if not isinstance(metadata.get(key), kind):
            raise AgentFileError(
                f"{path}: {key!r} must be a JSON {name}, got {_short(metadata.get(key))}"
            )
    try:
        check_hex_digest(path, "weights_sha256", metadata["weights_sha256"])
    except ValueError as err:
        raise AgentFileError(str(err)) from None
    options = dict(metadata["actor"])
    safety = options.pop("safety", None)
    try:
        actor = from_mapping(ActorFields, options, "actor")
        if safety is not None:
            layer = from_mapping(SafetyFields, safety, "actor.safety")
            for key in ("own_features", "mate_features"):
                if getattr(layer, key) != getattr(actor, key):
                    raise ConfigError(
                        f"actor.safety.{key} must equal actor.{key} ({getattr(actor, key)}): the "
                        f"layer reads the actor's observation, got {getattr(layer, key)}"
                    )
    except ConfigError as err:
        text = str(err).replace("actor.safety: actor.safety.", "actor.safety.")
        text = text.replace("actor: actor.", "actor.")
        raise AgentFileError(f"{path}: {text}") from None
    return metadata["actor"]


_TOP_LEVEL = (
    ("actor", dict, "object"),
    ("weights_sha256", str, "string"),
    ("trained_on", dict, "object"),
    ("command", str, "string"),
)
_KNOWN = ("format", *(key for key, _, _ in _TOP_LEVEL), SIGNATURE_KEY)


def _short(value: object) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def check_actor_task(weights: Path, actor: Any, task: TaskConfig) -> None:
    """Refuse an actor whose safety layer can never let ``task``'s team capture.

    The n pursuers of a capture stand in the band at most ``capture.d_max_m`` from the target, so
    two neighbours are at most 2 d_max sin(pi / n) apart (all spaced 360/n degrees); a layer that
    keeps teammates at least that far apart holds them out of every capture (a keep distance of
    1e300 m ended every episode too_far).
    """
    layer = getattr(actor, "safety", None)
    if layer is None:
        return
    n = task.n_pursuers
    widest = 2 * task.capture.d_max_m * math.sin(math.pi / n)
    if not layer.keep_distance_m < widest:
        raise AgentFileError(
            f"{metadata_path(weights)}: actor.safety.keep_distance_m = {layer.keep_distance_m!r} m "
            f"must be < {widest:.4g} m, the widest spacing of {n} pursuers in the capture band "
            f"(2 x capture.d_max_m x sin(180 deg / {n})): the layer would hold the team out of "
            "every capture"
        )


def save_agent_actor(
    stem: str | Path, actor: Any, trained_on: dict[str, Any], command: str
) -> Path:
    """Write ``STEM.agent.pt`` and ``STEM.agent.json``; returns the weights' path."""
    import torch as th

    weights = Path(f"{stem}{WEIGHTS_SUFFIX}")
    weights.parent.mkdir(parents=True, exist_ok=True)
    tmp = weights.with_name(f".{weights.name}.tmp")
    th.save(actor.state_dict(), tmp)
    tmp.replace(weights)
    metadata = {
        "format": FORMAT,
        "actor": actor.options(),
        "weights_sha256": sha256_file(weights),
        "trained_on": trained_on,
        "command": command,
    }
    write_json_atomic(metadata_path(weights), sign(weights, metadata))
    return weights


def resign(weights: str | Path) -> Path:
    """Sign the JSON of ``weights`` (an unsigned ``/1`` file or an edited one) after checking its
    weights' checksum and every field; the weights' bytes are left as they are."""
    from siege_mj.algorithms.policy_file import PolicyFileError, read_json

    weights = Path(weights)
    path = metadata_path(weights)
    try:
        metadata = read_json(path, PolicyFileError)
    except PolicyFileError as err:
        raise AgentFileError(str(err)) from None
    if not isinstance(metadata, dict) or metadata.get("format") not in (FORMAT, *UNSIGNED_FORMATS):
        raise AgentFileError(f"{path}: not a {FORMAT} description")
    if not weights.is_file():
        raise AgentFileError(f"{weights}: not found")
    if sha256_file(weights) != metadata.get("weights_sha256"):
        raise AgentFileError(f"{weights}: does not match the checksum in {path.name}")
    metadata["format"] = FORMAT
    check_agent_fields(path, metadata)
    return write_json_atomic(path, sign(weights, metadata))


def load_agent_actor(weights: str | Path) -> tuple[Any, dict[str, Any]]:
    """(the :class:`SharedActor`, its metadata) from ``NAME.agent.pt``, checked against its JSON."""
    import torch as th

    from siege_mj.algorithms.policy_file import PolicyFileError, check_signed, one_line, read_json
    from siege_mj.policies.ego_set import SharedActor

    weights = Path(weights)
    path = metadata_path(weights)
    try:
        metadata = read_json(path, PolicyFileError)
        check_signed(weights, path, metadata, (FORMAT,), UNSIGNED_FORMATS)
    except PolicyFileError as err:
        raise AgentFileError(str(err)) from None
    options = check_agent_fields(path, metadata)
    try:
        state = th.load(weights, map_location="cpu", weights_only=True)
    except Exception as err:  # torch raises several kinds (EOFError on an empty file)
        raise AgentFileError(
            f"{weights}: cannot load the actor weights ({type(err).__name__}: {one_line(err)})"
        ) from None
    if not isinstance(state, dict) or not all(isinstance(t, th.Tensor) for t in state.values()):
        raise AgentFileError(f"{weights}: not a state dict of tensors")
    # a width no tensor has cannot fit the weights; checked before it allocates (65536 x 65536)
    largest = max((max(t.shape, default=1) for t in state.values()), default=0)
    for key in ("embedding", "hidden"):
        if options[key] > largest:
            raise AgentFileError(
                f"{path}: actor.{key} = {options[key]} exceeds the weights' largest dimension "
                f"({largest}): it does not describe {weights.name}"
            )
    try:
        actor = SharedActor(**options)
        actor.load_state_dict(state)
    except (TypeError, ValueError, RuntimeError, KeyError) as err:
        raise AgentFileError(
            f"{weights}: cannot rebuild the actor of {path.name}: {one_line(err)}"
        ) from None
    actor.eval()
    return actor, metadata
