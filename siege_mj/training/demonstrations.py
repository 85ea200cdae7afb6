"""Learning from the Traditional controller: replay-buffer demonstrations, behaviour cloning of the
actor, critic warm-up, and a BC term kept during RL (the ``demo_*``, ``bc_*`` and
``critic_warmup_steps`` fields of :class:`siege_mj.config.TrainConfig`)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from siege_mj.config import TaskConfig, TrainConfig


def add_demonstrations(
    model: Any,
    train: TrainConfig,
    task: TaskConfig,
    n_transitions: int,
    seed: int,
    should_stop: Callable[[], bool] = lambda: False,
) -> dict:
    """Fill the replay buffer with ``n_transitions`` of the Traditional controller's rollouts.

    The controller's commands are stored as the env actions that produce them
    (the vehicle dynamics' ``commands_to_action``), plus ``train.demo_action_noise_std`` Gaussian
    noise where set, with the env's own rewards and terminations. ``should_stop()`` true between
    two batches raises ``KeyboardInterrupt``: the phase draws only from its own generators, so a
    resume redoes it from the start bit for bit and nothing of it needs saving.
    """
    from siege_mj.control.traditional import TraditionalController
    from siege_mj.envs.gym_env import SiegeEnv

    n_envs = train.n_envs
    envs = [SiegeEnv(train.backend, task=task) for _ in range(n_envs)]
    controllers = [
        TraditionalController(task, shrink_speed_mps=train.hp.demo_shrink_speed_mps)
        for _ in range(n_envs)
    ]
    rng = np.random.default_rng(seed)
    noise_rng = np.random.default_rng([seed, 1])  # episode seeds do not depend on the noise
    observations = []
    for env, controller in zip(envs, controllers, strict=True):
        observations.append(env.reset(seed=int(rng.integers(2**31 - 1)))[0])
        controller.reset()
    outcomes: dict[str, int] = {}
    added = 0
    while added < n_transitions:
        if should_stop():
            raise KeyboardInterrupt
        batch = {"obs": [], "next_obs": [], "action": [], "reward": [], "done": [], "infos": []}
        for i, (env, controller) in enumerate(zip(envs, controllers, strict=True)):
            action = env.task.dynamics.commands_to_action(controller.commands(env.task.state()))
            if train.hp.demo_action_noise_std > 0:
                noise = noise_rng.normal(0.0, train.hp.demo_action_noise_std, action.shape)
                action = np.clip(action + noise, -1.0, 1.0).astype(action.dtype)
            next_obs, reward, terminated, truncated, info = env.step(action)
            batch["obs"].append(observations[i])
            batch["next_obs"].append(next_obs)
            batch["action"].append(action)
            batch["reward"].append(reward)
            batch["done"].append(terminated or truncated)
            batch["infos"].append({"TimeLimit.truncated": truncated and not terminated})
            if terminated or truncated:
                outcomes[info["outcome"]] = outcomes.get(info["outcome"], 0) + 1
                next_obs = env.reset(seed=int(rng.integers(2**31 - 1)))[0]
                controller.reset()
            observations[i] = next_obs
        model.replay_buffer.add(
            np.array(batch["obs"]),
            np.array(batch["next_obs"]),
            np.array(batch["action"]),
            np.array(batch["reward"], dtype=np.float32),
            np.array(batch["done"]),
            batch["infos"],
        )
        added += n_envs
    return {"transitions": added, "episode_outcomes": outcomes}


def pretrain_from_demonstrations(
    model: Any,
    bc_steps: int,
    critic_steps: int,
    batch_size: int,
    progress: dict[str, Any] | None = None,
    should_stop: Callable[[], bool] = lambda: False,
) -> dict:
    """Behaviour cloning of the actor on the replay buffer (the demonstrations), then critic-only
    updates with the cloned actor frozen, so that the first actor updates of RL follow a critic that
    already values the demonstrated behaviour instead of a random one.

    Returns the progress (``bc_done``, ``critic_done``, the losses). ``progress`` continues an
    earlier call's; ``should_stop()`` is asked before every update and ends the call early, at a
    point that a checkpoint of the model and the random generators reproduces exactly.
    """
    import torch as th

    info = {
        "bc_steps": bc_steps,
        "bc_loss_first": None,
        "bc_loss_last": None,
        "critic_warmup_steps": critic_steps,
        "bc_done": 0,
        "critic_done": 0,
        **(progress or {}),
    }
    while info["bc_done"] < bc_steps:
        if should_stop():
            return info
        batch = model.replay_buffer.sample(batch_size)
        predicted = _actor_actions(model, batch.observations)
        loss = th.mean((predicted - batch.actions) ** 2)
        model.actor.optimizer.zero_grad()
        loss.backward()
        model.actor.optimizer.step()
        info["bc_loss_last"] = float(loss.detach())
        if info["bc_done"] == 0:
            info["bc_loss_first"] = info["bc_loss_last"]
        info["bc_done"] += 1
        if info["bc_done"] == bc_steps and hasattr(model, "actor_target"):
            model.actor_target.load_state_dict(model.actor.state_dict())  # TD3: start at the clone
    if info["critic_done"] < critic_steps:
        from stable_baselines3.common.logger import configure

        # SB3's train() logs; before learn() there is no logger. Use a silent one for the warm-up,
        # and let learn() set up the run's own (TensorBoard) logger as usual afterwards.
        model.set_logger(configure(None, []))
        model._custom_logger = False
        step = model.actor.optimizer.step
        model.actor.optimizer.step = lambda *args, **kwargs: None  # freeze the actor
        try:
            # One update per call (the same updates as one call of critic_steps: SB3 counts
            # TD3's policy delay in _n_updates and SAC updates its target every step).
            while info["critic_done"] < critic_steps:
                if should_stop():
                    return info
                model.train(gradient_steps=1, batch_size=batch_size)
                info["critic_done"] += 1
        finally:
            model.actor.optimizer.step = step
    return info


def _actor_actions(model: Any, observations: Any) -> Any:
    """The actor's deterministic action (SAC: tanh of the Gaussian mean; TD3: its output)."""
    import torch as th

    if hasattr(model.actor, "get_action_dist_params"):
        return th.tanh(model.actor.get_action_dist_params(observations)[0])
    return model.actor(observations)


def install_bc_regularizer(
    model: Any, n_demonstrations: int, weight: float, seed: int
) -> np.random.Generator:
    """Keep the actor near the demonstrations during RL (as TD3+BC does): each actor update also
    descends ``weight * MSE(actor(s), a)`` on a batch of demonstration transitions.

    The demonstrations are the first ``n_demonstrations`` entries of the replay buffer (it is larger
    than the run, so they are never overwritten). The extra gradient is added just before SB3's own
    actor optimizer step, after SB3 has back-propagated its actor loss: SB3's update is unchanged.
    Returns the generator that samples the demonstration batches (a checkpoint saves its state).
    """
    import torch as th

    optimizer = model.actor.optimizer
    sb3_step = optimizer.step
    rng = np.random.default_rng(seed)
    # The buffer holds n_envs transitions per position (add_demonstrations fills them n_envs at a
    # time), and _get_samples draws the env column itself; n_envs = 1: n_demonstrations positions.
    n_envs = model.replay_buffer.n_envs
    positions = -(-n_demonstrations // n_envs)

    def step_with_bc(*args: Any, **kwargs: Any) -> Any:
        demo = model.replay_buffer._get_samples(rng.integers(0, positions, model.batch_size))
        loss = weight * th.mean((_actor_actions(model, demo.observations) - demo.actions) ** 2)
        loss.backward()
        return sb3_step(*args, **kwargs)

    optimizer.step = step_with_bc
    return rng
