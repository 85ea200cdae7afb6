"""Runs of the team algorithms: one shared per-agent policy trained on batched worlds of several
team sizes at once (``[train] n_envs`` worlds of each of ``team_sizes``), evaluated at each size and
exported as a shared actor file (``best.agent.pt``/``final.agent.pt``, which ``siege-mj eval`` and
``bench`` load at any n). Every evaluated actor is also kept, as ``eval_actors/step_<N>.agent.pt``,
so that one can be chosen afterwards on starts of one's own (``benchmarks/choose_actor.py``)
rather than by the run's evaluation alone. ``[train] safety_keep_distance_m`` puts the safety layer
(:mod:`siege_mj.policies.safety`) between PPO and its env (:func:`SafetyVecEnv`) and into the
exported actors.

- ``team_ppo`` (:class:`TeamTrainingRun`): PPO on :func:`~siege_mj.envs.agents.MixedTeamVecEnv`,
  every pursuer of every world one env seeing its ego observation: IPPO, an actor and a value
  function on the agent's own observation, each through an
  :class:`~siege_mj.policies.ego_set.EgoSetExtractor` of its own. Its steps count agent steps (a
  world step of n pursuers is n). The actor is ``SharedActor(squash="clip")`` with PPO's weights;
  ``init_policy`` starts it from a clone of that shape (``benchmarks/team_bc.py --squash clip``)
  and ``vf_warmup_steps`` first fit the value function with the actor frozen (team_sac's critic
  likewise).
- ``mappo`` (:class:`MAPPORun`): team_ppo's run with a centralized critic, its value function
  reading the ego observation of the true state (``MixedTeamVecEnv(privileged=True)``,
  :mod:`siege_mj.policies.privileged`); the actor, its exports and ``init_policy`` are team_ppo's.
- ``team_sac`` (:class:`TeamSACRun`): SAC with a shared per-agent actor and a centralized
  attention critic (:mod:`siege_mj.policies.team_sac`) on
  :func:`~siege_mj.envs.agents.TeamWorldVecEnv`, one env per world; steps count world steps.

:class:`TeamRun` is :class:`~siege_mj.training.run.TrainingRun` with the env, the model, the
evaluation and the exports replaced; the folder layout, config check, ``--resume`` and Ctrl-C
handling are the same, except that a resumed run restarts its worlds (episodes from new seeds), so
it continues the learning but not bit for bit (docs/decisions.md, "team_ppo and team_sac").
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import shutil
from pathlib import Path
from typing import Any

from siege_mj import algorithms
from siege_mj.algorithms import BASELINES_DIR
from siege_mj.algorithms.team_ppo import model_kwargs
from siege_mj.config import ConfigError, TaskConfig, TrainConfig, check_train_task
from siege_mj.files import sha256_file
from siege_mj.task.scenarios import check_team_sizes
from siege_mj.training.checkpoints import write_checkpoint
from siege_mj.training.resume_state import restore_rngs, snapshot_rngs
from siege_mj.training.run import OUTPUT_FILES, TrainingRun, training_loop

TEAM_OUTPUT_FILES = ("best.agent.pt", "best.agent.json", "final.agent.pt", "final.agent.json")
EVAL_ACTORS = "eval_actors"  # the run folder's copy of every evaluated actor


def actor_into_ppo(actor: Any, policy: Any) -> None:
    """Copy a :class:`SharedActor`'s weights into a PPO policy of :func:`ppo_policy_kwargs`."""
    try:
        for extractor in (policy.pi_features_extractor, policy.vf_features_extractor):
            extractor.encoder.load_state_dict(actor.encoder.state_dict())
        policy.mlp_extractor.policy_net[0].load_state_dict(actor.head[0].state_dict())
        policy.action_net.load_state_dict(actor.head[2].state_dict())
    except RuntimeError as err:
        raise ConfigError(f"train.init_policy does not fit the policy's shape: {err}") from None


