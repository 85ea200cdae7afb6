"""siege_mj.integrations (issue 30): the suite's tasks as TorchRL's multi-agent trainers and
BenchMARL read them. What needs no BenchMARL runs here: the task configs, the TorchRL env with its
specs, the capture rate the BenchMARL task logs, and a MAPPO update through TorchRL on that env
(BenchMARL's MAPPO is TorchRL's ClipPPOLoss over MultiAgentMLP). BenchMARL itself pins
torchrl<0.12, which clashes with this venv's; its MAPPO trains on the task in
scripts/client_checks.sh (reports/clients/client_checks.txt)."""

from __future__ import annotations

import importlib
import importlib.util
import math
import warnings

import numpy as np
import pytest
import torch

from siege_mj.integrations import torchrl_marl
from siege_mj.task import suite

pytest.importorskip("torchrl")
from tensordict import TensorDict

SHORT = {"backend": "kinematic", "max_cycles": 15}


def short_config(task: str = "Random3") -> dict:
    return {**torchrl_marl.default_config(task), **SHORT}


def test_every_suite_task_is_a_task_with_its_own_limit_and_a_backend_it_runs_on() -> None:
    names = torchrl_marl.task_names()
    assert names == suite.names()
    members = [torchrl_marl.member_name(name) for name in names]
    assert len(set(members)) == len(members)  # upper-casing keeps them apart
    for name in names:
        config = torchrl_marl.default_config(name)
        named = suite.get(name)
        assert config["task"] == name and config["backend"] in named.backends
        assert torchrl_marl.max_steps(config) == named.task.max_steps
    env = torchrl_marl.parallel_env(short_config("Random4"))
    assert env.possible_agents == [f"pursuer_{i}" for i in range(4)]
    assert env.agent_observation_kind == "ego"


def test_the_env_has_one_group_a_global_state_and_no_masks() -> None:
    from torchrl.envs.utils import check_env_specs

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # TorchRL's note on the PettingZoo version it tests
        env = torchrl_marl.make_env(short_config(), seed=0)
        check_env_specs(env)
    assert env.group_map == {torchrl_marl.GROUP: ["pursuer_0", "pursuer_1", "pursuer_2"]}
    observation = torchrl_marl.observation_spec(env)
    assert list(observation.keys(True, True)) == [(torchrl_marl.GROUP, "observation")]
    state = torchrl_marl.state_spec(env)
    assert state["state"].shape == env.state_space.shape
    assert torchrl_marl.action_mask_spec(env) is None
    info = torchrl_marl.info_spec(env)[torchrl_marl.GROUP, "info"]
    assert {"is_success", "outcome", "siege_steps", "TimeLimit.truncated"} <= set(info.keys())


def test_episode_outcomes_count_ended_episodes_and_their_captures() -> None:
    # Two envs x four steps; three episodes end, two of them in a capture.
    done = torch.tensor([[0, 1, 0, 0], [1, 0, 0, 1]], dtype=torch.bool)[..., None]
    success = torch.zeros(2, 4, 3)
    success[0, 1], success[1, 3] = 1.0, 1.0  # every pursuer carries the episode's flag
    batch = TensorDict(
        {"next": {"done": done, torchrl_marl.GROUP: {"info": {"is_success": success}}}},
        batch_size=[2, 4],
    )
    assert torchrl_marl.episode_outcomes(batch) == {
        "episodes": 3.0,
        "success_rate": pytest.approx(2 / 3),
    }
    nothing = batch.clone()
    nothing["next", "done"] = torch.zeros_like(done)
    assert torchrl_marl.episode_outcomes(nothing) == {}


def test_episode_outcomes_agree_with_the_envs_own_episode_ends() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        env = torchrl_marl.make_env(short_config(), seed=1)
        data = env.rollout(45, break_when_any_done=False)
    steps = data["next", torchrl_marl.GROUP, "info", "siege_steps"][:, 0]
    done = data["next", "done"].squeeze(-1)
    # an episode ends exactly where the env's step count resets, at most max_cycles steps in
    assert done.sum() >= 3
    assert torch.all(steps[done] <= SHORT["max_cycles"])
    assert torch.all(steps[1:][done[:-1]] == 1)
    outcomes = torchrl_marl.episode_outcomes(data)
    assert outcomes["episodes"] == float(done.sum())
    captured = data["next", torchrl_marl.GROUP, "info", "is_success"][:, 0][done]
    assert outcomes["success_rate"] == pytest.approx(float(captured.mean()))


