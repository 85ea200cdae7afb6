"""Gymnasium environment of the siege task (``siege_mj/Siege-v0``/``-v1`` and
``siege_mj/SiegeKinematic-v0``/``-v1``; ``-v1`` = flat infos, :mod:`siege_mj.envs.infos`)."""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

from siege_mj.config import CaptureConfig, TaskConfig
from siege_mj.envs.access import TaskAccess
from siege_mj.envs.infos import INFO_FORMATS, flat_info
from siege_mj.sim.rendering import HumanWindow, TaskFrameRenderer
from siege_mj.task.observation import observation_bounds
from siege_mj.task.worlds import check_reset_seed


class SiegeEnv(TaskAccess, gym.Env):
    """n pursuers (one flat action) against one scripted evader.

    Action: 2n values in [-1, 1], pursuer by pursuer (v, ω), mapped to v ∈ [0, 0.5] m/s and
    ω ∈ [-1, 1] rad/s; out-of-range values are clipped, NaN/inf raises ValueError naming the entry.
    Observation: eq. (12), see :mod:`siege_mj.task.observation`. Reward: :mod:`siege_mj.task.reward`; its terms
    are in ``info["reward_terms"]`` and ``info["reward_weights"]``. The final step's info carries
    ``outcome`` and the ``episode`` metrics (``info_format="rich"``, the ``-v0`` ids). With
    ``info_format="flat"`` (the ``-v1`` ids) every info has the same keys, numbers and fixed-shape
    arrays only, the metrics as ``siege_*`` keys (:mod:`siege_mj.envs.infos`), so SB3's Monitor and
    Gymnasium's RecordEpisodeStatistics own ``info["episode"]``.

    ``reset(seed=s)`` plays scenario ``s`` (the same start for every algorithm; any whole number
    >= 0, beyond 64 bits too: numpy's ``SeedSequence`` takes it whole); without a seed the episode
    seed is drawn from the env's generator. Task options are keyword arguments
    (``n_pursuers=4``, ``scenarios="paper"``, ``reward={"kind": "shaped"}``, ...) or a ``task``;
    an unknown one is a TypeError (:class:`siege_mj.config.UnknownOptionError`). The ``-v1`` ids
    register ``max_episode_steps`` = the task's ``max_steps`` (300); with ``max_steps=N`` pass
    ``max_episode_steps=N`` to ``gym.make`` as well, or its TimeLimit cuts at 300.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array", "human"], "render_fps": 10}

    def __init__(
        self,
        backend: str = "mujoco",
        task: TaskConfig | None = None,
        render_mode: str | None = None,
        info_format: str = "rich",
        **overrides: Any,
    ) -> None:
        if info_format not in INFO_FORMATS:
            raise ValueError(f"info_format must be one of {INFO_FORMATS}, got {info_format!r}")
        self.info_format = info_format
        config = self._make_task(backend, task, overrides)
        n = config.n_pursuers
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(2 * n,), dtype=np.float32)
        low, high = observation_bounds(config.observation, n)
        self.observation_space = gym.spaces.Box(low, high, dtype=np.float32)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be one of {self.metadata['render_modes']}, got {render_mode!r}"
            )
        self.render_mode = render_mode
        # Frames are drawn lazily: no OpenGL context is made until the first render().
        self._renderer = TaskFrameRenderer(self.task) if render_mode == "rgb_array" else None
        fps = self.metadata["render_fps"]
        self._window = HumanWindow(self.task, fps) if render_mode == "human" else None

    def set_capture(self, capture: CaptureConfig) -> None:
        """Change the capture condition from the next step on (a training curriculum uses this)."""
        self.config = dataclasses.replace(self.config, capture=capture)
        self.task.config = self.config

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        seed = check_reset_seed(seed)
        super().reset(seed=seed)
        episode_seed = seed if seed is not None else int(self.np_random.integers(2**31 - 1))
        observation, info = self.task.reset(episode_seed)
        if self.info_format == "flat":
            info = flat_info(self.task.worlds, 0, at_reset=True)
        return observation, info

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        result = self.task.step(self.task.dynamics.actions_to_commands(action, self.task.n))
        info = (
            flat_info(self.task.worlds, 0, at_reset=False)
            if self.info_format == "flat"
            else result.info
        )
        return result.observation, result.reward, result.terminated, result.truncated, info

    def render(self) -> np.ndarray | None:
        """``rgb_array``: an RGB frame from the top-down camera; ``human``: the frame shown in a
        window (None returned)."""
        if self._window is not None:
            self._window.show()
        return self._renderer.render() if self._renderer is not None else None

    def close(self) -> None:
        for renderer in (self._renderer, self._window):
            if renderer is not None:
                renderer.close()