def load_init_actor(train: TrainConfig, squash: str) -> Any:
    """The ``init_policy`` actor (a path, also tried from the source checkout's root, or a
    shipped name), checked to be a ``SharedActor(squash)`` of ``net_arch[0]`` hidden units."""
    from siege_mj.evaluation.policies import PolicyError, resolve_agent_actor

    text = train.hp.init_policy
    in_checkout = BASELINES_DIR.parent / text  # baselines/*.toml name checkout paths
    if not Path(text).is_absolute() and not Path(text).exists() and in_checkout.exists():
        text = str(in_checkout)
    try:
        actor = resolve_agent_actor(text)
    except PolicyError as err:
        raise ConfigError(f"train.init_policy: {err}") from None
    if actor.squash != squash or actor.hidden != train.hp.net_arch[0]:
        raise ConfigError(
            f"train.init_policy: {text} is a SharedActor(squash={actor.squash!r}, hidden="
            f"{actor.hidden}); {train.algo} needs squash={squash!r} and hidden = net_arch[0] = "
            f"{train.hp.net_arch[0]} (benchmarks/team_bc.py --squash {squash} writes one)"
        )
    return actor


def safety_layer(train: TrainConfig, task: TaskConfig) -> Any:
    """The run's :class:`~siege_mj.policies.safety.SafetyLayer`, or None (``[train]
    safety_keep_distance_m = 0``, or an algorithm without the layer: mappo)."""
    if not getattr(train.hp, "safety_keep_distance_m", 0.0):
        return None
    from siege_mj.policies.safety import SafetyLayer

    return SafetyLayer(
        train.hp.safety_keep_distance_m, train.hp.safety_horizon_s, task.vehicle.max_speed_mps
    )


def SafetyVecEnv(venv: Any, layer: Any) -> Any:
    """``venv`` (agent envs of ego observations) with ``layer`` limiting every action it is sent,
    from the observation the action answers: the env that PPO learns with its safety layer in."""
    from stable_baselines3.common.vec_env import VecEnvWrapper

    class _SafetyVecEnv(VecEnvWrapper):  # type: ignore[misc]
        def reset(self) -> Any:
            self.last_obs = self.venv.reset()
            return self.last_obs

        def step_async(self, actions: Any) -> None:
            self.venv.step_async(layer.limit(self.last_obs, actions))

        def step_wait(self) -> Any:
            obs, rewards, dones, infos = self.venv.step_wait()
            self.last_obs = obs  # after an episode's end: the next episode's first observation
            return obs, rewards, dones, infos

    return _SafetyVecEnv(venv)


def ppo_actor(policy: Any, safety: Any = None) -> Any:
    """The deterministic actor of a PPO policy as a :class:`SharedActor` (``squash="clip"``):
    the Gaussian's mean, clipped to the action box as SB3's ``predict`` does, then limited by the
    ``safety`` layer (a :class:`~siege_mj.policies.safety.SafetyLayer`) if given."""
    import copy

    from siege_mj.policies.ego_set import SharedActor

    encoder = policy.pi_features_extractor.encoder
    actor = SharedActor(
        encoder.own_features,
        encoder.mate_features,
        encoder.embedding,
        policy.mlp_extractor.policy_net[0].out_features,
        squash="clip",
        safety=None if safety is None else safety.options(),
    )
    actor.encoder.load_state_dict(copy.deepcopy(encoder.state_dict()))
    actor.head[0].load_state_dict(policy.mlp_extractor.policy_net[0].state_dict())
    actor.head[2].load_state_dict(policy.action_net.state_dict())
    actor.eval()
    return actor


def _freeze_actor(policy: Any, frozen: bool) -> None:
    """Stop (or resume) the actor's learning: its encoder, hidden layer, mean head and log std."""
    actor = (policy.pi_features_extractor, policy.mlp_extractor.policy_net, policy.action_net)
    for module in actor:
        for parameter in module.parameters():
            parameter.requires_grad_(not frozen)
    policy.log_std.requires_grad_(not frozen)