def test_mappo_trains_through_torchrl_on_the_integration_env() -> None:
    """Two iterations of MAPPO as BenchMARL builds it: a shared MultiAgentMLP actor, a centralised
    critic on the global state, TorchRL's GAE and ClipPPOLoss, frames from a Collector."""
    from tensordict.nn import NormalParamExtractor, TensorDictModule
    from torch import nn
    from torchrl.collectors import Collector
    from torchrl.modules import MultiAgentMLP, ProbabilisticActor, TanhNormal
    from torchrl.objectives import ClipPPOLoss, ValueEstimators

    torch.manual_seed(0)
    group = torchrl_marl.GROUP
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        env = torchrl_marl.make_env(short_config(), seed=0)
    n_agents = len(env.group_map[group])
    n_obs = env.observation_spec[group, "observation"].shape[-1]
    n_state = env.observation_spec["state"].shape[-1]
    action_spec = env.full_action_spec[group, "action"]
    actor_net = nn.Sequential(
        MultiAgentMLP(
            n_obs,
            2 * action_spec.shape[-1],
            n_agents,
            centralized=False,
            share_params=True,
            depth=1,
            num_cells=32,
        ),
        NormalParamExtractor(),
    )
    actor = ProbabilisticActor(
        TensorDictModule(actor_net, [(group, "observation")], [(group, "loc"), (group, "scale")]),
        in_keys=[(group, "loc"), (group, "scale")],
        out_keys=[(group, "action")],
        spec=action_spec,
        distribution_class=TanhNormal,
        distribution_kwargs={"low": action_spec.space.low, "high": action_spec.space.high},
        return_log_prob=True,
        log_prob_key=(group, "sample_log_prob"),
    )
    critic = TensorDictModule(
        _PerAgentValue(n_state, n_agents), ["state"], [(group, "state_value")]
    )
    loss = ClipPPOLoss(actor, critic)
    loss.set_keys(
        reward=(group, "reward"),
        action=(group, "action"),
        sample_log_prob=(group, "sample_log_prob"),
        value=(group, "state_value"),
        done=(group, "done"),
        terminated=(group, "terminated"),
    )
    loss.make_value_estimator(ValueEstimators.GAE, gamma=0.99, lmbda=0.9)
    optimizer = torch.optim.Adam(loss.parameters(), lr=3e-4)
    before = [p.detach().clone() for p in actor.parameters()]
    frames, iterations = 0, 0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        collector = Collector(env, actor, frames_per_batch=60, total_frames=120)
        for batch in collector:
            terms = loss(batch)  # GAE over the batch's time axis, then the clipped objective
            total = terms["loss_objective"] + terms["loss_critic"] + terms["loss_entropy"]
            optimizer.zero_grad()
            total.backward()
            optimizer.step()
            assert all(math.isfinite(float(terms[k])) for k in ("loss_objective", "loss_critic"))
            frames += batch.numel()
            iterations += 1
        collector.shutdown()
    assert (iterations, frames) == (2, 120)
    assert any(not torch.equal(a, b) for a, b in zip(before, actor.parameters(), strict=True))


class _PerAgentValue(torch.nn.Module):
    """A centralised critic: the global state in, one value per agent out (``(..., n, 1)``)."""

    def __init__(self, n_state: int, n_agents: int) -> None:
        super().__init__()
        self.net = torch.nn.Sequential(
            torch.nn.Linear(n_state, 32), torch.nn.Tanh(), torch.nn.Linear(32, n_agents)
        )

    def forward(self, state: torch.Tensor) -> torch.Tensor:
        return self.net(state).unsqueeze(-1)


def test_the_benchmarl_module_names_its_extra_or_builds_the_suite_tasks() -> None:
    if importlib.util.find_spec("benchmarl") is None:  # this project's venv: BenchMARL clashes
        with pytest.raises(ModuleNotFoundError, match=r"siege-mj\[benchmarl\]") as caught:
            importlib.import_module("siege_mj.integrations.benchmarl")
        assert caught.value.name == "benchmarl"
        return
    from siege_mj.integrations.benchmarl import SiegeTask  # pragma: no cover (client_checks)

    assert [member.task_name for member in SiegeTask] == suite.names()
    task = SiegeTask.RANDOM4.get_task()
    assert task.config == torchrl_marl.default_config("Random4")
    assert np.isfinite(task.max_steps(None))
