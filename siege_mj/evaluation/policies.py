"""What :func:`siege_mj.evaluation.runner.evaluate` drives, and where policies come from.

- :class:`Policy`: the protocol (reset, then (n, 2) [v, ω] commands per control step), with
  adapters for scripted controllers and ``fn(observation) -> action`` callables;
- built-in names (:data:`POLICY_FACTORIES`: ``traditional``, ``traditional_team``, ``planner``);
- shipped names (:data:`SHIPPED_POLICIES`): policy-only files ``NAME.policy.pt`` + ``.policy.json``
  in :func:`siege_mj.resources.checkpoint_dir`, rebuilt through the algorithm registry
  (:mod:`siege_mj.algorithms.policy_file`);
- shared per-agent actors (:data:`SHIPPED_AGENT_POLICIES`, or a ``NAME.agent.pt`` path:
  :mod:`siege_mj.evaluation.shared`), run for every pursuer by :class:`AgentPolicy` at any n;
- SB3 ``.zip`` training checkpoints (``best_model.zip``, ``final_model.zip``,
  ``checkpoints/step_N/model.zip``), loaded with the registered algorithm's SB3 class, and only
  with ``trust=True`` (:func:`require_trust`): SB3 unpickles objects from the zip, and a crafted
  pickle runs code. Shipped names and ``.policy.pt`` files load through
  ``torch.load(weights_only=True)`` and JSON, so they need no trust.

This module is the one home of checkpoint lookup: :func:`find_checkpoint`,
:func:`training_config_of` and :func:`trained_on`.
"""

from __future__ import annotations

import json
import os
import re
import sys
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np

from siege_mj import algorithms
from siege_mj.algorithms.policy_file import (
    WEIGHTS_SUFFIX,
    PolicyFileError,
    load_policy_file,
    read_metadata,
)
from siege_mj.config import TaskConfig, VehicleSpec
from siege_mj.evaluation.shared import WEIGHTS_SUFFIX as AGENT_SUFFIX
from siege_mj.evaluation.shared import AgentFileError, check_actor_task, load_agent_actor
from siege_mj.resources import checkpoint_dir
from siege_mj.sim.dynamics import vehicle_dynamics
from siege_mj.task.observation import (
    ego_observations_of,
    observation_size,
    observe,
    observe_worlds,
)
from siege_mj.task.task import SiegeState
from siege_mj.task.worlds import SiegeWorlds


class PolicyError(ValueError):
    """A policy name or checkpoint cannot be resolved or loaded; the message says why."""


class UntrustedCheckpointError(PolicyError):
    """An SB3 zip was to be loaded without ``trust=True`` (``--trust-checkpoint``)."""


# The CLI's name for trust=True, quoted in the refusal (siege_mj/cli/args.py adds the option).
TRUST_FLAG = "--trust-checkpoint"
_NOMINAL_VEHICLE = VehicleSpec()  # the paper's UGV, the default of every policy


# -- policies --------------------------------------------------------------------------------


@runtime_checkable
class Policy(Protocol):
    """What :func:`evaluate` drives: reset at episode start, then (n, 2) [v, ω] per control step."""

    def reset(self) -> None:
        """Forget any per-episode state (called before every episode)."""

    def commands(self, state: SiegeState, observation: np.ndarray) -> np.ndarray:
        """(n, 2) pursuer commands [v m/s, ω rad/s] for ``state`` / its ``observation``."""


class ScriptedPolicy:
    """Adapter for a scripted controller (``.reset()``, ``.commands(state)``); no observation.

    It reads the state as measured (pose noise included), unless ``full_information``: then the
    true state, as a feasibility witness does (the ``planner`` policy).
    """

    def __init__(self, controller: Any, full_information: bool = False) -> None:
        self.controller = controller
        self.full_information = full_information

    def reset(self) -> None:
        self.controller.reset()

    def commands(self, state: SiegeState, observation: np.ndarray) -> np.ndarray:
        return np.asarray(self.controller.commands(state), dtype=float)