class TeamRun(TrainingRun):
    """A run folder of a team algorithm: one shared per-agent actor, trained on batched worlds of
    ``team_sizes``, evaluated at each and exported as a shared actor file. Subclasses say how to
    build the model and its env, and how to read its actor."""

    squash = "clip"  # the SharedActor shape of the subclass's actor

    def make_env(self, env_seed: int) -> Any:
        raise NotImplementedError

    def build(self, vec_env: Any) -> Any:
        raise NotImplementedError

    def actor(self, model: Any) -> Any:
        raise NotImplementedError

    def freeze_actor(self, model: Any, frozen: bool) -> None:
        """Stop (or resume) the actor's learning; its value function or critic still learns."""
        raise NotImplementedError

    def learn(self, model: Any, fresh: bool) -> None:
        """``vf_warmup_steps`` with the actor frozen (the value function or critic fits the
        starting actor first), then the rest of ``total_steps``."""
        warmup = min(self.train.hp.vf_warmup_steps, self.train.total_steps)
        if model.num_timesteps < warmup:
            self.freeze_actor(model, True)
            self._learn(model, warmup - int(model.num_timesteps), fresh)
            self.freeze_actor(model, False)
            self.log(f"step {model.num_timesteps}: value warm-up done, the actor learns from now")
            fresh = False
        if model.num_timesteps < self.train.total_steps:
            self._learn(model, self.train.total_steps - int(model.num_timesteps), fresh)

    def __init__(
        self, train: TrainConfig, task: TaskConfig, run_dir: Path, *args: Any, **kwargs: Any
    ):
        check_train_task(train, task)
        check_team_sizes(task, train.hp.team_sizes)
        super().__init__(train, task, run_dir, *args, **kwargs)
        self.sizes = algorithms.team_sizes(train, task)
        # checked before the run folder is touched
        self.init_actor = load_init_actor(train, self.squash) if train.hp.init_policy else None

    # -- envs ------------------------------------------------------------------------------------
    def _make_env(self, phase_index: int, env_seed: int) -> Any:
        from stable_baselines3.common.monitor import ResultsWriter
        from stable_baselines3.common.vec_env import VecMonitor

        self.phase_index = phase_index
        env = self.make_env(env_seed)
        vec_env = VecMonitor(env, None, info_keywords=("outcome",))
        monitor_file = self.run_dir / f"monitor_{self.train.backend}_teams.monitor.csv"
        vec_env.results_writer = ResultsWriter(
            str(monitor_file),
            header={"t_start": vec_env.t_start, "env_id": f"{type(env).__name__}{self.sizes}"},
            extra_keys=("outcome",),
            override_existing=not monitor_file.exists(),
        )
        vec_env.seed(env_seed)
        return vec_env

    # -- checkpoints and exports -----------------------------------------------------------------
    def checkpoint(self, model: Any, phase: str = "rl", name: str | None = None) -> Path:
        run_state = {"phase": phase, "rngs": snapshot_rngs(model, {}), "envs": None, "sb3": {}}
        path = write_checkpoint(self.run_dir, model, self._state(phase), name, run_state)
        self.last_checkpoint_step = int(model.num_timesteps)
        return path

    def _export_actor(self, model: Any, stem: Path, source: dict[str, str] | None) -> None:
        from siege_mj.evaluation.shared import save_agent_actor

        trained_on = {
            "algo": self.train.algo,
            "team_sizes": list(self.sizes),
            "backend": self.train.backend,
            "scenarios": self.task.scenarios,
            "agent_steps": int(model.num_timesteps),
            "seed": self.seed,
            "init_policy": self.train.hp.init_policy,
            **({"source": source} if source else {}),
        }
        command = (
            f"siege-mj train {self.train.algo} --seed {self.seed} (step {model.num_timesteps})"
        )
        save_agent_actor(stem, self.actor(model), trained_on, command)

    def _export_policy(self, model: Any, name: str) -> None:
        model_zip = self.run_dir / f"{name}_model.zip"
        source = {"file": model_zip.name, "sha256": sha256_file(model_zip)}
        self._export_actor(model, self.run_dir / name, source)

    # -- evaluation ------------------------------------------------------------------------------
    def evaluate(self, model: Any, logger: Any) -> dict[str, Any]:
        """``eval_episodes`` episodes at every team size; the success rate is their mean."""
        from siege_mj.evaluation.policies import AgentPolicy
        from siege_mj.evaluation.runner import evaluate

        actor = self.actor(model)
        seeds = range(self.train.eval_seed, self.train.eval_seed + self.train.eval_episodes)
        per_size = {}
        for n in self.sizes:
            task = dataclasses.replace(self.task, n_pursuers=n)
            summary = evaluate(
                AgentPolicy(actor, task.vehicle), task, self.train.backend, seeds, progress=False
            ).summary
            per_size[str(n)] = {k: v for k, v in summary.items() if k != "per_episode"}
        mean = {
            key: sum(s[key] for s in per_size.values()) / len(per_size)
            for key in ("success_rate", "collision_rate", "escape_rate", "timeout_rate")
        }
        point = {
            "step": int(model.num_timesteps),
            "wall_s": self.wall_s(),
            **mean,
            "worst_success_rate": min(s["success_rate"] for s in per_size.values()),
            "team_sizes": per_size,
        }
        scalars = {key: point[key] for key in (*mean, "worst_success_rate")}
        scalars.update({f"success_rate_n{n}": s["success_rate"] for n, s in per_size.items()})
        self.record_evaluation(model, logger, point, scalars)
        # every evaluated actor, to choose among afterwards on starts of one's own
        self._export_actor(model, self.run_dir / EVAL_ACTORS / f"step_{point['step']:09d}", None)
        sizes = ", ".join(f"n={n} {s['success_rate']:.0%}" for n, s in per_size.items())
        self.log(
            f"step {point['step']}: eval success {point['success_rate']:.0%} ({sizes}; best "
            f"{self.best_success:.0%}), wall {point['wall_s'] / 60:.1f} min"
        )
        return point

    # -- the run ---------------------------------------------------------------------------------
    def _run(self, found: tuple[Path, dict[str, Any]] | None) -> Any:
        from siege_mj.training.checkpoints import load_run_state

        start = 0
        if found is None:
            for name in (*OUTPUT_FILES, *TEAM_OUTPUT_FILES, "eval_history.json", "summary.json"):
                (self.run_dir / name).unlink(missing_ok=True)
            shutil.rmtree(self.run_dir / EVAL_ACTORS, ignore_errors=True)
            model = self.build(self._make_env(0, self.seed))
        else:
            start = int(found[1]["num_timesteps"])
            # new worlds, seeded by the step, so a resume does not replay the first episodes
            model = self._load(found[0], found[1], self._make_env(0, self.seed + start))
            run_state = load_run_state(found[0])
            if run_state is not None:
                restore_rngs(model, {}, run_state["rngs"])
        model.set_logger(self._tensorboard_logger(start))
        self.learn(model, found is None)
        self.checkpoint(model)
        tmp = self.run_dir / ".final_model.zip"
        model.save(tmp)
        os.replace(tmp, self.run_dir / "final_model.zip")
        self._export_policy(model, "final")
        worlds = self.train.n_envs * len(self.sizes)
        summary = {
            "algo": self.train.algo,
            "num_timesteps": int(model.num_timesteps),
            "wall_s": self.wall_s(),
            "best_eval_success": self.best_success,
            "seed": self.seed,
            "team_sizes": list(self.sizes),
            "worlds": worlds,
            "steps_per_s": int(model.num_timesteps) / max(self.wall_s(), 1e-9),
        }
        (self.run_dir / "summary.json").write_text(json.dumps(summary, indent=1))
        self.log(
            f"done: {summary['num_timesteps']} steps in {summary['wall_s'] / 60:.1f} min "
            f"({summary['steps_per_s']:.0f}/s) -> {self.run_dir}"
        )
        return model


