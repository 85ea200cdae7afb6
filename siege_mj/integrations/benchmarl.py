"""The suite's tasks as BenchMARL tasks (``pip install siege-mj[benchmarl]``)::

    from benchmarl.algorithms import MappoConfig
    from benchmarl.experiment import Experiment, ExperimentConfig
    from benchmarl.models.mlp import MlpConfig

    from siege_mj.integrations.benchmarl import SiegeTask

    task = SiegeTask.RANDOM3.get_task()  # or get_task(config={...}) with your own options
    task.config["backend"] = "kinematic"  # the fast twin; "mujoco" is the default
    Experiment(
        task=task,
        algorithm_config=MappoConfig.get_from_yaml(),
        model_config=MlpConfig.get_from_yaml(),
        critic_model_config=MlpConfig.get_from_yaml(),
        seed=0,
        config=ExperimentConfig.get_from_yaml(),
    ).run()

One member per named task (``SiegeTask.PAPER``, ``RANDOM4``, ``NOISYSENSING6``, ...: the suite's
names upper-cased), built from :data:`siege_mj.task.suite.TASKS`, so a task added to the suite is
here too. The task class is BenchMARL's PettingZoo class in substance (the env is TorchRL's
``PettingZooWrapper``, see :mod:`siege_mj.integrations.torchrl_marl`); what differs:

- configs come from :func:`~siege_mj.integrations.torchrl_marl.default_config`, not from a YAML
  file in BenchMARL's ``conf/task`` folder (``get_from_yaml(path)`` still reads a file you name);
- continuous actions only (the pursuers' (v, ω) commands);
- ``log_info`` adds the capture rate of the episodes each collection ended
  (``collection/siege/success_rate``; BenchMARL's own info logging averages ``is_success`` over
  steps, not episodes).

BenchMARL's Hydra entry point (``benchmarl/run.py task=...``) lists only its own tasks; use the
Python API as above.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

try:
    from benchmarl.environments.common import Task, TaskClass
    from benchmarl.utils import _read_yaml_config
except ModuleNotFoundError as err:
    raise ModuleNotFoundError(
        f"siege_mj.integrations.benchmarl needs BenchMARL ({err}): pip install 'siege-mj[benchmarl]' "
        "in a venv of its own (BenchMARL pins torchrl<0.12; scripts/client_checks.sh builds one)",
        name=err.name,
    ) from err

from siege_mj.integrations import torchrl_marl


class SiegeClass(TaskClass):
    """How BenchMARL builds and reads a siege task (see the module docstring)."""

    def get_env_fun(
        self,
        num_envs: int,
        continuous_actions: bool,
        seed: int | None,
        device: Any,
    ) -> Callable[[], Any]:
        """One env per call; BenchMARL batches it (``num_envs`` is for vectorised envs)."""
        if not continuous_actions:
            raise ValueError("siege tasks have continuous actions only")
        config = dict(self.config)
        return lambda: torchrl_marl.make_env(config, seed=seed, device=device)

    def supports_continuous_actions(self) -> bool:
        return True

    def supports_discrete_actions(self) -> bool:
        return False

    def has_render(self, env: Any) -> bool:
        return True

    def max_steps(self, env: Any) -> int:
        return torchrl_marl.max_steps(self.config)

    def group_map(self, env: Any) -> dict[str, list[str]]:
        return env.group_map

    def observation_spec(self, env: Any) -> Any:
        return torchrl_marl.observation_spec(env)

    def info_spec(self, env: Any) -> Any:
        return torchrl_marl.info_spec(env)

    def state_spec(self, env: Any) -> Any:
        return torchrl_marl.state_spec(env)

    def action_spec(self, env: Any) -> Any:
        return env.full_action_spec

    def action_mask_spec(self, env: Any) -> Any:
        return torchrl_marl.action_mask_spec(env)

    @staticmethod
    def env_name() -> str:
        return "siege_mj"

    @staticmethod
    def log_info(batch: Any) -> dict[str, float]:
        """The episodes the collection ended and their capture rate."""
        return {
            f"collection/siege/{key}": value
            for key, value in torchrl_marl.episode_outcomes(batch).items()
        }


class _SiegeTaskBase(Task):
    """Members come from the suite (:data:`SiegeTask`); configs from ``default_config``."""

    @staticmethod
    def associated_class() -> type[TaskClass]:
        return SiegeClass

    @property
    def task_name(self) -> str:
        """The suite's name of this member's task (``RANDOM4`` -> ``Random4``)."""
        return _SUITE_NAMES[self.name]

    def get_from_yaml(self, path: str | None = None) -> TaskClass:
        """The task with its default config, or with the config in the YAML file ``path``."""
        config = torchrl_marl.default_config(self.task_name)
        if path is not None:
            config = _read_yaml_config(path)
        return self.get_task(config=config)


_SUITE_NAMES = {torchrl_marl.member_name(name): name for name in torchrl_marl.task_names()}
# Enum's functional form subclasses _SiegeTaskBase: a member per suite task, created at import.
SiegeTask = _SiegeTaskBase(
    "SiegeTask",
    [(member, None) for member in _SUITE_NAMES],
    module=__name__,
    qualname="SiegeTask",
)
