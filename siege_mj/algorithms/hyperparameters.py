"""The groups of ``[train]`` settings that algorithms share, each with its bounds.

An algorithm's own config (its module's ``Config``, registered with it) is a frozen dataclass
composed of these groups plus its own fields (bases listed last come first in its TOML); what it does not compose, it does not take, and a
``[train]`` key it does not take is an error naming it (:meth:`siege_mj.config.TrainConfig.from_table`).
The defaults are those of the one ``[train]`` table that came before, so a config that leaves a key
out trains exactly as it did.
"""

from __future__ import annotations

import dataclasses
import math
from typing import ClassVar

from siege_mj.config import MANY, AlgorithmConfig, Bound, ConfigError

STEPS = Bound(0, MANY, "environment steps")
AT_LEAST_ONE = Bound(1, MANY, "a count >= 1")
LAYER_WIDTH = Bound(1, 65_536, "a layer width")
SAFETY_HORIZON = Bound(0.0, 60.0, "a braking time", "s", low_open=True)
# An entropy weight beside rewards of at most 30 a step: at 1e300 the losses overflow and training
# died on a NaN tensor that named no key
ENT_COEF_BOUND = Bound(0.0, 100.0, "a weight beside the rewards; beyond, the losses overflow")


@dataclasses.dataclass(frozen=True)
class Learner(AlgorithmConfig):
    """What every learned algorithm here takes: the optimizer, the discount, the network widths."""

    learning_rate: float = 3e-4
    batch_size: int = 256
    gamma: float = 0.99
    net_arch: tuple[int, ...] = (256, 128)

    BOUNDS: ClassVar[dict[str, Bound]] = {
        "learning_rate": Bound(0.0, 1.0, "an Adam step size", low_open=True),
        "batch_size": Bound(1, 10_000_000, "transitions per update"),
        "gamma": Bound(0.0, 1.0, "a discount factor", low_open=True),
        "net_arch": LAYER_WIDTH,
    }

    def check(self) -> None:
        super().check()
        if not self.net_arch:
            raise ConfigError("train.net_arch must list at least one layer width, got []")


@dataclasses.dataclass(frozen=True)
class OffPolicy(Learner):
    """SB3's off-policy settings: the replay buffer and the update schedule, both per env step at
    any ``n_envs`` (training/run.sb3_update_schedule: 2 and 1 on 8 worlds is 4 updates per vec
    step)."""

    buffer_size: int = 1_000_000
    tau: float = 0.005
    train_freq: int = 2  # Table 1: update every 2 env steps
    gradient_steps: int = 1
    learning_starts: int = 5_000

    BOUNDS: ClassVar[dict[str, Bound]] = {
        "buffer_size": AT_LEAST_ONE,
        "tau": Bound(0.0, 1.0, "a target-network update rate", low_open=True),
        "train_freq": AT_LEAST_ONE,
        # SB3's -1 ("as many as env steps") is not offered: every committed config uses 1
        "gradient_steps": Bound(1, 1_000_000, "updates per training round"),
        "learning_starts": STEPS,
    }


@dataclasses.dataclass(frozen=True)
class TunedEntropy(AlgorithmConfig):
    """SAC's entropy coefficient: "auto" (tuned), "auto_0.1" (tuned from 0.1) or a fixed weight."""

    ent_coef: float | str = "auto"

    def check(self) -> None:
        super().check()
        check_ent_coef(self.ent_coef)


def check_ent_coef(value: float | str) -> None:
    """SAC's entropy coefficient: "auto", "auto_<initial value>" or a fixed value, all in
    (0, 100] (:data:`ENT_COEF_BOUND`)."""
    text = value.removeprefix("auto_") if isinstance(value, str) else value
    if text == "auto":
        return
    try:
        number = float(text)
    except (ValueError, OverflowError):
        number = math.nan
    if not (number > 0 and ENT_COEF_BOUND.contains(number)):
        raise ConfigError(
            'train.ent_coef must be "auto", "auto_<number>" (tuned from that value) or a number, '
            f"the number in (0, {ENT_COEF_BOUND.high:g}] ({ENT_COEF_BOUND.why}), got {value!r}"
        )