class ActionPolicy:
    """Adapter for ``fn(observation) -> flat action`` in [-1, 1]^(2n), as the Gymnasium env takes.

    Example: ``ActionPolicy(lambda obs: model.predict(obs, deterministic=True)[0])`` for an SB3
    model. Actions map to commands as in the env (the vehicle dynamics' ``actions_to_commands``).
    """

    def __init__(
        self,
        fn: Callable[[np.ndarray], np.ndarray],
        vehicle_spec: VehicleSpec = _NOMINAL_VEHICLE,
        reset_fn: Callable[[], None] | None = None,
    ) -> None:
        self.fn = fn
        self.vehicle_spec = vehicle_spec
        self.reset_fn = reset_fn

    def reset(self) -> None:
        if self.reset_fn is not None:
            self.reset_fn()

    def commands(self, state: SiegeState, observation: np.ndarray) -> np.ndarray:
        dynamics = vehicle_dynamics(self.vehicle_spec)
        return dynamics.actions_to_commands(self.fn(observation), len(state.pursuer_poses))


class SB3Policy(ActionPolicy):
    """An SB3 model or policy (``.model``) acting deterministically: ``.predict(obs, True)[0]``.

    ``model`` is a loaded algorithm (from a ``.zip``) or a bare SB3 policy (from a policy-only
    file); both ``predict`` the same way. ``observation_kind`` is the observation it was trained on;
    when given, the policy builds it from the state itself, so that it can run in a task configured
    with another observation.
    """

    def __init__(
        self,
        model: Any,
        vehicle_spec: VehicleSpec = _NOMINAL_VEHICLE,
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


# -- many worlds -----------------------------------------------------------------------------


class WorldPolicy(Protocol):
    """A policy driving W worlds of a :class:`~siege_mj.task.worlds.SiegeWorlds` at once."""

    def reset(self, worlds: np.ndarray) -> None:
        """Forget the per-episode state of ``worlds`` (indices; their episodes start)."""

    def commands(self, task: SiegeWorlds, worlds: np.ndarray) -> np.ndarray:
        """(k, n, 2) commands of ``worlds`` (indices, k of them) from their states now."""


class _ControllerWorlds:
    """A scripted controller that drives W worlds itself (``world_commands``)."""

    def __init__(self, controller: Any, full_information: bool = False) -> None:
        self.controller = controller
        self.full_information = full_information

    def reset(self, worlds: np.ndarray) -> None:
        self.controller.reset(worlds)

    def commands(self, task: SiegeWorlds, worlds: np.ndarray) -> np.ndarray:
        poses = (task.poses if self.full_information else task.measured_poses)[worlds]
        velocities = task.velocities[worlds]
        return self.controller.world_commands(
            worlds, poses[:, -1], velocities[:, -1], poses[:, :-1], velocities[:, :-1]
        )


class _ActionWorlds:
    """An :class:`ActionPolicy` per world: one ``fn`` call per world and step.

    Not one call on the whole batch: torch's batched matrix products round differently from
    one-row ones (up to 1.4e-6 on the shipped policies), so a batch would not replay the loop's
    episodes; one row at a time, world w acts exactly as the single-env evaluation does.
    """

    def __init__(self, policy: ActionPolicy) -> None:
        self.policy = policy

    def reset(self, worlds: np.ndarray) -> None:
        pass

    def commands(self, task: SiegeWorlds, worlds: np.ndarray) -> np.ndarray:
        kind = getattr(self.policy, "observation_kind", None)
        if kind is None:
            observations = task.observations[worlds]
        else:
            poses, velocities = task.measured_poses[worlds], task.velocities[worlds]
            observations = observe_worlds(
                kind, poses[:, -1], poses[:, :-1], velocities[:, -1, 0], velocities[:, :-1, 0]
            )
        actions = np.stack([np.asarray(self.policy.fn(o), dtype=float) for o in observations])
        dynamics = vehicle_dynamics(self.policy.vehicle_spec)
        return dynamics.actions_to_commands(actions, task.n, worlds=True)


class AgentPolicy:
    """One shared per-agent policy acting for every pursuer from its ego observation
    (:func:`siege_mj.task.observation.ego_observations`), as trained on
    :func:`siege_mj.envs.agents.SiegeAgentVecEnv`: ``predict`` gets the (n, size) batch of the
    pursuers' observations and returns their (n, 2) actions. A network that does not depend on n
    (:class:`siege_mj.policies.ego_set.EgoSetExtractor`) acts at any team size this way, given an
    SB3 model built for that n's observation space.
    """

    def __init__(self, model: Any, vehicle_spec: VehicleSpec = _NOMINAL_VEHICLE) -> None:
        self.model = model
        self.vehicle_spec = vehicle_spec

    @classmethod
    def from_function(
        cls, fn: Callable[[np.ndarray], np.ndarray], vehicle_spec: VehicleSpec = _NOMINAL_VEHICLE
    ) -> AgentPolicy:
        """A decentralized policy from ``fn((n, size) ego observations) -> (n, 2) actions``."""
        return cls(_PredictFunction(fn), vehicle_spec)

    def reset(self) -> None:
        pass

    def actions(self, state: SiegeState) -> np.ndarray:
        """(n, 2) actions in [-1, 1] for the pursuers of ``state``."""
        ego = ego_observations_of(state)
        return np.asarray(self.model.predict(ego, deterministic=True)[0], dtype=float)

    def commands(self, state: SiegeState, observation: np.ndarray) -> np.ndarray:
        n = len(state.pursuer_poses)
        return vehicle_dynamics(self.vehicle_spec).actions_to_commands(
            self.actions(state).reshape(-1), n
        )

    def for_worlds(self, n_worlds: int) -> WorldPolicy:
        return _AgentWorlds(self)


class _PredictFunction:
    """A plain function behind SB3's ``predict(observation, deterministic)`` signature."""

    def __init__(self, fn: Callable[[np.ndarray], np.ndarray]) -> None:
        self.fn = fn

    def predict(self, observation: np.ndarray, deterministic: bool = True) -> tuple[Any, None]:
        return self.fn(observation), None


class _AgentWorlds:
    """An :class:`AgentPolicy` per world, from each world's measured state."""

    def __init__(self, policy: AgentPolicy) -> None:
        self.policy = policy

    def reset(self, worlds: np.ndarray) -> None:
        pass

    def commands(self, task: SiegeWorlds, worlds: np.ndarray) -> np.ndarray:
        actions = np.stack([self.policy.actions(task.state(int(w))).reshape(-1) for w in worlds])
        dynamics = vehicle_dynamics(self.policy.vehicle_spec)
        return dynamics.actions_to_commands(actions, task.n, worlds=True)


def world_policy(policy: Policy, n_worlds: int) -> WorldPolicy | None:
    """``policy`` for W worlds, each acting exactly as ``policy`` does in one env; None if it
    cannot be (then evaluation plays one episode at a time).

    A scripted controller with a ``for_worlds(W)`` method drives every world in one computation; an
    :class:`ActionPolicy` without per-episode state acts per world; a policy object that has its own
    ``for_worlds(W)`` returns its :class:`WorldPolicy`. Any other policy may keep per-episode state
    or record what it sees, which copies per world would hide from its caller: it gets None.
    """
    if isinstance(policy, ScriptedPolicy) and hasattr(policy.controller, "for_worlds"):
        return _ControllerWorlds(policy.controller.for_worlds(n_worlds), policy.full_information)
    if isinstance(policy, ActionPolicy) and policy.reset_fn is None:
        return _ActionWorlds(policy)
    if hasattr(policy, "for_worlds"):
        return policy.for_worlds(n_worlds)  # type: ignore[no-any-return]
    return None


def _traditional(
    task: TaskConfig, team_gains: bool = False, full_information: bool = False
) -> Policy:
    try:
        from siege_mj.control.traditional import TEAM_GAINS, TraditionalController
    except ImportError as err:
        raise PolicyError(f"the traditional controller is unavailable ({err})") from None
    controller = TraditionalController(task, gains=TEAM_GAINS if team_gains else None)
    return ScriptedPolicy(controller, full_information)


# Built-in policies: name -> factory(task). Tests and plugins may add entries. ``traditional`` is
# the paper's baseline (its default gains); ``traditional_team`` the same controller with the
# gains tuned for teams of 3-6 (TEAM_GAINS), the reference for team-size-free policies.
POLICY_FACTORIES: dict[str, Callable[[TaskConfig], Policy]] = {
    "traditional": _traditional,
    "traditional_team": lambda task: _traditional(task, team_gains=True),
    # The hard tier's feasibility witness: traditional_team on the true state (no sensing noise).
    "planner": lambda task: _traditional(task, team_gains=True, full_information=True),
}


# -- checkpoint lookup -----------------------------------------------------------------------

# Shipped learned policies: NAME.policy.pt (+ NAME.policy.json) in the checkpoint folder, with
# NAME.toml (the training run's config.toml) beside them. SIEGE_MJ_CHECKPOINTS overrides the folder.
CHECKPOINT_DIR = checkpoint_dir()
SHIPPED_POLICIES: dict[str, Path] = {
    p.name.removesuffix(WEIGHTS_SUFFIX): p
    for p in sorted(CHECKPOINT_DIR.glob(f"*{WEIGHTS_SUFFIX}"))
}


# Shipped shared per-agent actors (NAME.agent.pt + NAME.agent.json, siege_mj/evaluation/shared.py):
# one network for every pursuer, at any team size.
SHIPPED_AGENT_POLICIES: dict[str, Path] = {
    p.name.removesuffix(AGENT_SUFFIX): p for p in sorted(CHECKPOINT_DIR.glob(f"*{AGENT_SUFFIX}"))
}


def resolve_agent_actor(text: str) -> Any:
    """The :class:`~siege_mj.policies.ego_set.SharedActor` of a shipped name or ``NAME.agent.pt``."""
    path = SHIPPED_AGENT_POLICIES.get(text, Path(text))
    if not path.name.endswith(AGENT_SUFFIX):
        known = ", ".join(sorted(SHIPPED_AGENT_POLICIES)) or "none"
        raise PolicyError(
            f"{text!r} is neither a shipped shared actor (known: {known}) nor a {AGENT_SUFFIX} file"
        )
    try:
        return load_agent_actor(path)[0]
    except AgentFileError as err:
        raise PolicyError(str(err)) from None


def load_agent_policy(path: str | Path, task: TaskConfig) -> AgentPolicy:
    """A shared per-agent actor file as an :class:`AgentPolicy` (any ``task.n_pursuers``)."""
    try:
        actor, _ = load_agent_actor(path)
        check_actor_task(Path(path), actor, task)
    except AgentFileError as err:
        raise PolicyError(str(err)) from None
    return AgentPolicy(actor, task.vehicle)


def shipped_path(name: str) -> Path:
    """Where the shipped policy ``name`` is (or would be): ``NAME.policy.pt`` in the folder."""
    return CHECKPOINT_DIR / f"{name}{WEIGHTS_SUFFIX}"


def known_policy_names() -> list[str]:
    """Names :func:`resolve_policy` accepts besides checkpoint paths."""
    return sorted(POLICY_FACTORIES) + sorted({*SHIPPED_POLICIES, *SHIPPED_AGENT_POLICIES})


def find_checkpoint(text: str) -> Path | None:
    """The checkpoint file ``text`` names (SB3 drops ``.zip`` from saved names), if it exists."""
    path = Path(text)
    candidates = (path, path.with_name(path.name + ".zip")) if path.name else ()
    return next((c for c in candidates if c.is_file()), None)


def training_config_of(checkpoint: Path) -> Path | None:
    """The training configuration that produced ``checkpoint``, if it can be found.

    Looked for as ``NAME.toml`` beside it (shipped ``NAME.policy.pt``, or ``NAME.zip``), then
    ``config.toml`` in its folder or up to two folders above (a run folder's best/final models and
    its checkpoints/step_N/model.zip).
    """
    stem = checkpoint.name.removesuffix(WEIGHTS_SUFFIX).removesuffix(".zip")
    sidecar = checkpoint.with_name(stem + ".toml")
    if sidecar.exists():
        return sidecar
    for folder in (checkpoint.parent, *list(checkpoint.parents)[1:3]):
        if (folder / "config.toml").exists():
            return folder / "config.toml"
    return None


def trained_on(checkpoint: Path) -> dict[str, Any] | None:
    """``{"observation", "n_pursuers", "reward"}`` the checkpoint was trained with, if known."""
    if checkpoint.name.endswith(WEIGHTS_SUFFIX):
        try:
            return dict(read_metadata(checkpoint)["trained_on"])
        except PolicyFileError:
            return None
    config = training_config_of(checkpoint)
    if config is None:
        return None
    from siege_mj.config import load_train_config

    task = load_train_config(config)[1]
    return {
        "observation": task.observation,
        "n_pursuers": task.n_pursuers,
        "reward": task.reward.kind,
    }


# -- trust -----------------------------------------------------------------------------------


def is_sb3_zip(path: str | Path) -> bool:
    """Whether ``path`` is a file that the SB3 loader would open: a zip, not a ``.policy.pt`` or
    ``.agent.pt`` (torch saves those as zips too, but they are read with ``weights_only=True``)."""
    path = Path(path)
    own = path.name.endswith((WEIGHTS_SUFFIX, AGENT_SUFFIX))
    return not own and path.is_file() and zipfile.is_zipfile(path)


def require_trust(path: str | Path, trust: bool) -> None:
    """Refuse an SB3 zip unless ``trust``: raise :class:`UntrustedCheckpointError` naming the flag.

    Called before any byte of the zip is unpickled (``SB3.load`` runs a crafted pickle's code even
    when the load then fails). Anything else (a built-in or shipped name, a ``.policy.pt``, a file
    that is not a zip) passes: the loaders that follow never unpickle it.
    """
    if not trust and is_sb3_zip(path):
        raise UntrustedCheckpointError(
            f"{path} is an SB3 zip, which can run code when loaded; pass {TRUST_FLAG} "
            "(trust=True in Python) if you trust it (shipped policies, NAME.policy.pt and "
            "NAME.agent.pt files need no flag)"
        )


def warn_trusted(path: str | Path) -> None:
    """The one-line stderr warning printed when a trusted SB3 zip is loaded."""
    print(
        f"warning: loading {path} as trusted ({TRUST_FLAG}): an SB3 zip's pickled objects can run code",
        file=sys.stderr,
    )


# -- loading ---------------------------------------------------------------------------------


def load_sb3_model(path: str | Path, model_class: type, trust: bool = False) -> Any:
    """``model_class.load(path)`` on the CPU: an SB3 zip, only with ``trust`` (:func:`require_trust`).

    For tools that need the whole algorithm, such as ``scripts/ship_checkpoint.py`` converting a
    run's own ``best_model.zip``; evaluation goes through :func:`load_sb3_policy`.
    """
    require_trust(path, trust)
    warn_trusted(path)
    return model_class.load(path, device="cpu")


def _sb3_algorithm_hint(path: Path) -> str | None:
    """``SAC`` or ``TD3`` judged from the attributes SB3 saved in the zip's ``data`` entry, if clear.

    SB3 saves SAC's entropy settings and TD3's target-policy noise; the name is an SB3 class name,
    matched against the registered algorithms' classes by :func:`load_sb3_policy`.
    """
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


def _checked(
    path: Path,
    model: Any,
    trained: dict[str, Any] | None,
    task: TaskConfig,
    vehicle_spec: VehicleSpec | None,
) -> SB3Policy:
    """``model`` as an :class:`SB3Policy`, after checking its spaces against ``task``."""
    observation_kind = task.observation
    if trained is not None:
        if trained["n_pursuers"] != task.n_pursuers:
            raise PolicyError(
                f"{path} was trained with {trained['n_pursuers']} pursuers; "
                f"the task has {task.n_pursuers}"
            )
        observation_kind = trained["observation"]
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
    return SB3Policy(model, vehicle_spec or task.vehicle, observation_kind=observation_kind)


def _require_sb3(path: Path) -> None:
    try:
        import stable_baselines3  # noqa: F401
    except ImportError:
        raise PolicyError(
            f"{path}: loading a checkpoint needs stable-baselines3 (a dependency of siege-mj: reinstall it)"
        ) from None


def load_sb3_policy(
    path: str | Path,
    task: TaskConfig,
    vehicle_spec: VehicleSpec | None = None,
    trust: bool = False,
) -> SB3Policy:
    """An SB3 training checkpoint (``.zip``) as an :class:`SB3Policy` (deterministic actions).

    Refused unless ``trust`` (:func:`require_trust`); with it, a warning goes to stderr. The SB3
    class is the registered algorithm's: the run's ``config.toml`` names it, else the zip's saved
    attributes hint at it; failing both, every registered class is tried. The model's
    observation and action sizes must match ``task``.
    """
    path = Path(path)
    if not zipfile.is_zipfile(path):
        raise PolicyError(f"{path}: not a stable-baselines3 checkpoint (.zip)")
    require_trust(path, trust)
    _require_sb3(path)
    config_path = training_config_of(path)
    named = None
    if config_path is not None:
        from siege_mj.config import load_train_config

        named = load_train_config(config_path)[0].algo
        try:
            algorithms.get(named)
        except algorithms.UnknownAlgorithmError as err:
            raise PolicyError(f"{path} ({config_path}): {err}") from None
    # One try per distinct SB3 class: the saved policy class carries the network, so algorithms
    # sharing an SB3 class (attn_sac and sac) load alike.
    classes: dict[str, type] = {}
    for name in [named] if named else algorithms.names():
        cls = algorithms.get(name).model_class()
        classes.setdefault(cls.__name__, cls)
    hint = _sb3_algorithm_hint(path)
    if hint in classes:
        classes = {hint: classes[hint], **classes}
    errors = []
    model = None
    warn_trusted(path)
    for class_name, cls in classes.items():
        try:
            model = cls.load(path, device="cpu")
            break
        except Exception as err:  # SB3 raises many kinds on a mismatched or corrupt file
            first_line = (str(err).strip().splitlines() or [""])[0]
            errors.append(f"{class_name}: {type(err).__name__}: {first_line}")
    if model is None:
        raise PolicyError(
            f"{path}: cannot load as an SB3 {' or '.join(classes)} checkpoint ({'; '.join(errors)})"
        )
    return _checked(path, model, trained_on(path), task, vehicle_spec)


def load_shipped_policy(
    path: str | Path, task: TaskConfig, vehicle_spec: VehicleSpec | None = None
) -> SB3Policy:
    """A policy-only file ``NAME.policy.pt`` (with its ``.policy.json``) as an :class:`SB3Policy`."""
    path = Path(path)
    _require_sb3(path)
    try:
        policy, metadata = load_policy_file(path)
    except PolicyFileError as err:
        raise PolicyError(str(err)) from None
    return _checked(path, policy, metadata["trained_on"], task, vehicle_spec)


def load_checkpoint(
    path: str | Path,
    task: TaskConfig,
    vehicle_spec: VehicleSpec | None = None,
    trust: bool = False,
) -> SB3Policy:
    """A policy-only ``.policy.pt`` or an SB3 ``.zip`` checkpoint (only with ``trust``), by its name."""
    path = Path(path)
    if path.name.endswith(WEIGHTS_SUFFIX):
        return load_shipped_policy(path, task, vehicle_spec)
    return load_sb3_policy(path, task, vehicle_spec, trust=trust)


def resolve_policy(
    name_or_path: str | os.PathLike[str], task: TaskConfig, trust: bool = False
) -> Policy:
    """``traditional`` (or another built-in name), a shipped name, a checkpoint path, or your
    own code as ``module:function`` / ``path/to/file.py:function`` (:func:`load_callable_policy`).

    An SB3 ``.zip`` path loads only with ``trust`` (:func:`require_trust`); names and
    ``.policy.pt`` files need none.
    """
    # a path inside a list (``--policies a,~/b``) reaches us without the shell's ~ expansion
    text = os.path.expanduser(os.fspath(name_or_path))
    if text in POLICY_FACTORIES:
        return POLICY_FACTORIES[text](task)
    if text in SHIPPED_POLICIES:
        return load_checkpoint(SHIPPED_POLICIES[text], task)
    if text in SHIPPED_AGENT_POLICIES:
        return load_agent_policy(SHIPPED_AGENT_POLICIES[text], task)
    found = find_checkpoint(text)
    if found is not None and found.name.endswith(AGENT_SUFFIX):
        return load_agent_policy(found, task)
    if found is not None:
        return load_checkpoint(found, task, trust=trust)
    if is_callable_reference(text):
        return load_callable_policy(text, task)
    known = ", ".join(known_policy_names())
    if Path(text).suffix in (".zip", ".pt") or os.sep in text:
        raise PolicyError(f"policy checkpoint {text!r} not found (known policy names: {known})")
    raise PolicyError(
        f"unknown policy {text!r}: expected one of {known}, "
        f"or a checkpoint path (an SB3 .zip or a {WEIGHTS_SUFFIX} file)"
    )


CALLABLE_REFERENCE = re.compile(r"(?P<source>[^:\s]+):(?P<name>[A-Za-z_]\w*)")


def is_callable_reference(text: str) -> bool:
    """Whether ``text`` reads as ``module:function`` or ``file.py:function``."""
    return CALLABLE_REFERENCE.fullmatch(text) is not None


def load_callable_policy(reference: str, task: TaskConfig) -> Policy:
    """Your own policy: ``module:function`` (imported as Python imports it, the current folder
    included) or ``path/to/file.py:function``, called with the task's :class:`TaskConfig`.

    ``function(task)`` returns a :class:`Policy` (``reset()`` and ``commands(state,
    observation)`` in [v m/s, ω rad/s]; it sees the exact poses), an :class:`AgentPolicy`
    (``AgentPolicy.from_function(fn)``: decentralized, ``fn`` maps the (n, size) ego observations
    to (n, 2) actions), or a plain callable: centralized, the observation to the flat action in
    [-1, 1]^(2n), as the Gymnasium env takes it.
    """
    import importlib
    import importlib.util

    match = CALLABLE_REFERENCE.fullmatch(reference)
    if match is None:
        raise PolicyError(f"{reference!r} is not module:function or file.py:function")
    source, name = match["source"], match["name"]
    try:
        if source.endswith(".py"):
            path = Path(source).expanduser()
            if not path.is_file():
                raise PolicyError(f"{reference}: no file {source}")
            spec = importlib.util.spec_from_file_location(f"siege_mj_user.{path.stem}", path)
            assert spec is not None and spec.loader is not None
            module = importlib.util.module_from_spec(spec)
            sys.modules[spec.name] = module  # as an import would: dataclasses look it up there
            spec.loader.exec_module(module)
        else:
            sys.path.insert(0, os.getcwd())
            try:
                module = importlib.import_module(source)
            finally:
                sys.path.remove(os.getcwd())
    except PolicyError:
        raise
    except Exception as err:  # the user's module: any error it raises on import is theirs
        message = f"{reference}: importing {source} failed: {type(err).__name__}: {err}"
        raise PolicyError(message) from err
    factory = getattr(module, name, None)
    if not callable(factory):
        raise PolicyError(f"{reference}: {source} has no function {name!r}")
    try:
        made = factory(task)
    except Exception as err:
        raise PolicyError(f"{reference}: {name}(task) raised {type(err).__name__}: {err}") from err
    if isinstance(made, AgentPolicy) and isinstance(made.model, _PredictFunction):
        made.model.fn = _guarded(made.model.fn, reference)
        return made
    if isinstance(made, Policy):
        return _GuardedPolicy(made, reference)
    if callable(made):
        return ActionPolicy(_guarded(made, reference), task.vehicle)
    raise PolicyError(
        f"{reference}: {name}(task) returned a {type(made).__name__}; expected a policy "
        "(reset() and commands(state, observation)) or a function of the observation"
    )


def _guarded(fn: Callable[..., Any], reference: str) -> Callable[..., Any]:
    """``fn`` with an error it raises turned into a :class:`PolicyError` naming ``reference``
    (the CLI prints it as one line; ``siege-mj --debug`` shows the traceback, chained)."""

    def call(*args: Any) -> Any:
        try:
            return fn(*args)
        except Exception as err:
            raise PolicyError(
                f"{reference}: the policy raised {type(err).__name__}: {err} "
                "(siege-mj --debug shows where)"
            ) from err

    return call


class _GuardedPolicy:
    """A user's :class:`Policy` object whose errors name it (:func:`_guarded`)."""

    def __init__(self, policy: Policy, reference: str) -> None:
        self.reset = _guarded(policy.reset, reference)
        self.commands = _guarded(policy.commands, reference)
