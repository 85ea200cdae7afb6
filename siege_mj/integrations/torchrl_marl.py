"""A suite task as TorchRL-based multi-agent trainers read it (BenchMARL's ``TaskClass`` methods, as
plain functions): its config, its env, the specs of its observations, state and infos, and its
success rate.

The env is TorchRL's ``PettingZooWrapper`` over :func:`siege_mj.envs.siege_v1.parallel_env`, as
BenchMARL's own PettingZoo tasks build theirs: one group ``pursuer`` (PettingZoo's ``pursuer_i``
naming), categorical actions (ours are continuous, so it changes nothing), the global state
(``state()``, un-rotated) for centralised critics, and no action masks (every pursuer acts at every
step, and all of them end together). torchrl is imported inside the functions that need it.

A config is a plain dict, as BenchMARL keeps task configs: ``task`` (a suite name, ``siege-mj
tasks``), ``backend``, ``agent_observation``, ``max_cycles`` (the episode limit, which evaluation
rollouts also use), and any task option (``n_pursuers``, ``shuffle_pursuers``, ...).
"""

from __future__ import annotations

from typing import Any

from siege_mj.envs import siege_v1
from siege_mj.task import suite

GROUP = "pursuer"  # TorchRL groups pursuer_0..pursuer_{n-1} under their common prefix


def task_names() -> list[str]:
    """The suite's task names, in registration order: one BenchMARL task each."""
    return suite.names()


def member_name(task: str) -> str:
    """The enum member name of a task (``Random4`` -> ``RANDOM4``; BenchMARL lower-cases it back
    for its config files, so the suite's spelling is kept in :func:`default_config`)."""
    return task.upper()


def default_config(task: str) -> dict[str, Any]:
    """A task's default config: the named task on its first backend (MuJoCo where it runs), with
    ego observations (the same network serves every pursuer and team size: BenchMARL shares one
    policy across a group by default) and the task's own episode limit."""
    named = suite.get(task)
    return {
        "task": named.name,
        "backend": named.backends[0],
        "agent_observation": "ego",
        "max_cycles": named.task.max_steps,
    }


def parallel_env(config: dict[str, Any], render_mode: str | None = None) -> Any:
    """The PettingZoo env a config describes."""
    return siege_v1.parallel_env(render_mode=render_mode, **config)


def make_env(
    config: dict[str, Any],
    seed: int | None = None,
    device: Any = "cpu",
    render_mode: str | None = "rgb_array",
) -> Any:
    """TorchRL's ``PettingZooWrapper`` over the config's env (frames are drawn only when
    ``render()`` is called)."""
    from torchrl.envs.libs.pettingzoo import PettingZooWrapper

    return PettingZooWrapper(
        parallel_env(config, render_mode),
        return_state=True,
        use_mask=False,
        categorical_actions=True,
        seed=seed,
        device=device,
    )


def max_steps(config: dict[str, Any]) -> int:
    """The longest episode: evaluation rollouts need not run past it."""
    return int(config["max_cycles"])


def _group_entries(env: Any, keep: str) -> Any:
    """The env's observation spec with only ``keep`` under each group and no global state."""
    spec = env.observation_spec.clone()
    for group in env.group_map:
        group_spec = spec[group]
        for key in list(group_spec.keys()):
            if key != keep:
                del group_spec[key]
        if group_spec.is_empty():
            del spec[group]
    if "state" in spec:
        del spec["state"]
    return spec


def observation_spec(env: Any) -> Any:
    """``(group, "observation")`` for each group."""
    return _group_entries(env, "observation")


def info_spec(env: Any) -> Any:
    """``(group, "info")``: the flat ``-v1`` infos of :mod:`siege_mj.envs.infos`."""
    return _group_entries(env, "info")


def state_spec(env: Any) -> Any:
    """The global state (``state``) that a centralised critic reads."""
    from torchrl.data import Composite

    return Composite({"state": env.observation_spec["state"].clone()})


def action_mask_spec(env: Any) -> Any:
    """Action masks in the env's specs, or None (siege has none: every pursuer always acts)."""
    spec = _group_entries(env, "action_mask")
    return None if spec.is_empty() else spec


def episode_outcomes(batch: Any) -> dict[str, float]:
    """Episodes that ended in ``batch`` (collected data, any leading dims) and the fraction of them
    that ended in a capture, read from the ``is_success`` info at their last step; an empty dict
    when none ended."""
    done = batch.get(("next", "done")).squeeze(-1)
    success = batch.get(("next", GROUP, "info", "is_success"))
    # Every pursuer carries the same info: the first one's flag is the episode's.
    success = success.reshape(*done.shape, -1)[..., 0]
    ended = int(done.sum())
    if not ended:
        return {}
    return {"episodes": float(ended), "success_rate": float(success[done].float().mean())}
