"""The siege task as a ``dm_env.Environment`` in dm_control's style (``siege_mj.dm_env``).

Why not ``dm_control.rl.control.Environment`` + a ``suite.base.Task``: ``control.Environment``
owns the stepping. Its ``step()`` is ``task.before_step`` → ``physics.step(n_sub_steps)`` →
``task.after_step``, with one fixed control for all ``n_sub_steps``, its own step-count time
limit and ``physics.reset_context()`` (``mj_resetData`` + ``mj_forward``) around the episode
initialisation. :class:`siege_mj.task.task.SiegeTask` already owns all of that: the MuJoCo backend
steps in segments so that commands reach the wheels ``actuation_latency_s`` late (the control
changes *between* substeps of one control step, which ``physics.step(n)`` with one ``set_control``
cannot express), the scripted evader acts before every step, contacts are settled after a reset,
MuJoCo warnings raise ``PhysicsDivergenceError``, and capture-hold, terminations and reward are
evaluated after it. Reusing ``control.Environment`` would mean either re-implementing that logic in
``Task`` hooks (a second copy of the step, which would drift from the Gymnasium and PettingZoo
envs) or running ``SiegeTask.step`` inside ``before_step`` and faking ``physics.step`` as a no-op
— and the kinematic backend (eq. 1) has no ``MjModel`` at all, so it would need a dummy physics.
Neither is clean, so :class:`SiegeDmEnv` implements ``dm_env.Environment`` directly over
``SiegeTask`` and follows dm_control's conventions instead: a dict of named observations, a
``BoundedArray`` action spec, ``step()`` after a LAST step (or on a fresh env) resets, and — for the
MuJoCo backend — ``.physics``, a ``dm_control.mujoco.Physics`` over the *live* ``MjData`` for
named indexing (``env.physics.named.data.qpos["pursuer0/root"]``) and ``physics.render``. That view
shares memory with the simulation: read it freely, but stepping or resetting through it bypasses
the task.
"""

from __future__ import annotations

import collections
from typing import Any

import dm_env
import numpy as np
from dm_env import specs

from siege_mj.config import TaskConfig
from siege_mj.envs.access import TaskAccess
from siege_mj.task.capture import pair_indices
from siege_mj.task.observation import observation_bounds, observation_parts, observe

# Every dm_env observation is the ``paper_bearing`` vector cut into its named blocks.
OBSERVATION_KIND = "paper_bearing"
OBSERVATION_KEYS = tuple(observation_parts(OBSERVATION_KIND, 3))


