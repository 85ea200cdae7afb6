"""The siege task as vector environments: W worlds in one batched simulation.

- :class:`SiegeVectorEnv`: a ``gymnasium.vector.VectorEnv`` (``gymnasium.make_vec("siege_mj/Siege-v0",
  num_envs=W)`` builds it through the ids' ``vector_entry_point``).
- :class:`SiegeVecEnv`: a stable-baselines3 ``VecEnv``, so SB3 algorithms train on W worlds.

Both run :class:`WorldRunner`: world w seeded s plays exactly the episodes a ``SiegeEnv`` seeded s
plays, across autoresets (its episode seeds come from a generator seeded s, as the single env's
``reset()`` draws them), with the same observations, rewards and outcomes.

Autoreset is **same-step** (``gymnasium.vector.AutoresetMode.SAME_STEP``, SB3's convention): when a
world's episode ends, ``step`` returns the first observation of its next episode, and the last
observation of the ended one is in the infos (Gymnasium: ``infos["final_obs"]`` with the single
env's whole last info in ``infos["final_info"]``, masked by ``infos["_final_obs"]``; SB3:
``infos[w]["terminal_observation"]``).
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

from siege_mj.config import TaskConfig, task_overrides
from siege_mj.envs.infos import INFO_FORMATS, flat_infos
from siege_mj.sim.dynamics import vehicle_dynamics
from siege_mj.task.observation import observation_bounds
from siege_mj.task.suite import task_config
from siege_mj.task.worlds import SiegeWorlds, check_reset_seed

_EPISODE_SEED_BOUND = 2**31 - 1  # SiegeEnv.reset draws episode seeds below this


class WorldRunner:
    """W worlds with per-world episode seeds and same-step autoreset.

    ``seed(s)`` gives world w the generator a ``SiegeEnv`` gets from ``reset(seed=s + w)``; the
    first episode of world w is then scenario s + w and each later one a draw of that generator.
    """

    def __init__(
        self,
        config: TaskConfig,
        backend: str,
        n_worlds: int,
        nthread: int | None = None,
    ) -> None:
        if isinstance(n_worlds, bool) or not isinstance(n_worlds, int | np.integer) or n_worlds < 1:
            raise ValueError(f"num_envs must be an integer >= 1, got {n_worlds!r}")
        self.config = config
        self._dynamics = vehicle_dynamics(config.vehicle)
        self.backend = backend
        self.max_episode_steps: int | None = None  # a TimeLimit over the task's own end
        self.worlds = SiegeWorlds(config, backend, int(n_worlds), nthread)
        self.n_worlds = self.worlds.n_worlds
        self.rngs: list[np.random.Generator] = [seeding.np_random()[0] for _ in range(n_worlds)]
        # The infos' fixed parts: every key's mask (all worlds; read-only, shared) and term names.
        self._every_world = np.ones(self.n_worlds, dtype=bool)
        self._every_world.setflags(write=False)
        self._term_names = self.worlds.reward.term_names
        self._term_masks = {f"_{name}": self._every_world for name in self._term_names}

    def reset(self, seed: int | Sequence[int | None] | None = None) -> np.ndarray:
        """Start an episode in every world; ``seed``: an int (world w gets seed + w), one seed
        (or None) per world, or None (each world draws from its generator)."""
        w = self.n_worlds
        if seed is None or isinstance(seed, int | np.integer):
            seeds: list[int | None] = (
                [None] * w if seed is None else [int(seed) + i for i in range(w)]
            )
        else:
            seeds = list(seed)
            if len(seeds) != w:
                raise ValueError(f"got {len(seeds)} seeds for {w} worlds")
        episode_seeds = []
        for world, s in enumerate(seeds):
            if s is not None:
                self.rngs[world] = seeding.np_random(int(s))[0]
            episode_seeds.append(int(s) if s is not None else self._draw(world))
        self.worlds.reset(np.arange(w), episode_seeds)
        return self.worlds.observations.copy()

    def _draw(self, world: int) -> int:
        return int(self.rngs[world].integers(_EPISODE_SEED_BOUND))

    def step(
        self, actions: np.ndarray, active: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """One control step of every world (or of the ``active`` ones; the others keep their
        state and get reward 0) with (W, 2n) actions in [-1, 1].

        Returns observations, rewards, terminated, truncated, the indices of the worlds whose
        episode ended this step and their last observations.
        """
        worlds = self.worlds
        commands = self._dynamics.actions_to_commands(actions, self.config.n_pursuers, worlds=True)
        if commands.shape[0] != self.n_worlds:
            raise ValueError(
                f"actions must have one row per world ({self.n_worlds}), got {commands.shape[0]}"
            )
        if active is None:
            worlds.step(commands)
            rewards = worlds.rewards.copy()
            terminated, truncated = worlds.terminated, worlds.truncated
        else:
            if active.any():
                worlds.step(commands, active=active)
            rewards = np.where(active, worlds.rewards, 0.0)
            terminated, truncated = worlds.terminated & active, worlds.truncated & active
        if self.max_episode_steps is not None:  # as Gymnasium's TimeLimit: cut, and mark it
            cut = worlds.steps >= self.max_episode_steps
            truncated = truncated | (cut if active is None else cut & active)
        ended = np.flatnonzero(terminated | truncated)
        final_observations = worlds.observations[ended].copy()
        return worlds.observations, rewards, terminated, truncated, ended, final_observations

    def restart(self, ended: np.ndarray) -> None:
        """Start the next episode of each of ``ended`` (after their infos were read)."""
        if ended.size:
            self.worlds.reset(ended, [self._draw(int(w)) for w in ended])

    def step_infos(self) -> dict[str, Any]:
        """Gymnasium-style infos of the last step: per-world arrays, each with its ``_key`` mask
        (the keys every step has; the full single-env info of world w is ``worlds.info(w)``)."""
        worlds, j, every = self.worlds, self.worlds.judgement, self._every_world
        terms = {name: j.terms[:, k].copy() for k, name in enumerate(self._term_names)}
        terms.update(self._term_masks)
        return {
            "time_s": worlds.time_s.copy(),
            "_time_s": every,
            "reward_terms": terms,
            "_reward_terms": every,
            "individual_rewards": j.individual.copy(),
            "_individual_rewards": every,
            "cooperative_reward": j.cooperative.copy(),
            "_cooperative_reward": every,
            "target_evading": worlds.target_evading.copy(),
            "_target_evading": every,
            "distances_m": j.distances.copy(),
            "_distances_m": every,
            "target_inside_polygon": j.inside.copy(),
            "_target_inside_polygon": every,
            "encircled": j.encircled.copy(),
            "_encircled": every,
            "captured_now": j.captured_now.copy(),
            "_captured_now": every,
            "episode_seed": worlds.seeds.copy(),
            "_episode_seed": every,
        }

    def final_infos(self, ended: np.ndarray) -> dict[str, Any]:
        """Gymnasium-style ``final_info`` of the ``ended`` worlds (the ``-v0`` infos): ``outcome``
        and the ``episode`` metrics as arrays (``None`` times are NaN), masked to those worlds.
        The ``-v1`` final infos are the flat ones (:func:`siege_mj.envs.infos.flat_infos`)."""
        worlds, w = self.worlds, self.n_worlds
        mask = np.zeros(w, dtype=bool)
        mask[ended] = True
        outcome = np.full(w, None, dtype=object)
        outcome[ended] = [worlds.outcome(int(k)) for k in ended]
        episode = {
            "seed": worlds.seeds.copy(),
            "outcome": outcome,
            "success": outcome == "captured",
            "steps": worlds.steps.copy(),
            "duration_s": worlds.steps * self.config.control_dt_s,
            "capture_time_s": worlds.capture_time_s.copy(),
            "formation_time_s": worlds.formation_time_s.copy(),
            "path_length_m": worlds.path_length_m.copy(),
        }
        return _masked({"outcome": outcome, "episode": episode}, mask)


def _autoreset_mode(mode: AutoresetMode | str, info_format: str) -> AutoresetMode:
    """``mode`` as an ``AutoresetMode`` (its value, e.g. ``"NextStep"``, is accepted too)."""
    allowed = (AutoresetMode.SAME_STEP, AutoresetMode.NEXT_STEP)
    try:
        chosen = AutoresetMode(mode)
    except ValueError:
        chosen = None
    if chosen not in allowed:
        raise ValueError(
            f"autoreset_mode must be one of {[m.value for m in allowed]}, got {mode!r}"
        )
    mode = chosen
    if mode == AutoresetMode.NEXT_STEP and info_format != "flat":
        raise ValueError(
            "autoreset_mode=NEXT_STEP needs the flat infos of the -v1 ids (info_format='flat')"
        )
    return mode


def _masked(values: dict[str, Any], mask: np.ndarray) -> dict[str, Any]:
    """``values`` with Gymnasium's ``_key`` mask beside every key, nested dicts included."""
    out: dict[str, Any] = {}
    for key, value in values.items():
        out[key] = _masked(value, mask) if isinstance(value, dict) else value
        out[f"_{key}"] = mask
    return out


