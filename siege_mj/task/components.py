"""A task's components, checked together: the evader, the reward, the observation and the starts
it names must be registered (a config can only check that they are names: the registries live
in this layer, above :mod:`siege_mj.config`)."""

from __future__ import annotations

from siege_mj.config import TaskConfig
from siege_mj.task import evaders, observations, rewards, scenarios


def check(task: TaskConfig) -> None:
    """Raise :class:`~siege_mj.config.ConfigError`, naming the key, for the first component of
    ``task`` that is not registered (a scenario file is read as the task is built)."""
    evaders.check(task.evader)
    rewards.check(task.reward)
    observations.get(task.observation)
    scenarios.check_name(task.scenarios)