class SiegeDmEnv(TaskAccess, dm_env.Environment):
    """n pursuers (one joint action) against one scripted evader, as a ``dm_env.Environment``.

    Observation: an ``OrderedDict`` of float32 arrays, eq. (12) split along
    :mod:`siege_mj.task.observation`'s order — ``distances`` (n,) d_Pi in m, ``pair_distances`` (P,)
    d_ij and ``pair_angles`` (P,) θ_iTj in rad for the pairs (0,1), (0,2), ..., (n-2,n-1),
    ``speed_differences`` (n,) v_i − v_T in m/s, ``yaws`` (n+1,) pursuer yaws then the target's —
    plus ``target_bearing`` (n, 2): per pursuer, sin and cos of the target's bearing in its own
    frame. Concatenating the flattened values in this order gives exactly the ``paper_bearing``
    vector; the first five keys alone are the ``paper`` vector (eq. 12), whatever ``observation``
    says.
    Each spec is a ``BoundedArray`` with :func:`siege_mj.task.observation.observation_bounds`.

    Action: ``BoundedArray`` (2n,) float32 in [-1, 1], pursuer by pursuer (v, ω), mapped as in the
    Gymnasium env (:meth:`siege_mj.sim.dynamics.VehicleDynamics.actions_to_commands`). Reward: the team reward (float64,
    the Gymnasium env's). Discount: 1.0 on MID steps; a truncation (``timeout``) is a LAST step with
    discount 1.0, a termination (capture, collision, too far, escape) a LAST step with discount 0.0.
    The last step's task info (reward terms, ``outcome``, ``episode`` metrics) is in :attr:`info`.

    Seeding: episode k after construction (k = 0, 1, ...) plays scenario ``seed + k``, so
    ``dm_env(seed=s)``'s first episode is the Gymnasium env's ``reset(seed=s)``. ``seed=None``
    draws the base seed from OS entropy. :attr:`episode_seed` is the current episode's seed.
    """

    def __init__(
        self,
        backend: str = "mujoco",
        task: TaskConfig | None = None,
        seed: int | None = None,
        **overrides: Any,
    ) -> None:
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int | np.integer)):
            raise TypeError(f"seed must be an int or None, got {seed!r}")
        if seed is not None and seed < 0:
            raise ValueError(f"seed must be >= 0, got {seed}")
        config = self._make_task(backend, task, overrides)
        self.n = config.n_pursuers
        self.seed = (
            int(seed) if seed is not None else int(np.random.default_rng().integers(2**31 - 1))
        )
        self._episodes = 0
        self.episode_seed: int | None = None
        self.info: dict[str, Any] = {}
        self._reset_next_step = True

        low, high = observation_bounds(OBSERVATION_KIND, self.n)
        self._observation_spec: collections.OrderedDict[str, specs.BoundedArray] = (
            collections.OrderedDict()
        )
        start = 0
        for key, shape in observation_parts(OBSERVATION_KIND, self.n).items():
            size = int(np.prod(shape))
            self._observation_spec[key] = specs.BoundedArray(
                shape,
                np.float32,
                low[start : start + size].reshape(shape),
                high[start : start + size].reshape(shape),
                name=key,
            )
            start += size
        self._action_spec = specs.BoundedArray(
            (2 * self.n,), np.float32, -1.0, 1.0, name="pursuer_v_omega"
        )
        # dm_control's wrappers draw from env.task.random (action_noise.Wrapper), as its tasks
        # carry a RandomState seeded with the environment.
        self.task.random = np.random.RandomState(self.seed % 2**32)  # type: ignore[attr-defined]
        self._physics: Any = None
        if hasattr(self.task.backend, "model"):
            from dm_control import mujoco as dm_mujoco
            from dm_control.mujoco import wrapper

            # A view of the live MjData; built before any reset, so its mj_forward touches nothing.
            self._physics = dm_mujoco.Physics(wrapper.MjData(self.task.backend.data))

    # -- dm_control-style access -------------------------------------------------------------
    @property
    def physics(self):
        """A ``dm_control.mujoco.Physics`` over the live model/data (MuJoCo backend only)."""
        if self._physics is None:
            raise AttributeError(
                "the kinematic backend has no MuJoCo physics; use backend='mujoco'"
            )
        return self._physics

    @property
    def pair_indices(self) -> list[tuple[int, int]]:
        """Pursuer pairs (i, j) in the order of ``pair_distances`` and ``pair_angles``."""
        return list(pair_indices(self.n))

    # -- dm_env.Environment ------------------------------------------------------------------
    def _observation(self) -> collections.OrderedDict[str, np.ndarray]:
        s = self.task.state()
        vector = observe(
            OBSERVATION_KIND,
            s.target_pose,
            s.pursuer_poses,
            float(s.target_velocity[0]),
            s.pursuer_velocities[:, 0],
        )
        out: collections.OrderedDict[str, np.ndarray] = collections.OrderedDict()
        start = 0
        for key, spec in self._observation_spec.items():
            size = int(np.prod(spec.shape))
            out[key] = vector[start : start + size].reshape(spec.shape)
            start += size
        return out

    def reset(self) -> dm_env.TimeStep:
        self.episode_seed = self.seed + self._episodes
        self._episodes += 1
        _, self.info = self.task.reset(self.episode_seed)
        self._reset_next_step = False
        return dm_env.restart(self._observation())

    def step(self, action: Any) -> dm_env.TimeStep:
        if self._reset_next_step:
            return self.reset()
        result = self.task.step(self.task.dynamics.actions_to_commands(action, self.n))
        self.info = result.info
        observation = self._observation()
        reward = float(result.reward)
        if result.terminated:
            self._reset_next_step = True
            return dm_env.termination(reward, observation)
        if result.truncated:
            self._reset_next_step = True
            return dm_env.truncation(reward, observation)
        return dm_env.transition(reward, observation)

    def observation_spec(self) -> collections.OrderedDict[str, specs.BoundedArray]:
        return self._observation_spec

    def action_spec(self) -> specs.BoundedArray:
        return self._action_spec

    def close(self) -> None:
        """Nothing to release: the physics view shares the task's model and data."""