@training_loop("team_ppo")
class TeamTrainingRun(TeamRun):
    """A ``team_ppo`` run: PPO on :func:`~siege_mj.envs.agents.MixedTeamVecEnv` (agent steps),
    with the policy its algorithm's ``policy_spec`` builds."""

    squash = "clip"
    privileged = False  # the agent envs' rows carry the true state's ego observation too

    def make_env(self, env_seed: int) -> Any:
        from siege_mj.envs.agents import MixedTeamVecEnv

        env = MixedTeamVecEnv(
            self.sizes, self.train.n_envs, self.train.backend, self.task,
            nthread=self.train.torch_threads, seed=env_seed, privileged=self.privileged,
        )  # fmt: skip
        layer = safety_layer(self.train, self.task)
        return env if layer is None else SafetyVecEnv(env, layer)

    def build(self, vec_env: Any) -> Any:
        from stable_baselines3 import PPO

        algorithm = algorithms.get(self.train.algo)
        policy_class, policy_kwargs = algorithm.policy_spec(
            algorithm.policy_options(self.train, self.task)
        )
        kwargs = model_kwargs(self.train, self.seed, self.run_dir / "tb")
        model = PPO(policy_class, vec_env, **{**kwargs, "policy_kwargs": policy_kwargs})
        if self.init_actor is not None:
            actor_into_ppo(self.init_actor, model.policy)
        return model

    def actor(self, model: Any) -> Any:
        return ppo_actor(model.policy, safety_layer(self.train, self.task))

    def freeze_actor(self, model: Any, frozen: bool) -> None:
        _freeze_actor(model.policy, frozen)


