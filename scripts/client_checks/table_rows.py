"""Issue 30's table, row by row, as a user of each client would meet it (run by
scripts/client_checks.sh in the project's own venv; RLlib and BenchMARL have checks of their own).

Each row prints what it measured and ``ok`` or ``FAILED``; the exit status is 1 if any failed.
"""

from __future__ import annotations

import os
import sys
import time
import warnings
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import SyncVectorEnv

import siege_mj
from siege_mj.config import TaskConfig

ID = "siege_mj/SiegeKinematic-v1"
ROWS: list[tuple[str, Callable[[], dict[str, Any]]]] = []


def row(title: str) -> Callable[[Callable[[], dict[str, Any]]], Callable[[], dict[str, Any]]]:
    """Register a row: the function returns what it measured, with ``ok`` (bool) among it."""

    def register(check: Callable[[], dict[str, Any]]) -> Callable[[], dict[str, Any]]:
        ROWS.append((title, check))
        return check

    return register


@row("README's SAC/PPO on SiegeVecEnv(8, 'mujoco'): logs, VecMonitor, success rate")
def sb3_siege_vec_env() -> dict[str, Any]:
    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.vec_env import VecMonitor

    from siege_mj.envs.vector import SiegeVecEnv

    task = TaskConfig(max_steps=20)  # episodes end within the few steps trained
    out: dict[str, Any] = {}
    sac = SAC("MlpPolicy", SiegeVecEnv(8, "mujoco", task, seed=0), learning_starts=40, seed=0)
    sac.learn(200, log_interval=1)  # was: KeyError 'r' at the first log dump
    out["sac_timesteps"] = sac.num_timesteps
    out["sac_success_buffer"] = len(sac.ep_success_buffer)
    monitored = VecMonitor(SiegeVecEnv(8, "mujoco", task, seed=0), info_keywords=("is_success",))
    ppo = PPO("MlpPolicy", monitored, n_steps=20, batch_size=80, n_epochs=1, seed=0, device="cpu")
    ppo.learn(320)
    out["ppo_timesteps"] = ppo.num_timesteps
    out["ppo_episodes"] = len(ppo.ep_info_buffer)
    out["ppo_episode_keys"] = sorted(ppo.ep_info_buffer[0])
    out["ok"] = out["sac_success_buffer"] >= 8 and "is_success" in out["ppo_episode_keys"]
    return out


@row("gym.make_vec(..., num_envs=N) infos: masks, flat keys, object final_obs")
def make_vec_infos() -> dict[str, Any]:
    envs = gym.make_vec(ID, num_envs=3, max_steps=5)
    _, reset_info = envs.reset(seed=0)
    for _ in range(5):
        _, _, terminated, truncated, info = envs.step(envs.action_space.sample())
    keys = {"is_success", "outcome", "TimeLimit.truncated", "siege_steps", "siege_capture_time_s"}
    out = {
        "reset_has_episode_seed_mask": "_episode_seed" in reset_info,
        "step_has_keys": sorted(keys & set(info)),
        "reward_terms_shape": list(np.shape(info["reward_terms"])),
        "final_obs_dtype": str(info["final_obs"].dtype),
        "ended": int(np.sum(terminated | truncated)),
    }
    out["ok"] = (
        out["reset_has_episode_seed_mask"]
        and len(out["step_has_keys"]) == len(keys)
        and out["final_obs_dtype"] == "object"
        and out["ended"] == 3
    )
    return out


