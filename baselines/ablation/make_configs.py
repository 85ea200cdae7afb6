"""Write the ablation chain's configs: each is baselines/attn_sac.toml (or, for names that start
with "sac_" or "td3_", baselines/sac.toml or baselines/td3.toml) with the stated changes.

Run `python baselines/ablation/make_configs.py` after editing the final configuration, so that every
step of the chain differs from it only in what its name says (hyperparameters stay identical).
"""

from __future__ import annotations

import tomllib
from pathlib import Path

HERE = Path(__file__).resolve().parent
FINAL = HERE.parent / "attn_sac.toml"
PLAIN_SAC = HERE.parent / "sac.toml"
TD3 = HERE.parent / "td3.toml"

# Steps 01-10 were run before noisy demonstrations became part of the final configuration, 02-11
# before the "relative" observation did, and 01-12 before the "wide" start distribution did.
CLEAN_DEMOS = {"demo_action_noise_std": 0.0}
BEARING = {"observation": "paper_bearing", "scenarios": "random"}
RANDOM_STARTS = {"scenarios": "random"}
NO_AIDS = {
    "demo_transitions": 0,
    "bc_pretrain_steps": 0,
    "critic_warmup_steps": 0,
    "bc_weight": 0.0,
    **CLEAN_DEMOS,
}

# name -> (one-line description, [train] changes, [task] changes, [task.reward] changes)
CHAIN: dict[str, tuple[str, dict, dict, dict]] = {
    "01_paper_literal": (
        "the paper as printed: eq. (12) observation, paper reward, no learning aids",
        NO_AIDS,
        {"observation": "paper", **RANDOM_STARTS},
        {"kind": "paper"},
    ),
    "02_bearing": (
        "+ bearing to the target in each pursuer's frame (observation paper_bearing)",
        NO_AIDS,
        BEARING,
        {"kind": "paper"},
    ),
    "03_reward_fix": ("+ the shaped reward (potential-based progress terms)", NO_AIDS, BEARING, {}),
    "04_demos": (
        "+ 40k Traditional-controller transitions in the replay buffer",
        {"bc_pretrain_steps": 0, "critic_warmup_steps": 0, "bc_weight": 0.0, **CLEAN_DEMOS},
        BEARING,
        {},
    ),
    "05_bc": (
        "+ behaviour cloning (10k steps) and critic warm-up (5k steps) before RL",
        {"bc_weight": 0.0, **CLEAN_DEMOS},
        BEARING,
        {},
    ),
    "06_bc_term": (
        "+ the TD3+BC-style term (weight 50) on the actor during RL",
        CLEAN_DEMOS,
        BEARING,
        {},
    ),
    "sac_06_bc_term": (
        "plain SAC with step 06's aids (clean demonstrations)",
        CLEAN_DEMOS,
        BEARING,
        {},
    ),
    "07_curriculum": (
        "06 + capture-tolerance curriculum over the first 50k steps",
        {"curriculum_steps": 50000, **CLEAN_DEMOS},
        BEARING,
        {},
    ),
    "08_kinematic": (
        "06 + the first 30k steps on the kinematic twin",
        {"pretrain_kinematic_steps": 30000, **CLEAN_DEMOS},
        BEARING,
        {},
    ),
    "09_entity": (
        "06 + parameter sharing in the critic (one token per vehicle)",
        {"critic": "entity", **CLEAN_DEMOS},
        BEARING,
        {},
    ),
    "11_noisy_demos": (
        "06, demonstrations executed with Gaussian action noise (std 0.3)",
        {"demo_action_noise_std": 0.3},
        BEARING,
        {},
    ),
    "sac_11_noisy_demos": (
        "plain SAC with 11's aids (noisy demonstrations, paper_bearing observation)",
        {"demo_action_noise_std": 0.3},
        BEARING,
        {},
    ),
    "td3_11_noisy_demos": (
        "TD3 (traditional reward) with noisy demonstrations and the paper_bearing observation",
        {},
        BEARING,
        {},
    ),
    "12_relative_obs": (
        "11, observation 'relative' (no world yaws; each pursuer's side of the target)",
        {},
        RANDOM_STARTS,
        {},
    ),
    "sac_12_relative_obs": ("plain SAC with 12's aids", {}, RANDOM_STARTS, {}),
    "td3_12_relative_obs": ("TD3 with 12's aids", {}, RANDOM_STARTS, {}),
    # 13 is baselines/attn_sac.toml itself (and sac_13, td3_13 baselines/sac.toml, baselines/td3.toml).
    "13_relative_wide": ("12, trained on the 'wide' start distribution: final", {}, {}, {}),
    "10_wide_starts": (
        "06, trained (and its periodic evaluation) on the 'wide' start distribution",
        CLEAN_DEMOS,
        {**BEARING, "scenarios": "wide"},  # wide starts with the paper_bearing observation
        {},
    ),
}


def _value(value: object) -> str:
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, list):
        return "[" + ", ".join(_value(v) for v in value) + "]"
    return repr(value)


def _table(name: str, items: dict) -> list[str]:
    return [
        f"[{name}]",
        *(f"{k} = {_value(v)}" for k, v in items.items() if not isinstance(v, dict)),
    ]


def main() -> None:
    for name, (description, train, task, reward) in CHAIN.items():
        base = {"sac": PLAIN_SAC, "td3": TD3}.get(name.split("_")[0], FINAL)
        final = tomllib.loads(base.read_text())
        task_table = {**final["task"], **task}
        lines = [
            f"# Ablation step {name}: {description}.",
            f"# Generated by baselines/ablation/make_configs.py from baselines/{base.name}.",
            *_table("train", {**final["train"], **train}),
            "",
            *_table("task", task_table),
            "",
            *_table("task.reward", {**final["task"].get("reward", {}), **reward}),
        ]
        (HERE / f"{name}.toml").write_text("\n".join(lines) + "\n")
        print(f"wrote {HERE / name}.toml")


if __name__ == "__main__":
    main()
