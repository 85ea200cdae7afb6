"""siege-mj: a MuJoCo benchmark for cooperative capture of an evading two-wheel UGV."""

from __future__ import annotations

import os

# Headless by default: MuJoCo picks its OpenGL platform when its rendering module is first used.
# EGL works on machines without a screen (Mesa's llvmpipe on CPUs); set MUJOCO_GL to override.
os.environ.setdefault("MUJOCO_GL", "egl")

from gymnasium.envs.registration import register

__version__ = "0.1.0"

# Registered ids never change behaviour; a changed default gets a new id (-v1).
register(
    id="siege_mj/Siege-v0",
    entry_point="siege_mj.envs.gym_env:SiegeEnv",
    vector_entry_point="siege_mj.envs.vector:make_vector_env",
    kwargs={"backend": "mujoco"},
)
register(
    id="siege_mj/SiegeKinematic-v0",
    entry_point="siege_mj.envs.gym_env:SiegeEnv",
    vector_entry_point="siege_mj.envs.vector:make_vector_env",
    kwargs={"backend": "kinematic"},
)
# -v1: flat infos, the same keys at reset and every step (siege_mj/envs/infos.py); the episode
# metrics as siege_* keys, leaving info["episode"] to SB3's Monitor and RecordEpisodeStatistics.
# max_episode_steps is the task's own limit, so that spec and TimeLimit agree with the task (the
# task ends the episode at the same step; -v0 keeps None: a registered id never changes).
_MAX_STEPS = 300  # TaskConfig().max_steps; siege_mj.config is not imported for it (tests check)
for _name, _backend in (("Siege", "mujoco"), ("SiegeKinematic", "kinematic")):
    register(
        id=f"siege_mj/{_name}-v1",
        entry_point="siege_mj.envs.gym_env:SiegeEnv",
        vector_entry_point="siege_mj.envs.vector:make_vector_env",
        max_episode_steps=_MAX_STEPS,
        kwargs={"backend": _backend, "info_format": "flat"},
    )

# The suite's named tasks (siege_mj/task/suite.py): siege_mj/<Name>-v1 on MuJoCo, flat infos;
# backend="kinematic" where the task allows it.
from siege_mj.task.suite import TASKS as _TASKS  # noqa: E402

for _task in _TASKS.values():
    register(
        id=_task.gym_id,
        entry_point="siege_mj.envs.gym_env:SiegeEnv",
        vector_entry_point="siege_mj.envs.vector:make_vector_env",
        max_episode_steps=_task.task.max_steps,
        kwargs={"backend": "mujoco", "info_format": "flat", "task": _task.name},
    )


def parallel_env(backend: str = "mujoco", task=None, **task_overrides):
    """The siege task as a PettingZoo ``ParallelEnv``, one agent per pursuer.

    See :class:`siege_mj.envs.pettingzoo_env.SiegeParallelEnv`; ``render_mode`` and task options
    (``n_pursuers=4``, ``scenarios="paper"``, ...) are keyword arguments.
    """
    from siege_mj.envs.pettingzoo_env import SiegeParallelEnv

    return SiegeParallelEnv(backend=backend, task=task, **task_overrides)


def dm_env(backend: str = "mujoco", task=None, **task_overrides):
    """The siege task as a ``dm_env.Environment`` in dm_control's style.

    See :class:`siege_mj.envs.dmenv.SiegeDmEnv`; ``seed`` and task options are keyword arguments.
    """
    from siege_mj.envs.dmenv import SiegeDmEnv

    return SiegeDmEnv(backend=backend, task=task, **task_overrides)


# The algorithms register their [train] settings (siege_mj.config.ALGORITHM_CONFIGS), which every
# reader of a [train] table needs: a process that imports only siege_mj.config can still read one.
from siege_mj import algorithms as _algorithms  # noqa: E402, F401
