"""Rewards: the task's reward functions, one module and one registry entry each.

A :class:`Reward` is a name, the names of its own terms (the sparse event terms ``capture``,
``collision`` and ``too_far`` follow them in every reward, :mod:`.events`), a ``params`` function
that reads its parameter vector off a :class:`~siege_mj.config.TaskConfig` (the event weights
first, :func:`.events.event_params`), and numba kernels over W worlds::

    step(params, geometry, events, involved, terminal, active,
         potential, reward, terms, weights, individual, cooperative) -> None
    begin(params, geometry, worlds, potential) -> None          # optional, at episode starts

``geometry`` is a :class:`~siege_mj.task.rules.Judgement`'s geometry tuple of the true poses,
``events`` (W, 3) the capture, collision and too-far flags of the step (1.0 or 0.0), ``involved``
(W, n) the pursuers in a collision, ``terminal`` (W,) whether the step ended the episode other than
by timeout, ``active`` (W,) the worlds to compute, and ``potential`` (W, n) the reward's own state
across steps (the shaped reward's Φ). ``step`` writes, per active world, the scalar ``reward``,
the ``terms`` and ``weights`` whose dot product it is (own terms, then the event terms), and the
per-pursuer split into ``individual`` (W, n) and ``cooperative`` (W,) terms that the multi-agent
adapters hand out (docs/design.md, "decoupled reward"). World w is computed from its own rows.

``[task.reward] kind = NAME`` picks one; :func:`register` adds a new one from any module
(``tests/test_components.py``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from siege_mj.config import RewardConfig, TaskConfig
from siege_mj.task.kernels import param_vector
from siege_mj.task.registry import Registry
from siege_mj.task.rewards.events import EVENT_TERMS


@dataclasses.dataclass(frozen=True)
class Reward:
    """A registered reward function (module docstring)."""

    name: str
    description: str
    terms: tuple[str, ...]  # its own terms, in the order ``step`` writes them
    params_of: Callable[[TaskConfig], list[float]]
    step: Callable[..., None]
    begin: Callable[..., None] | None = None

    @property
    def term_names(self) -> tuple[str, ...]:
        """Every term of the reward, in the order of the ``terms`` and ``weights`` arrays."""
        return (*self.terms, *EVENT_TERMS)

    def params(self, task: TaskConfig) -> np.ndarray:
        """The kernels' parameter vector of ``task`` (read-only)."""
        return param_vector(self.params_of(task))


_REWARDS: Registry[Reward] = Registry("reward", "reward.kind")
register, unregister, names, get = _REWARDS.functions()


def check(config: RewardConfig) -> Reward:
    """The reward ``config`` names (:func:`get`)."""
    return get(config.kind)


# The built-in rewards register themselves on import.
from siege_mj.task.rewards import paper, shaped, traditional  # noqa: E402, F401
