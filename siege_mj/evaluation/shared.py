"""Files of shared per-agent actors (``NAME.agent.pt`` + ``NAME.agent.json``), which
:func:`siege_mj.evaluation.policies.resolve_policy` loads as an ``AgentPolicy`` for any team size.

The ``.pt`` holds the :class:`~siege_mj.policies.ego_set.SharedActor`'s ``state_dict``, read with
``torch.load(weights_only=True)`` (no pickled code runs); the JSON holds the actor's options, its
sha256, what it was trained on and the command that wrote it.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from siege_mj.files import sha256_file, write_json_atomic

FORMAT = "siege_mj.agent_actor/1"
WEIGHTS_SUFFIX = ".agent.pt"
METADATA_SUFFIX = ".agent.json"


class AgentFileError(ValueError):
    """A shared-actor file is missing, inconsistent or corrupt; the message names the file."""


def metadata_path(weights: Path) -> Path:
    return weights.with_name(weights.name.removesuffix(WEIGHTS_SUFFIX) + METADATA_SUFFIX)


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
    write_json_atomic(
        metadata_path(weights),
        {
            "format": FORMAT,
            "actor": actor.options(),
            "weights_sha256": sha256_file(weights),
            "trained_on": trained_on,
            "command": command,
        },
    )
    return weights


def load_agent_actor(weights: str | Path) -> tuple[Any, dict[str, Any]]:
    """(the :class:`SharedActor`, its metadata) from ``NAME.agent.pt``, checked against its JSON."""
    import torch as th

    from siege_mj.policies.ego_set import SharedActor

    weights = Path(weights)
    path = metadata_path(weights)
    try:
        metadata = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as err:
        raise AgentFileError(f"{path}: missing or unreadable ({err})") from None
    if not isinstance(metadata, dict) or metadata.get("format") != FORMAT:
        raise AgentFileError(f"{path}: not a {FORMAT} description")
    if not weights.is_file():
        raise AgentFileError(f"{weights}: not found")
    if sha256_file(weights) != metadata.get("weights_sha256"):
        raise AgentFileError(f"{weights}: does not match the checksum in {path.name}")
    options = metadata.get("actor")
    try:
        actor = SharedActor(**options)
        actor.load_state_dict(th.load(weights, map_location="cpu", weights_only=True))
    except (TypeError, ValueError, RuntimeError, KeyError) as err:
        raise AgentFileError(f"{weights}: cannot rebuild the actor of {path.name}: {err}") from None
    actor.eval()
    return actor, metadata