@row("Gymnasium's vector wrappers on make_vec (next-step mode) against the sync fallback")
def vector_wrappers() -> dict[str, Any]:
    from gymnasium.wrappers.vector import (
        DtypeObservation,
        FlattenObservation,
        NormalizeObservation,
        TransformObservation,
    )

    def wrapped(envs: Any) -> Any:
        space = envs.observation_space
        envs = DtypeObservation(NormalizeObservation(FlattenObservation(envs)), np.float64)
        return TransformObservation(envs, lambda obs: np.clip(obs, -5, 5), space)

    worlds, steps = 16, 300
    rates = {}
    for name, make in (
        ("make_vec", lambda: gym.make_vec(ID, num_envs=worlds, autoreset_mode="NextStep")),
        ("sync", lambda: SyncVectorEnv([lambda: gym.make(ID) for _ in range(worlds)])),
    ):
        envs = wrapped(make())
        envs.reset(seed=0)
        actions = np.random.default_rng(0).uniform(-1, 1, (steps, worlds, 6)).astype(np.float32)
        start = time.perf_counter()
        for action in actions:
            envs.step(action)
        rates[name] = worlds * steps / (time.perf_counter() - start)
    return {
        "worlds": worlds,
        "env_steps_per_s_make_vec": round(rates["make_vec"]),
        "env_steps_per_s_sync_fallback": round(rates["sync"]),
        "speedup": round(rates["make_vec"] / rates["sync"], 1),
        "ok": True,
    }


@row("TorchRL GymEnv by id (its frameskip retry) and GymWrapper over make_vec")
def torchrl_gym() -> dict[str, Any]:
    from torchrl.envs import GymEnv, GymWrapper
    from torchrl.envs.utils import check_env_specs

    env = GymEnv(ID)
    check_env_specs(env)
    vec = GymWrapper(gym.make_vec(ID, num_envs=3))
    check_env_specs(vec)
    data = vec.rollout(4, break_when_any_done=False)
    return {
        "gym_env_rollout": list(env.rollout(5)["next", "reward"].shape),
        "make_vec_autoreset_mode": str(vec._env.autoreset_mode),
        "gym_wrapper_rollout": list(data.shape),
        "ok": True,
    }


@row("TorchRL auto_register_info_dict on the single env (through NumpyInfos)")
def torchrl_infos() -> dict[str, Any]:
    from torchrl.envs import GymWrapper

    from siege_mj.envs.infos import NumpyInfos

    env = GymWrapper(NumpyInfos(gym.make(ID))).auto_register_info_dict()
    data = env.rollout(4)
    keys = [k for k in data["next"].keys() if k in ("is_success", "siege_steps")]  # noqa: SIM118
    return {"info_keys_registered": sorted(keys), "ok": len(keys) == 2}


@row("make_vec(..., render_mode='rgb_array')")
def make_vec_render() -> dict[str, Any]:
    envs = gym.make_vec(ID, num_envs=2, render_mode="rgb_array")
    envs.reset(seed=0)
    frames = envs.render()
    envs.close()
    return {"frames": len(frames), "frame_shape": list(frames[0].shape), "ok": len(frames) == 2}


@row("env.spec.max_episode_steps and an outer TimeLimit")
def episode_limit() -> dict[str, Any]:
    env = gym.make(ID)
    short = gym.make(ID, max_episode_steps=5)  # an outer cut before the task's own limit
    short.reset(seed=0)
    for _ in range(5):
        _, _, terminated, truncated, info = short.step(np.zeros(6, dtype=np.float32))
    matched = gym.make(ID, max_steps=5, max_episode_steps=5)  # the README's way to shorten
    matched.reset(seed=0)
    for _ in range(5):
        _, _, _, matched_truncated, matched_info = matched.step(np.zeros(6, dtype=np.float32))
    return {
        "max_episode_steps": env.spec.max_episode_steps,
        "outer_cut_truncated": bool(truncated and not terminated),
        "outer_cut_info_TimeLimit.truncated": info["TimeLimit.truncated"],
        "max_steps_too_truncated": bool(matched_truncated),
        "max_steps_too_info_TimeLimit.truncated": matched_info["TimeLimit.truncated"],
        "ok": env.spec.max_episode_steps == 300 and matched_info["TimeLimit.truncated"],
    }


@row("the single gym env with render_mode='human'")
def human_mode() -> dict[str, Any]:
    env = gym.make(ID, render_mode="human")
    env.reset(seed=0)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        shown = env.render()
    display = bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    return {
        "render_modes": env.metadata["render_modes"],
        "display": display,
        "warnings_without_display": [str(w.message)[:60] for w in caught],
        "ok": shown is None,
    }


