"""What every adapter shares: the task built from keyword options, and the live MuJoCo objects."""

from __future__ import annotations

from typing import Any

from siege_mj.config import TaskConfig, task_overrides
from siege_mj.task.suite import task_config
from siege_mj.task.task import SiegeTask


class TaskAccess:
    """Mixin of the Gymnasium, PettingZoo and dm_env adapters (``self.task``, ``self.config``)."""

    task: SiegeTask
    config: TaskConfig

    def _make_task(
        self, backend: str, task: TaskConfig | str | None, overrides: dict[str, Any]
    ) -> TaskConfig:
        """Build ``self.task`` from a TaskConfig or a suite task's name (default: the defaults)
        and keyword overrides."""
        if not isinstance(backend, str):
            raise TypeError(
                f"backend must be a string ('mujoco' or 'kinematic'), got {backend!r:.60}"
            )
        self.config = task_overrides(task_config(task, backend), overrides)
        self.task = SiegeTask(self.config, backend)
        return self.config

    @property
    def model(self) -> Any:
        """The live ``mujoco.MjModel`` (MuJoCo backend only)."""
        return self._mujoco_backend().model

    @property
    def data(self) -> Any:
        """The live ``mujoco.MjData`` (MuJoCo backend only)."""
        return self._mujoco_backend().data

    def _mujoco_backend(self) -> Any:
        if not hasattr(self.task.backend, "model"):
            raise AttributeError(
                "the kinematic backend has no MuJoCo model; use the mujoco backend "
                "(siege_mj/Siege-v0, backend='mujoco')"
            )
        return self.task.backend
