"""Behaviour cloning of the Traditional controller into one shared, team-size-free actor.

:func:`agent_demonstrations` drives batched worlds with the controller and records every
pursuer's ego observation (:func:`siege_mj.task.observation.ego_observations`) with the action
that produces its command; :func:`clone_shared_actor` fits one
:class:`~siege_mj.policies.ego_set.SharedActor` to the demonstrations of several team sizes at once.
``benchmarks/team_bc.py`` runs both, evaluates the result and writes the shipped ``team_bc``
policy (docs/decisions.md, "A team-size-free policy").
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np

from siege_mj.config import TaskConfig
from siege_mj.control.traditional import TraditionalController, TraditionalGains
from siege_mj.sim.dynamics import vehicle_dynamics
from siege_mj.task.observation import ego_observations_of
from siege_mj.task.worlds import SiegeWorlds

# The training demonstrations' controller ([train] demo_shrink_speed_mps = 0.1).
DEMONSTRATION_GAINS = TraditionalGains(shrink_speed_mps=0.1)


def agent_demonstrations(
    task: TaskConfig,
    steps: int,
    n_worlds: int,
    seed: int,
    noise_std: float = 0.0,
    gains: TraditionalGains = DEMONSTRATION_GAINS,
    backend: str = "kinematic",
) -> tuple[np.ndarray, np.ndarray]:
    """(ego observations, actions), one row per pursuer and step, over ``steps`` control steps of
    ``n_worlds`` worlds from random starts (new episodes as worlds end).

    ``noise_std`` > 0 (DART): the worlds are driven with Gaussian noise on the controller's
    actions while the label stays its clean action, so the data also show how to recover from
    states beside the controller's own path. ``gains``: the demonstrator's; by default those of
    the training demonstrations (``[train] demo_shrink_speed_mps = 0.1``).
    """
    n = task.n_pursuers
    dynamics = vehicle_dynamics(task.vehicle)
    worlds = SiegeWorlds(task, backend, n_worlds)
    controller = TraditionalController(task, n_worlds, gains=gains)
    rng = np.random.default_rng([seed, n])
    noise_rng = np.random.default_rng([seed, n, 1])
    everyone = np.arange(n_worlds)
    worlds.reset(everyone, rng.integers(2**31 - 1, size=n_worlds))
    controller.reset()
    observations, actions = [], []
    for _ in range(steps):
        poses, velocities = worlds.measured_poses, worlds.velocities
        commands = controller.world_commands(
            everyone, poses[:, -1], velocities[:, -1], poses[:, :-1], velocities[:, :-1]
        )
        labels = np.stack([dynamics.commands_to_action(c) for c in commands])
        executed = commands
        if noise_std > 0:
            noisy = np.clip(labels + noise_rng.normal(0.0, noise_std, labels.shape), -1.0, 1.0)
            executed = dynamics.actions_to_commands(noisy, n, worlds=True)
        for w in range(n_worlds):
            observations.append(ego_observations_of(worlds.state(w)))
            actions.append(labels[w].reshape(n, 2))
        worlds.step(executed)
        ended = np.flatnonzero(worlds.ended)
        if ended.size:
            worlds.reset(ended, rng.integers(2**31 - 1, size=ended.size))
            controller.reset(ended)
    return np.concatenate(observations), np.concatenate(actions)


def clone_shared_actor(
    data: Mapping[int, tuple[np.ndarray, np.ndarray]],
    epochs: int,
    seed: int,
    batch_size: int = 512,
    learning_rate: float = 1e-3,
    log: Callable[[str], None] = print,
    squash: str = "tanh",
) -> object:
    """One :class:`~siege_mj.policies.ego_set.SharedActor` (``squash``) fitted (mean squared
    error, Adam) to ``{n: (observations, actions)}``; each minibatch holds one team size, in
    shuffled order."""
    import torch as th

    from siege_mj.policies.ego_set import SharedActor

    th.manual_seed(seed)
    actor = SharedActor(squash=squash)
    optimizer = th.optim.Adam(actor.parameters(), lr=learning_rate)
    rng = np.random.default_rng(seed)
    tensors = {n: (th.as_tensor(o), th.as_tensor(a)) for n, (o, a) in data.items()}
    for epoch in range(epochs):
        losses = []
        batches = [n for n, (o, _) in tensors.items() for _ in range(0, len(o), batch_size)]
        for k in rng.permutation(len(batches)):
            o, a = tensors[batches[k]]
            pick = th.as_tensor(rng.integers(0, len(o), batch_size))
            loss = ((actor(o[pick]) - a[pick]) ** 2).mean()
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
            losses.append(loss.item())
        if epoch % 10 == 9 or epoch == epochs - 1:
            log(f"  epoch {epoch + 1}: mse {np.mean(losses):.4f}")
    return actor