@row("dm_control's action_noise.Wrapper on siege_mj.dm_env()")
def dm_control_noise() -> dict[str, Any]:
    from dm_control.suite.wrappers import action_noise

    env = action_noise.Wrapper(siege_mj.dm_env(backend="kinematic", seed=3), scale=0.2)
    env.reset()
    rewards = [float(env.step(np.zeros(6)).reward) for _ in range(3)]
    return {"rewards": [round(r, 4) for r in rewards], "ok": all(np.isfinite(rewards))}


@row("SuperSuit -> SB3 (SuperSuit's reset info at done steps) and SiegeAgentVecEnv")
def supersuit() -> dict[str, Any]:
    import supersuit as ss

    from siege_mj.envs import siege_v1
    from siege_mj.envs.agents import SiegeAgentVecEnv

    def done_infos(vec: Any, steps: int) -> list[dict[str, Any]]:
        vec.reset()
        found = []
        for _ in range(steps):
            _, _, dones, infos = vec.step(np.zeros((vec.num_envs, 2), dtype=np.float32))
            found += [info for info, done in zip(infos, dones, strict=True) if done]
        return found

    penv = siege_v1.parallel_env(backend="kinematic", agent_observation="ego", max_cycles=6)
    ours = SiegeAgentVecEnv(2, "kinematic", TaskConfig(max_steps=6))
    theirs = done_infos(
        ss.concat_vec_envs_v1(
            ss.pettingzoo_env_to_vec_env_v1(penv), 1, base_class="stable_baselines3"
        ),
        6,
    )
    mine = done_infos(ours, 6)
    return {
        # SuperSuit hands over the next episode's reset info: 0 steps, outcome -1 (running)
        "supersuit_done_infos_siege_steps": sorted({int(i["siege_steps"]) for i in theirs}),
        "supersuit_done_infos_outcome": sorted({int(i["outcome"]) for i in theirs}),
        # SiegeAgentVecEnv: the ending step's outcome and is_success
        "agent_vec_env_done_infos_outcome": sorted({i["outcome"] for i in mine}),
        "agent_vec_env_done_infos_have_is_success": all("is_success" in i for i in mine),
        "ok": bool(mine) and all(i["outcome"] != "running" and "is_success" in i for i in mine),
    }


@row("per-pursuer returns under random actions, without and with shuffle_pursuers")
def agent_returns() -> dict[str, Any]:
    from siege_mj.envs import siege_v1

    out: dict[str, Any] = {"episodes": 200}
    for shuffle in (False, True):
        env = siege_v1.parallel_env(backend="kinematic", shuffle_pursuers=shuffle)
        rng = np.random.default_rng(0)
        totals = np.zeros((out["episodes"], env.n))
        for episode in range(out["episodes"]):
            env.reset(seed=episode)
            while env.agents:
                actions = {a: rng.uniform(-1, 1, 2).astype(np.float32) for a in env.agents}
                _, rewards, _, _, _ = env.step(actions)
                totals[episode] += [rewards[a] for a in env.possible_agents]
        mean = totals.mean(0)
        se = totals.std(0, ddof=1) / np.sqrt(out["episodes"])
        out[f"shuffle_{shuffle}_mean_return_by_pursuer"] = [round(float(m), 1) for m in mean]
        out[f"shuffle_{shuffle}_standard_error"] = [round(float(s), 1) for s in se]
    out["ok"] = True  # a measurement: the design choice the README exposes
    return out


def main() -> int:
    """Every row; exit 1 if one failed or raised."""
    warnings.filterwarnings("ignore")  # the clients' notes on versions and deprecations
    failed = 0
    for title, check in ROWS:
        start = time.perf_counter()
        try:
            measured = check()
        except Exception as err:  # a row that raises is a failed row, the others still run
            measured = {"ok": False, "error": f"{type(err).__name__}: {err}"}
        ok = measured.pop("ok")
        failed += not ok
        print(f"## {title}")
        for key, value in measured.items():
            print(f"  {key}: {value}")
        print(f"  -> {'ok' if ok else 'FAILED'} ({time.perf_counter() - start:.1f} s)", flush=True)
    print(f"table rows: {len(ROWS) - failed} ok, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
