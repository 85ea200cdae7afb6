"""A teacher term for ``team_ppo``: DAgger labels from the Traditional controller with
``TEAM_GAINS`` on the states the learner visits, imitated where pursuers are close together.

``TEAM_GAINS`` captures 97-98 % at every n with at most 2 % collisions (results/teams/README.md);
the learned policy's failures at n = 5 and 6 are collisions in crowded starts. Cloning the
controller everywhere fails (its gradual shrink is a phase the ego observation does not show),
but close to a teammate its action is mostly the short-range repulsion, which the observation
does show. So :class:`TeacherVecEnv` runs one controller per team size beside the worlds (the
controller drives nothing: it labels what the learner does), and keeps the learner's ego
observations with the teacher's action wherever a teammate is within ``[train]
teacher_within_m``; :func:`install_teacher_term` adds ``teacher_weight`` times the squared
distance between PPO's mean action and those labels to each of PPO's optimizer steps
(docs/decisions.md, "team_ppo's teacher term").
"""

from __future__ import annotations

from typing import Any

import numpy as np
from stable_baselines3.common.vec_env import VecEnvWrapper

from siege_mj.control.traditional import TEAM_GAINS, TraditionalController, TraditionalGains
from siege_mj.envs.agents import pair_members
from siege_mj.sim.drive import commands_to_action


class TeacherDataset:
    """The newest ``capacity`` (ego observation, teacher action) rows, sampled uniformly."""

    def __init__(self, capacity: int, observation_size: int, seed: int) -> None:
        self.observations = np.zeros((capacity, observation_size), dtype=np.float32)
        self.actions = np.zeros((capacity, 2), dtype=np.float32)
        self.size = self.next = 0
        self.rng = np.random.default_rng(seed)

    def add(self, observations: np.ndarray, actions: np.ndarray) -> None:
        capacity = len(self.actions)
        observations, actions = observations[-capacity:], actions[-capacity:]
        index = (self.next + np.arange(len(actions))) % capacity
        self.observations[index], self.actions[index] = observations, actions
        self.next = (self.next + len(actions)) % capacity
        self.size = min(capacity, self.size + len(actions))

    def __len__(self) -> int:
        return self.size

    def sample(self, batch_size: int) -> tuple[np.ndarray, np.ndarray]:
        index = self.rng.integers(0, self.size, size=batch_size)
        return self.observations[index], self.actions[index]


class TeacherVecEnv(VecEnvWrapper):
    """:func:`~siege_mj.envs.agents.MixedTeamVecEnv` with a ``gains`` controller labelling every
    pursuer's current state; before each step, the rows of pursuers with a teammate within
    ``within_m`` go into ``dataset``. Observations, rewards and episodes are the wrapped env's."""

    def __init__(
        self,
        venv: Any,
        dataset: TeacherDataset,
        within_m: float,
        gains: TraditionalGains = TEAM_GAINS,
    ) -> None:
        super().__init__(venv)
        self.dataset, self.within_m = dataset, within_m
        self.controllers = [
            TraditionalController(part.config, part.runner.n_worlds, gains=gains)
            for part in venv.parts
        ]
        self.members = [pair_members(part.n) for part in venv.parts]
        self.observations: np.ndarray | None = None
        self.labels: np.ndarray | None = None
        self.close_to_mate: np.ndarray | None = None

    def _label(self) -> None:
        """The teacher's actions now (advancing its phases: once per step) and who is crowded."""
        labels, crowded = [], []
        for part, controller, members in zip(
            self.venv.parts, self.controllers, self.members, strict=True
        ):
            worlds = part.worlds
            everyone = np.arange(part.runner.n_worlds)
            poses, velocities = worlds.measured_poses, worlds.velocities
            commands = controller.world_commands(
                everyone, poses[:, -1], velocities[:, -1], poses[:, :-1], velocities[:, :-1]
            )
            action = commands_to_action(commands.reshape(-1, 2), part.config.vehicle)
            labels.append(action.reshape(-1, 2))
            pairs = worlds.judgement.pair_distances  # (W, pairs) of the current states
            nearest = np.where(members[None] > 0, pairs[..., None], np.inf).min(axis=1)
            crowded.append((nearest < self.within_m).reshape(-1))
        self.labels, self.close_to_mate = np.concatenate(labels), np.concatenate(crowded)

    def reset(self) -> np.ndarray:
        self.observations = self.venv.reset()
        for controller in self.controllers:
            controller.reset()
        self._label()
        return self.observations

    def step_async(self, actions: np.ndarray) -> None:
        assert self.observations is not None and self.close_to_mate is not None, "reset first"
        rows = self.close_to_mate
        self.dataset.add(self.observations[rows], self.labels[rows])  # type: ignore[index]
        self.venv.step_async(actions)

    def step_wait(self) -> Any:
        observations, rewards, dones, infos = self.venv.step_wait()
        first = 0
        for part, controller in zip(self.venv.parts, self.controllers, strict=True):
            part_dones = dones[first : first + part.num_envs].reshape(-1, part.n)[:, 0]
            ended = np.flatnonzero(part_dones)
            if ended.size:  # their worlds restarted: the teacher starts their episodes too
                controller.reset(ended)
            first += part.num_envs
        self.observations = observations
        self._label()
        return observations, rewards, dones, infos


def install_teacher_term(
    model: Any, dataset: TeacherDataset, weight: float, batch_size: int
) -> None:
    """Before each optimizer step of SB3's PPO (once the actor learns: not during the value
    warm-up), add the gradient of ``weight`` x the mean squared difference between the policy's
    mean action and the teacher's on ``batch_size`` rows of ``dataset``. PPO's update is
    otherwise unchanged."""
    import torch as th

    policy = model.policy
    sb3_step = policy.optimizer.step

    def step_with_teacher(*args: Any, **kwargs: Any) -> Any:
        if policy.log_std.requires_grad and len(dataset) >= batch_size:
            observations, labels = dataset.sample(batch_size)
            features = policy.pi_features_extractor(th.as_tensor(observations))
            mean = policy.action_net(policy.mlp_extractor.forward_actor(features))
            (weight * ((mean - th.as_tensor(labels)) ** 2).mean()).backward()
        return sb3_step(*args, **kwargs)

    policy.optimizer.step = step_with_teacher