@training_loop("mappo")
class MAPPORun(TeamTrainingRun):
    """A ``mappo`` run: team_ppo's on privileged agent envs, the policy mappo's (its critic on the
    true state; module docstring). mappo takes no safety layer (``Algorithm.safety_layer``)."""

    privileged = True


@training_loop("team_sac")
class TeamSACRun(TeamRun):
    """A ``team_sac`` run: SAC with :class:`~siege_mj.policies.team_sac.TeamSACPolicy` on
    :func:`~siege_mj.envs.agents.TeamWorldVecEnv` (world steps). With ``init_policy`` (a tanh
    shared actor such as ``team_bc``) the actor starts from it with std exp(``log_std_init``), and
    ``bc_weight`` > 0 keeps it near that start: each actor update also descends ``bc_weight`` times
    the squared distance between its deterministic actions and the start's on a replay batch
    (the TD3+BC-style term the shipped runs need, toward the clone instead of demonstrations)."""

    squash = "tanh"

    def __init__(self, train: TrainConfig, *args: Any, **kwargs: Any) -> None:
        if train.hp.bc_weight > 0 and not train.hp.init_policy:
            raise ConfigError(
                "train.bc_weight: team_sac keeps the actor near its init_policy; set one"
            )
        super().__init__(train, *args, **kwargs)

    def make_env(self, env_seed: int) -> Any:
        from siege_mj.envs.agents import TeamWorldVecEnv

        return TeamWorldVecEnv(
            self.sizes, self.train.n_envs, self.train.backend, self.task,
            nthread=self.train.torch_threads, seed=env_seed,
        )  # fmt: skip

    def build(self, vec_env: Any) -> Any:
        from stable_baselines3 import SAC

        from siege_mj.policies.team_sac import TeamSACPolicy, load_shared_actor
        from siege_mj.training.run import sb3_update_schedule

        worlds = dataclasses.replace(self.train, n_envs=vec_env.num_envs)
        train_freq, gradient_steps = sb3_update_schedule(worlds)
        sb3_train = dataclasses.replace(
            self.train, train_freq=train_freq, gradient_steps=gradient_steps
        )
        model = SAC(
            TeamSACPolicy,
            vec_env,
            policy_kwargs={"hidden": int(self.train.hp.net_arch[0])},
            ent_coef=self.train.hp.ent_coef,
            **algorithms.off_policy_kwargs(sb3_train, self.seed, self.run_dir / "tb"),
        )
        if self.init_actor is not None:
            load_shared_actor(model.actor, self.init_actor, math.exp(self.train.hp.log_std_init))
        return model

    def actor(self, model: Any) -> Any:
        from siege_mj.policies.team_sac import shared_actor

        return shared_actor(model.actor)

    def freeze_actor(self, model: Any, frozen: bool) -> None:
        # SB3 still computes the actor's loss, but a frozen actor has no gradient to step
        for parameter in model.actor.parameters():
            parameter.requires_grad_(not frozen)

    def learn(self, model: Any, fresh: bool) -> None:
        if self.train.hp.bc_weight > 0:
            install_prior_regularizer(model, self.init_actor, self.train.hp.bc_weight)
        super().learn(model, fresh)


def install_prior_regularizer(model: Any, prior: Any, weight: float) -> None:
    """Before each actor step of SB3's SAC, add the gradient of ``weight`` x the mean squared
    difference between the actor's deterministic actions and ``prior``'s (present pursuers only)
    on a replay batch. SB3's own update is unchanged."""
    import torch as th

    for parameter in prior.parameters():
        parameter.requires_grad_(False)
    optimizer = model.actor.optimizer
    sb3_step = optimizer.step
    n_max = model.actor.n_max

    def step_with_prior(*args: Any, **kwargs: Any) -> Any:
        if not next(model.actor.parameters()).requires_grad:  # the critic's warm-up
            return sb3_step(*args, **kwargs)
        obs = model.replay_buffer.sample(model.batch_size).observations
        rows = obs.reshape(-1, obs.shape[-1] // n_max)
        present = (rows != 0).any(dim=-1)
        mean, _, _ = model.actor.get_action_dist_params(obs)
        own = th.tanh(mean.reshape(-1, 2))[present]
        with th.no_grad():
            target = prior(rows[present])
        (weight * ((own - target) ** 2).mean()).backward()
        return sb3_step(*args, **kwargs)

    optimizer.step = step_with_prior