@dataclasses.dataclass(frozen=True)
class Demonstrations(AlgorithmConfig):
    """The off-policy learning aids (issue 7), each off by default; the training loop runs each
    as an optional hook (:mod:`siege_mj.training.aids`)."""

    demo_transitions: int = 0  # replay-buffer seeding with Traditional-controller rollouts
    # The controller's gradual shrink (0.1 m/s) captures 99% of random starts instead of its default
    # 65% (controllers.py), so the demonstrations show mostly successes.
    demo_shrink_speed_mps: float = 0.1
    # Gaussian noise (std, action units) on the executed demonstration actions: the rollouts then
    # also visit states beside the controller's path and their outcomes (collisions included), so
    # the critic has seen what deviating costs before RL moves the actor. The noisy action is what
    # the buffer stores; cloning it still recovers the controller's (zero-mean noise).
    demo_action_noise_std: float = 0.0
    bc_pretrain_steps: int = 0  # behaviour cloning of the actor on the demonstrations, before RL
    # then critic-only updates (actor frozen), so that Q fits the cloned actor before RL moves it
    critic_warmup_steps: int = 0
    # during RL, also descend bc_weight * MSE(actor, demonstrated action) (TD3+BC-style)
    bc_weight: float = 0.0
    pretrain_kinematic_steps: int = 0  # the first N steps on the kinematic twin, then `backend`
    curriculum_steps: int = 0  # capture tolerance shrinks linearly to the task's over N steps
    curriculum_start_d_max_m: float = 0.5  # capture band [d_min, this] at step 0
    curriculum_start_angle_tol_deg: float = 30.0

    BOUNDS: ClassVar[dict[str, Bound]] = {
        "demo_transitions": STEPS,
        "demo_shrink_speed_mps": Bound(0.0, 10.0, "a ground robot's speed", "m/s"),
        "demo_action_noise_std": Bound(0.0, 10.0, "a noise level in action units"),
        "bc_pretrain_steps": STEPS,
        "critic_warmup_steps": STEPS,
        "bc_weight": Bound(0.0, 1e6, "a finite weight"),
        "pretrain_kinematic_steps": STEPS,
        "curriculum_steps": STEPS,
        "curriculum_start_d_max_m": Bound(0.0, 10.0, "a distance from the target", "m"),
        "curriculum_start_angle_tol_deg": Bound(0.0, 180.0, "a tolerance on angles", "deg"),
    }


@dataclasses.dataclass(frozen=True)
class Team(AlgorithmConfig):
    """One shared per-agent actor on batched worlds of several team sizes at once."""

    team_sizes: tuple[int, ...] = ()  # train on these n at once, n_envs worlds each; (): [task]'s
    log_std_init: float = -1.2  # the Gaussian's initial std, exp(-1.2) = 0.3: the DART noise
    init_policy: str = ""  # a shared actor (NAME.agent.pt or a shipped name) to start from
    vf_warmup_steps: int = 0  # the first N steps update only the value function (team_sac: critic)

    BOUNDS: ClassVar[dict[str, Bound]] = {
        "team_sizes": Bound(3, 7, "pursuers in a team (the capture band holds at most 7)"),
        "log_std_init": Bound(-20.0, 2.0, "a log standard deviation in action units"),
        "vf_warmup_steps": STEPS,
    }


@dataclasses.dataclass(frozen=True)
class PPO(Team, Learner):
    """SB3 PPO's rollout and update settings; ``batch_size`` is a minibatch of agent steps."""

    n_steps: int = 64  # rollout steps per agent env
    n_epochs: int = 4
    gae_lambda: float = 0.95
    clip_range: float = 0.1
    # PPO's entropy bonus, a fixed weight; typed as SAC's so that its "auto" gets the message below
    ent_coef: float | str = 0.0

    BOUNDS: ClassVar[dict[str, Bound]] = {
        "n_steps": Bound(1, 1_000_000, "steps per env per rollout"),
        "n_epochs": Bound(1, 1_000, "passes over a rollout"),
        "gae_lambda": Bound(0.0, 1.0, "a GAE weight"),
        "clip_range": Bound(0.0, 10.0, "a PPO ratio clip", low_open=True),
    }

    def check(self) -> None:
        super().check()
        value = self.ent_coef
        if isinstance(value, str) or not ENT_COEF_BOUND.contains(value):
            raise ConfigError(
                f"train.ent_coef: PPO takes a fixed number in {ENT_COEF_BOUND.describe()} (its "
                f'entropy bonus, {ENT_COEF_BOUND.why}; "auto" is SAC\'s tuned one), got {value!r}'
            )