def _spaces(config: TaskConfig) -> tuple[gym.spaces.Box, gym.spaces.Box]:
    low, high = observation_bounds(config.observation, config.n_pursuers)
    observation = gym.spaces.Box(low, high, dtype=np.float32)
    action = gym.spaces.Box(-1.0, 1.0, shape=(2 * config.n_pursuers,), dtype=np.float32)
    return observation, action


class SiegeVectorEnv(gym.vector.VectorEnv):
    """``num_envs`` siege worlds as one ``gymnasium.vector.VectorEnv`` (same-step autoreset).

    ``backend``: ``mujoco`` (one ``mujoco.batch.Batch`` on ``nthread`` threads, default :func:`siege_mj.cores.default_threads`)
    or ``kinematic`` (eq. 1 in numpy). Task options are keyword arguments, as for ``SiegeEnv``.
    Infos hold per-world arrays of the step just taken, each with its ``_key`` mask (``time_s``,
    ``reward_terms``, ``individual_rewards``, ``cooperative_reward``, ``target_evading``,
    ``distances_m``, ``target_inside_polygon``, ``encircled``, ``captured_now``,
    ``episode_seed``); where an episode ended this step, ``final_obs`` (its last observation) and
    ``final_info`` (``outcome`` and the ``episode`` metrics, NaN for a time that did not occur),
    masked by ``_final_obs``/``_final_info``. The whole single-env info of world w's last step is
    ``env.worlds.info(w)`` until the next step. A world whose MuJoCo simulation fails ends
    truncated with outcome ``diverged``.
    """

    metadata: ClassVar[dict[str, Any]] = {
        "autoreset_mode": AutoresetMode.SAME_STEP,
        "render_modes": ["rgb_array"],
        "render_fps": 10,
    }

    def __init__(
        self,
        num_envs: int = 1,
        backend: str = "mujoco",
        task: TaskConfig | str | None = None,
        nthread: int | None = None,
        info_format: str = "rich",
        render_mode: str | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.SAME_STEP,
        max_episode_steps: int | None = None,
        **overrides: Any,
    ) -> None:
        if info_format not in INFO_FORMATS:
            raise ValueError(f"info_format must be one of {INFO_FORMATS}, got {info_format!r}")
        self.autoreset_mode = _autoreset_mode(autoreset_mode, info_format)
        self.metadata = {**type(self).metadata, "autoreset_mode": self.autoreset_mode}
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(
                f"render_mode must be one of {self.metadata['render_modes']} or None, got "
                f"{render_mode!r}"
            )
        self.render_mode = render_mode
        self._renderer: Any = None
        self.flat_infos = info_format == "flat"
        self.config = task_overrides(task_config(task, backend), overrides)
        self.runner = WorldRunner(self.config, backend, num_envs, nthread)
        if max_episode_steps is not None:
            if not self.flat_infos:
                raise ValueError("max_episode_steps needs the flat infos (info_format='flat')")
            self.runner.max_episode_steps = int(max_episode_steps)
        self.num_envs = self.runner.n_worlds
        self.single_observation_space, self.single_action_space = _spaces(self.config)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)

    @property
    def worlds(self) -> SiegeWorlds:
        """The task in every world (its per-world state and results)."""
        return self.runner.worlds

    def reset(
        self,
        *,
        seed: int | list[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[np.ndarray, dict[str, Any]]:
        for value in seed if isinstance(seed, list | tuple) else [seed]:
            check_reset_seed(value)  # gymnasium's own error names no argument
        if seed is not None:
            self._np_random, self._np_random_seed = seeding.np_random(
                seed if isinstance(seed, int) else None
            )
        observations = self.runner.reset(seed)
        self._autoreset = np.zeros(self.num_envs, dtype=bool)
        if self.flat_infos:
            return observations, flat_infos(self.worlds, at_reset=~self._autoreset)
        return observations, {"episode_seed": self.worlds.seeds.copy()}

    def step(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        if self.autoreset_mode == AutoresetMode.NEXT_STEP:
            return self._step_next(actions)
        if self.flat_infos:
            return self._step_same_flat(actions)
        runner = self.runner
        _, rewards, terminated, truncated, ended, final = runner.step(actions)
        infos = runner.step_infos()
        if ended.size:
            final_obs = np.zeros_like(self.worlds.observations)
            final_obs[ended] = final
            infos["final_info"] = runner.final_infos(ended)
            infos["final_obs"] = final_obs
            infos["_final_obs"] = infos["_final_info"] = infos["final_info"]["_outcome"]
        runner.restart(ended)
        return self.worlds.observations.copy(), rewards, terminated, truncated, infos

    def _step_same_flat(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Same-step autoreset with the single env's flat infos, stacked as Gymnasium's
        ``SyncVectorEnv`` stacks them: an ended world's info is its next episode's reset info,
        its last step's info is in ``final_info`` and its last observation in ``final_obs`` (an
        object array), both masked to the ended worlds."""
        runner = self.runner
        _, rewards, terminated, truncated, ended, final = runner.step(actions)
        mask = np.zeros(self.num_envs, dtype=bool)
        mask[ended] = True
        if ended.size:
            last = flat_infos(self.worlds, at_reset=np.zeros(self.num_envs, dtype=bool))
            final_info = {
                key: np.where(mask.reshape(-1, *[1] * (value.ndim - 1)), value, 0).astype(
                    value.dtype
                )
                for key, value in last.items()
                if not key.startswith("_")
            }
            final_info.update({f"_{key}": mask for key in list(final_info)})
            final_obs = np.full(self.num_envs, None, dtype=object)
            for k, world in enumerate(ended.tolist()):
                final_obs[world] = final[k]
        runner.restart(ended)
        infos = flat_infos(self.worlds, at_reset=mask)  # an ended world's: its reset info
        if ended.size:
            infos.update(
                final_obs=final_obs, _final_obs=mask, final_info=final_info, _final_info=mask
            )
        return self.worlds.observations.copy(), rewards, terminated, truncated, infos

    def _step_next(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Next-step autoreset (Gymnasium's default): a world whose episode ended at the last
        step ignores this step's action and starts its next episode (reward 0, not done, its
        reset info); the others step."""
        runner, pending = self.runner, self._autoreset
        runner.restart(np.flatnonzero(pending))
        _, rewards, terminated, truncated, _, _ = runner.step(actions, active=~pending)
        infos = flat_infos(self.worlds, at_reset=pending)
        self._autoreset = terminated | truncated
        return self.worlds.observations.copy(), rewards, terminated.copy(), truncated.copy(), infos

    def render(self) -> tuple[np.ndarray, ...] | None:
        """``rgb_array``: one top-down RGB frame per world (a tuple, as Gymnasium's
        ``SyncVectorEnv`` returns), the vehicles drawn at each world's true poses."""
        if self.render_mode is None:
            return None
        from siege_mj.sim.rendering import PoseRenderer

        if self._renderer is None:
            self._renderer = PoseRenderer(self.worlds.vehicles, vehicle_spec=self.config.vehicle)
        return tuple(self._renderer.render(poses) for poses in self.worlds.poses)

    def close_extras(self, **kwargs: Any) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


def make_vector_env(num_envs: int = 1, backend: str = "mujoco", **kwargs: Any) -> SiegeVectorEnv:
    """The ids' ``vector_entry_point``: ``gymnasium.make_vec(id, num_envs=W, **task_options)``.

    ``max_episode_steps`` (the ``-v1`` ids register the task's 300) cuts episodes as ``gym.make``'s
    TimeLimit does, so that each world is ``gym.make(id)`` exactly."""
    return SiegeVectorEnv(num_envs, backend, **kwargs)


@functools.cache
def _flat_vec_env() -> type:
    """An SB3 ``VecEnv`` base for envs computed as arrays, with no env objects to reach into."""
    from stable_baselines3.common.vec_env import VecEnv

    class _FlatVecEnv(VecEnv):
        render_mode = None  # nothing to render: SB3 asks every VecEnv

        def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
            return [getattr(self, attr_name)] * len(self._indices(indices))

        def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
            setattr(self, attr_name, value)

        def env_method(
            self, method_name: str, *args: Any, indices: Any = None, **kwargs: Any
        ) -> list[Any]:
            raise AttributeError(f"{type(self).__name__} has no env objects ({method_name!r})")

        def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
            return [False] * len(self._indices(indices))

        def _indices(self, indices: Any) -> list[int]:
            if indices is None:
                return list(range(self.num_envs))
            return [indices] if isinstance(indices, int) else list(indices)

    return _FlatVecEnv


@functools.cache
def _sb3_vec_env_class() -> type:
    class _SiegeVecEnv(_flat_vec_env()):  # type: ignore[misc]
        """``n_envs`` siege worlds as one stable-baselines3 ``VecEnv`` (batched simulation).

        Infos are SB3's list of dicts. ``info_format="flat"`` (default): every world's info is
        the single ``-v1`` env's flat info (:mod:`siege_mj.envs.infos`: ``is_success``,
        ``TimeLimit.truncated``, ``outcome`` as an index, the ``siege_*`` metrics), plus
        ``terminal_observation`` where an episode ended; ``episode`` is left to ``VecMonitor``.
        ``"rich"``: where an episode ended, the ``-v0`` env's last info (``outcome`` as a name,
        ``episode`` metrics) with ``terminal_observation`` and ``TimeLimit.truncated``; running
        worlds get empty dicts (what the training runs log).
        """

        def __init__(
            self,
            n_envs: int,
            backend: str = "mujoco",
            task: TaskConfig | None = None,
            nthread: int | None = None,
            seed: int = 0,
            info_format: str = "flat",
        ) -> None:
            if info_format not in INFO_FORMATS:
                raise ValueError(f"info_format must be one of {INFO_FORMATS}, got {info_format!r}")
            self.flat_infos = info_format == "flat"
            self.config = task or TaskConfig()
            self.runner = WorldRunner(self.config, backend, n_envs, nthread)
            observation_space, action_space = _spaces(self.config)
            self.num_envs = self.runner.n_worlds  # SB3's __init__ reads get_attr("render_mode")
            super().__init__(self.runner.n_worlds, observation_space, action_space)
            self._seeds: int | list[int | None] | None = seed
            self._actions: np.ndarray | None = None

        @property
        def worlds(self) -> SiegeWorlds:
            return self.runner.worlds

        def reset(self) -> np.ndarray:
            observations = self.runner.reset(self._seeds)
            self._seeds = None  # later resets draw from each world's generator
            self._reset_seeds()
            self._reset_options()
            return observations

        def seed(self, seed: int | None = None) -> list[int | None]:
            self._seeds = seed
            return [None if seed is None else seed + i for i in range(self.num_envs)]

        def step_async(self, actions: np.ndarray) -> None:
            self._actions = actions

        def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
            assert self._actions is not None, "step_async first"
            runner = self.runner
            _, rewards, terminated, truncated, ended, final = runner.step(self._actions)
            if self.flat_infos:
                infos = _rows(flat_infos(self.worlds, np.zeros(self.num_envs, dtype=bool)))
            else:
                infos = [{} for _ in range(self.num_envs)]
            for k, world in enumerate(ended.tolist()):
                if not self.flat_infos:
                    infos[world] = self.worlds.info(world)
                    infos[world]["TimeLimit.truncated"] = bool(
                        truncated[world] and not terminated[world]
                    )
                infos[world]["terminal_observation"] = final[k]
            runner.restart(ended)
            dones = terminated | truncated
            return self.worlds.observations.copy(), rewards.astype(np.float32), dones, infos

        def close(self) -> None:
            pass

    _SiegeVecEnv.__name__ = _SiegeVecEnv.__qualname__ = "SiegeVecEnv"
    return _SiegeVecEnv


def SiegeVecEnv(
    n_envs: int,
    backend: str = "mujoco",
    task: TaskConfig | None = None,
    nthread: int | None = None,
    seed: int = 0,
    info_format: str = "flat",
) -> Any:
    """A stable-baselines3 ``VecEnv`` of ``n_envs`` batched siege worlds (world w seeded seed + w);
    ``info_format``: ``flat`` (the ``-v1`` infos) or ``rich`` (what the training runs log)."""
    return _sb3_vec_env_class()(n_envs, backend, task, nthread, seed, info_format)


def _rows(infos: dict[str, Any]) -> list[dict[str, Any]]:
    """Vector infos (arrays with ``_key`` masks) as one dict per world, values as the single
    env gives them (Python numbers, arrays)."""
    keys = [key for key in infos if not key.startswith("_")]
    n = len(infos[keys[0]])
    return [{key: _item(infos[key][w]) for key in keys} for w in range(n)]


def _item(value: Any) -> Any:
    return value.item() if isinstance(value, np.generic) else value
