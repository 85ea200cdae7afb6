"""The siege task in W worlds at once: episodes, domain randomization and results per world.

:class:`SiegeWorlds` runs the rules of :mod:`siege_mj.task.rules` and the task's components (its
evader, reward and observation: :mod:`siege_mj.task.evaders`, :mod:`~siege_mj.task.rewards`,
:mod:`~siege_mj.task.observations`) over a backend of W worlds
(:class:`~siege_mj.sim.batched.BatchedMujocoBackend`, :class:`~siege_mj.sim.vector_kinematic.
VectorKinematicBackend`, or :class:`SingleWorld` around one single backend). The single task
(:class:`siege_mj.task.task.SiegeTask`) is its W = 1 case, so world w seeded s plays exactly the
episode the single task seeded s plays.

Worlds run their own episodes: :meth:`SiegeWorlds.reset` starts episodes in some worlds,
:meth:`SiegeWorlds.step` advances the active ones; a world whose episode ended stays ended until it
is reset. A world whose MuJoCo simulation fails (batched backend) ends with outcome ``diverged``
(truncated, reward 0, observation of its last good state); the other worlds go on.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import numpy as np

from siege_mj.config import TaskConfig
from siege_mj.sim.randomization import episode_rng, noisy_poses, sample_physics
from siege_mj.sim.scene import vehicle_names
from siege_mj.task import evaders, observations, rewards, rules
from siege_mj.task.scenarios import Scenario, ScenarioSource


def episode_seeds(seeds: Sequence[int] | np.ndarray) -> list[int]:
    """``seeds`` as Python ints, each a whole number >= 0 of any size (ValueError names the seed).

    A seed is turned into generators by ``np.random.default_rng(seed)`` (the scenario) and
    ``default_rng([seed, stream])`` (domain randomization): numpy's ``SeedSequence`` takes the
    Python int whole, as 32-bit words, and hashes them into its 128-bit pool, so a seed below 2**64
    plays exactly the episode it always did and a longer one (2**70) gets its own, reproducible
    episode; nothing here converts a seed to a C long (docs/decisions.md, "Seeds of any size").
    ``np.asarray`` is not used on a list: it turns ``[2**63 - 1, 2**63]`` into float64.
    """
    values = seeds.reshape(-1).tolist() if isinstance(seeds, np.ndarray) else list(seeds)
    out = []
    for value in values:
        if isinstance(value, bool | np.bool_) or not isinstance(value, int | np.integer):
            raise ValueError(f"seed must be a whole number >= 0, got {value!r}")
        if value < 0:
            raise ValueError(f"seed must be >= 0 (numpy's SeedSequence), got {value!r}")
        out.append(int(value))
    return out


def check_reset_seed(seed: object) -> int | None:
    """``reset(seed=...)``: None or a whole number >= 0 of any size (2**70 plays its own episode:
    :func:`siege_mj.task.worlds.episode_seeds`); anything else is ValueError naming ``seed``."""
    if seed is None:
        return None
    if isinstance(seed, bool | np.bool_) or not isinstance(seed, int | np.integer):
        raise ValueError(f"reset(seed=...) must be None or a whole number >= 0, got {seed!r:.60}")
    if seed < 0:
        raise ValueError(f"reset(seed=...) must be >= 0 (numpy's SeedSequence), got {seed!r}")
    return int(seed)  # a numpy integer as a Python int: gymnasium's seeding takes only those


OUTCOMES = ("captured", "collision", "too_far", "escaped", "timeout", "diverged")
BATCHED_BACKENDS = ("mujoco", "kinematic", "mujoco_warp")


@dataclasses.dataclass(frozen=True)
class SiegeState:
    """Everything a scripted controller may look at: poses and velocities of every vehicle.

    Exact, unless domain randomization adds pose measurement noise (then the poses are measured).
    """

    time_s: float
    target_pose: np.ndarray  # [x, y, yaw]
    pursuer_poses: np.ndarray  # (n, 3)
    target_velocity: np.ndarray  # [forward m/s, yaw rate rad/s]
    pursuer_velocities: np.ndarray  # (n, 2)
    endpoint: np.ndarray  # [x, y]


class SingleWorld:
    """One single backend (``MujocoBackend`` or ``KinematicBackend``) seen as a batch of 1 world.

    A failed MuJoCo simulation raises ``PhysicsDivergenceError`` here, as the single backend does.
    """

    n_worlds = 1

    def __init__(self, backend: Any) -> None:
        self.backend = backend
        self.vehicles = backend.vehicles

    @property
    def time_s(self) -> np.ndarray:
        return np.array([self.backend.time_s])

    def set_world_physics(self, world: int, physics: Sequence[Any], latency_s: float) -> None:
        if hasattr(self.backend, "set_vehicle_physics"):
            self.backend.set_vehicle_physics(physics, latency_s)

    def reset(self, worlds: np.ndarray, poses: np.ndarray) -> None:
        self.backend.reset(poses[0])

    def step(
        self, commands: np.ndarray, duration_s: float, worlds: np.ndarray | None = None
    ) -> None:
        if worlds is None or len(worlds):
            self.backend.step(commands[0], duration_s)

    def poses_and_velocities(self) -> tuple[np.ndarray, np.ndarray]:
        poses, velocities = self.backend.poses_and_velocities()
        return poses[None], velocities[None]


def make_world_backend(
    name: str, task: TaskConfig, n_worlds: int, nthread: int | None = None
) -> Any:
    """The batched backend ``name`` (``mujoco``, ``kinematic`` or ``mujoco_warp``) of ``n_worlds``
    worlds (``nthread``: the C backend's threads; MuJoCo Warp runs on its device)."""
    vehicles = vehicle_names(task.n_pursuers)
    if name == "mujoco":
        from siege_mj.sim.batched import BatchedMujocoBackend

        return BatchedMujocoBackend(vehicles, n_worlds, task.physics, task.vehicle, nthread)
    if name == "kinematic":
        from siege_mj.sim.vector_kinematic import VectorKinematicBackend

        return VectorKinematicBackend(vehicles, n_worlds, task.vehicle, task.physics)
    if name == "mujoco_warp":
        from siege_mj.sim.warp_backend import WarpMujocoBackend

        return WarpMujocoBackend(vehicles, n_worlds, task.physics, task.vehicle)
    raise ValueError(f"unknown backend {name!r}: expected one of {BATCHED_BACKENDS}")


class SiegeWorlds:
    """n pursuers against one scripted evader, in each of W worlds.

    ``backend`` is a name (``mujoco``/``kinematic``: a batched backend of ``n_worlds`` worlds on
    ``nthread`` threads) or a backend object with the batched interface. Per-world results after
    each :meth:`step` are arrays: :attr:`observations` (W, obs), :attr:`rewards`,
    :attr:`terminated`, :attr:`truncated`, :attr:`outcome_codes` (``rules.OUTCOME_CODES``), and
    :meth:`info` builds a world's info dict.
    """

    def __init__(
        self,
        task: TaskConfig,
        backend: str | Any = "mujoco",
        n_worlds: int = 1,
        nthread: int | None = None,
    ) -> None:
        self.config = task
        self.n = n = task.n_pursuers
        self.vehicles = vehicle_names(n)
        if isinstance(backend, str):
            self.backend_name = backend
            backend = make_world_backend(backend, task, n_worlds, nthread)
        self.backend = backend
        self.n_worlds = w = backend.n_worlds
        self.scenarios = ScenarioSource(task)
        self.params = rules.rule_params(task)
        self.evader = evaders.check(task.evader)
        self.evader_params = self.evader.params(task.evader)
        self.reward = rewards.check(task.reward)
        self.reward_params = self.reward.params(task)
        self.observation = observations.get(task.observation)
        self.observation_params = self.observation.params(task)
        self._low, self._high = self.observation.bounds(n)
        self._noisy = task.randomization.enabled and (
            task.randomization.position_noise_m != 0 or task.randomization.yaw_noise_rad != 0
        )
        # Python ints (dtype object): an episode seed may have any number of bits (episode_seeds)
        self.seeds = np.full(w, -1, dtype=object)
        self.scenario: list[Scenario | None] = [None] * w
        self.episode_physics: list[dict[str, Any] | None] = [None] * w
        self._noise_rngs: list[np.random.Generator | None] = [None] * w
        self.endpoints = np.zeros((w, 2))
        # Episode state.
        self.steps = np.zeros(w, dtype=np.int64)
        self.streak = np.zeros(w, dtype=np.int64)
        self.path_length_m = np.zeros((w, n))
        self.formation_time_s = np.full(w, np.nan)
        self.capture_time_s = np.full(w, np.nan)
        self.reward_state = np.zeros((w, n))  # the reward's own state (the shaped reward's Φ)
        self.started = np.zeros(w, dtype=bool)
        # Per-step results.
        self.judgement = rules.Judgement(w, n, len(self.reward.term_names))
        self._measured_geometry = rules.Judgement(w, n) if self._noisy else self.judgement
        self.observations = np.zeros((w, self.observation.size(n)), np.float32)
        self.target_commands = np.zeros((w, 2))
        self.target_evading = np.zeros(w, dtype=bool)
        self.poses = np.zeros((w, n + 1, 3))  # true poses, the target last
        self.velocities = np.zeros((w, n + 1, 2))
        self.measured_poses = self.poses
        self.time_s = np.zeros(w)
        self._commands = np.zeros((w, n + 1, 2))
        self._before = np.zeros((w, n, 3))  # the pursuers' poses before a step
        self._all = np.ones(w, dtype=bool)
        self._all_ids = np.arange(w)

    # -- configuration ---------------------------------------------------------------------------
    def set_config(self, task: TaskConfig) -> None:
        """Change the parameters (capture band, reward weights, evader, ...) from the next step on.

        The reward and the observation stay the ones the worlds were built with: a reward's state
        and an observation's length belong to them (ValueError for another kind).
        """
        for key, old, new in (
            ("reward.kind", self.config.reward.kind, task.reward.kind),
            ("observation", self.config.observation, task.observation),
        ):
            if old != new:
                raise ValueError(
                    f"set_config cannot change {key} ({old!r} to {new!r}); build new worlds"
                )
        self.config = task
        self.params = rules.rule_params(task)
        self.evader = evaders.check(task.evader)
        self.evader_params = self.evader.params(task.evader)
        self.reward_params = self.reward.params(task)
        self.observation_params = self.observation.params(task)

    # -- results ---------------------------------------------------------------------------------
    @property
    def outcome_codes(self) -> np.ndarray:
        """(W,) ``rules.OUTCOME_CODES`` index of each world's last step (0: running)."""
        return self.judgement.outcome

    @property
    def rewards(self) -> np.ndarray:
        """(W,) each world's reward of the last step."""
        return self.judgement.reward

    @property
    def terminated(self) -> np.ndarray:
        """(W,) bool: the last step ended the world's episode in a terminal state."""
        code = self.judgement.outcome
        return (code >= rules.COLLISION) & (code <= rules.ESCAPED)

    @property
    def truncated(self) -> np.ndarray:
        """(W,) bool: the last step cut the episode short (timeout, or the simulation diverged)."""
        code = self.judgement.outcome
        return (code == rules.TIMEOUT) | (code == rules.DIVERGED)

    @property
    def ended(self) -> np.ndarray:
        """(W,) bool: the world's episode has ended (reset it before stepping it again)."""
        return self.judgement.outcome != rules.RUNNING

    def outcome(self, world: int) -> str | None:
        """World ``world``'s outcome, None while its episode runs."""
        code = int(self.judgement.outcome[world])
        return rules.OUTCOME_CODES[code] if code else None

    def state(self, world: int, measured: bool = True) -> SiegeState:
        """World ``world``'s state as measured (pose noise under randomization), or its true state
        (``measured=False``: what capture, collisions and the reward use)."""
        poses = (self.measured_poses if measured else self.poses)[world]
        velocities = self.velocities[world]
        scenario = self.scenario[world]
        assert scenario is not None, "call reset() first"
        return SiegeState(
            time_s=float(self.time_s[world]),
            target_pose=poses[-1],
            pursuer_poses=poses[:-1],
            target_velocity=velocities[-1],
            pursuer_velocities=velocities[:-1],
            endpoint=scenario.endpoint,
        )

    def geometry_info(self, world: int) -> dict[str, Any]:
        """World ``world``'s capture geometry as the info dicts carry it."""
        j = self.judgement
        return {
            "distances_m": j.distances[world].copy(),
            "neighbour_angles_deg": np.degrees(j.neighbour_angles[world]),
            "target_inside_polygon": bool(j.inside[world]),
            "encircled": bool(j.encircled[world]),
            "captured_now": bool(j.captured_now[world]),
        }

    def reset_info(self, world: int) -> dict[str, Any]:
        """The info dict of world ``world``'s episode start."""
        scenario = self.scenario[world]
        assert scenario is not None
        info = {
            "scenario": scenario.to_json(),
            "seed": int(self.seeds[world]),
            **self.geometry_info(world),
        }
        if self.episode_physics[world] is not None:
            info["randomized_physics"] = self.episode_physics[world]
        return info

    def info(self, world: int) -> dict[str, Any]:
        """The info dict of world ``world``'s last step (``outcome`` and ``episode`` at its end)."""
        j = self.judgement
        names = self.reward.term_names
        terms, weights = j.terms[world].tolist(), j.weights[world].tolist()
        info: dict[str, Any] = {
            "time_s": float(self.time_s[world]),
            "reward_terms": dict(zip(names, terms, strict=False)),
            "reward_weights": dict(zip(names, weights, strict=False)),
            "individual_rewards": j.individual[world].copy(),
            "cooperative_reward": float(j.cooperative[world]),
            "target_evading": bool(self.target_evading[world]),
            **self.geometry_info(world),
        }
        outcome = self.outcome(world)
        if outcome is not None:
            info["outcome"] = outcome
            info["episode"] = self.episode_metrics(world)
            if outcome == "diverged":
                info["divergence"] = self.backend.divergence_reasons().get(world, "")
        return info

    def episode_metrics(self, world: int) -> dict[str, Any]:
        """Metrics of world ``world``'s episode so far: docs/design.md section 1's definitions."""
        outcome = self.outcome(world)
        steps = int(self.steps[world])
        capture, formation = self.capture_time_s[world], self.formation_time_s[world]
        return {
            "seed": int(self.seeds[world]),
            "outcome": outcome,
            "success": outcome == "captured",
            "steps": steps,
            "duration_s": steps * self.config.control_dt_s,
            "capture_time_s": None if np.isnan(capture) else float(capture),
            "formation_time_s": None if np.isnan(formation) else float(formation),
            "path_length_m": self.path_length_m[world].tolist(),
        }

    # -- episodes --------------------------------------------------------------------------------
    def reset(self, worlds: Sequence[int] | np.ndarray, seeds: Sequence[int] | np.ndarray) -> None:
        """Start the episode of scenario ``seeds[k]`` in world ``worlds[k]``.

        Their observations are then in :attr:`observations` and their infos in :meth:`reset_info`.
        """
        worlds = np.asarray(worlds, dtype=np.int64).reshape(-1)
        seeds = episode_seeds(seeds)
        if len(seeds) != len(worlds):
            raise ValueError(f"got {len(seeds)} seeds for {len(worlds)} worlds")
        if len(set(worlds.tolist())) != len(worlds):
            raise ValueError(f"each world may be reset once per call, got {worlds.tolist()}")
        cfg = self.config
        starts = np.empty((len(worlds), self.n + 1, 3))
        scenarios = self.scenarios.get_many(seeds)  # one compiled draw for the built-in starts
        for world, seed, scenario in zip(worlds.tolist(), seeds, scenarios, strict=True):
            self.scenario[world], self.seeds[world] = scenario, seed
            self.episode_physics[world] = None
        if scenarios:  # the rows of every world at once: the same values, fewer numpy calls
            self.endpoints[worlds] = np.stack([s.endpoint for s in scenarios])
            starts[:, : self.n] = np.stack([s.pursuers for s in scenarios])
            starts[:, self.n] = np.stack([s.target for s in scenarios])
        randomized = cfg.randomization.enabled
        for world, seed in zip(worlds.tolist(), seeds, strict=True) if randomized else ():
            rng = episode_rng(seed)
            draws, latency = sample_physics(cfg.randomization, cfg.physics, len(self.vehicles), rng)
            set_physics = getattr(self.backend, "set_world_physics", None)
            if set_physics is not None:  # the twin keeps its one physics: no per-world draws
                set_physics(world, draws, latency)
            self.episode_physics[world] = {
                "actuation_latency_s": latency,
                "vehicles": {
                    name: dataclasses.asdict(p)
                    for name, p in zip(self.vehicles, draws, strict=True)
                },
            }
            self._noise_rngs[world] = rng
        self.backend.reset(worlds, starts)
        self.steps[worlds] = 0
        self.streak[worlds] = 0
        self.path_length_m[worlds] = 0.0
        self.formation_time_s[worlds] = np.nan
        self.capture_time_s[worlds] = np.nan
        self.judgement.outcome[worlds] = rules.RUNNING
        self.started[worlds] = True
        self._read(worlds)
        p = self.poses
        geometry = self.judgement.geometry
        rules.begin(self.params, p[:, -1], p[:, :-1], worlds, geometry)
        if self.reward.begin is not None:
            self.reward.begin(self.reward_params, geometry, worlds, self.reward_state)
        self._observe(worlds)

    def step(self, pursuer_commands: np.ndarray, active: np.ndarray | None = None) -> None:
        """Advance the ``active`` worlds (default: all) one control step.

        ``pursuer_commands`` (W, n, 2) [v, ω]; the rows of inactive worlds are ignored and those
        worlds are not simulated (they keep their state). Raises RuntimeError if an active world's
        episode has ended.
        """
        act = self._all if active is None else active
        if active is None:
            stale = self.judgement.outcome.any() or not self.started.all()
        else:
            stale = (self.judgement.outcome[act] != rules.RUNNING).any() or not self.started[
                act
            ].all()
        if stale:
            ended = np.flatnonzero(act & (self.ended | ~self.started)).tolist()
            raise RuntimeError(f"the episode of world(s) {ended} has ended; call reset()")
        p, params, j = self.poses, self.params, self.judgement
        self.evader.kernel(
            self.evader_params, p[:, -1], p[:, :-1], self.endpoints, act, self.target_commands,
            self.target_evading,
        )  # fmt: skip
        commands = self._commands
        commands[:, : self.n] = pursuer_commands
        commands[:, self.n] = self.target_commands
        before = self._before
        np.copyto(before, p[:, :-1])
        if active is None:
            self.backend.step(commands, self.config.control_dt_s)
        else:
            self.backend.step(commands, self.config.control_dt_s, np.flatnonzero(act))
        self._read(None if active is None else np.flatnonzero(act))
        live = act
        diverged = getattr(self.backend, "diverged", None)
        if diverged is not None and diverged.any():
            lost = act & diverged
            live = act & ~diverged
        p = self.poses
        rules.judge(
            params, p[:, -1], p[:, :-1], before, self.endpoints, self.time_s, live,
            self.steps, self.streak, self.path_length_m, self.formation_time_s,
            self.capture_time_s, j.geometry, j.outcome, j.events, j.involved, j.terminal,
        )  # fmt: skip
        self.reward.step(
            self.reward_params, j.geometry, j.events, j.involved, j.terminal, live,
            self.reward_state, j.reward, j.terms, j.weights, j.individual, j.cooperative,
        )  # fmt: skip
        if live is not act:
            self._lose(np.flatnonzero(lost))
        self._observe(self._all_ids if live is self._all else np.flatnonzero(live))

    def _lose(self, worlds: np.ndarray) -> None:
        """Worlds whose simulation failed this step: outcome diverged, nothing else counts."""
        j = self.judgement
        self.steps[worlds] += 1
        j.outcome[worlds] = rules.DIVERGED
        for array in (j.reward, j.terms, j.weights, j.individual, j.cooperative):
            array[worlds] = 0.0

    def _read(self, worlds: np.ndarray | None) -> None:
        """Poses, velocities and clocks from the backend (all worlds); measure ``worlds``' poses."""
        read_into = getattr(self.backend, "read_into", None)
        if read_into is not None:  # straight into these arrays, no copies in between
            read_into(self.poses, self.velocities, self.time_s)
            poses = self.poses
        else:
            poses, velocities = self.backend.poses_and_velocities()
            self.poses[:], self.velocities[:] = poses, velocities
            self.time_s[:] = self.backend.time_s
        if not self._noisy:
            return
        if self.measured_poses is self.poses:
            self.measured_poses = self.poses.copy()
        ids = self._all_ids if worlds is None else worlds
        for world in ids.tolist():
            rng = self._noise_rngs[world]
            if rng is not None and self.started[world]:
                self.measured_poses[world] = noisy_poses(
                    poses[world], self.config.randomization, rng
                )

    def _observe(self, worlds: np.ndarray) -> None:
        m, v = self.measured_poses, self.velocities
        geometry = self._measured_geometry.geometry
        if self._noisy:
            rules.measure_geometry(m[:, -1], m[:, :-1], worlds, geometry)
        self.observation.kernel(
            self.observation_params, m[:, -1], m[:, :-1], v[:, -1, 0], v[:, :-1, 0], geometry,
            worlds, self._low, self._high, self.observations,
        )  # fmt: skip
