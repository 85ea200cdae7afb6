"""The gap evader (siege_mj/task/evaders/gap.py) against the shipped team policies and tuned
variants of traditional_team, on the kinematic twin: why it is not yet a hard task (no witness
reaches 90 %).

    python benchmarks/gap_evader.py > results/suite/gap_evader.txt
"""

from __future__ import annotations

import collections
import dataclasses

from siege_mj.config import EvaderConfig, TaskConfig
from siege_mj.control.traditional import TEAM_GAINS, TraditionalController
from siege_mj.evaluation.policies import ScriptedPolicy
from siege_mj.evaluation.runner import evaluate

EPISODES = 100
FAST_ARC = {"max_tangential_speed_mps": 0.5, "tangential_gain": 3.0}
VARIANTS = {
    "TEAM_GAINS": {},
    "slower shrink (0.05 m/s)": {"shrink_speed_mps": 0.05},
    "lead 0.5 s": {"lead_time_s": 0.5},
    "standoff 0.9 m": {"standoff_radius_m": 0.9},
    "fast arc": FAST_ARC,
    "fast arc, target clearance 0.27 m": {
        **FAST_ARC,
        "target_clearance_m": 0.27,
        "target_clearance_gain": 10.0,
    },
    "fast arc, no gradual shrink": {**FAST_ARC, "shrink_speed_mps": None},
}


def line(label: str, policy: object, task: TaskConfig) -> None:
    result = evaluate(policy, task, "kinematic", range(EPISODES), progress=False)
    outcomes = collections.Counter(e["outcome"] for e in result.per_episode)
    rest = ", ".join(f"{k} {v}" for k, v in sorted(outcomes.items()))
    print(f"  {label:<52} {result.summary['success_rate']:5.0%}  ({rest})")


def main() -> None:
    print(f"gap evader at its defaults, kinematic twin, random starts 0..{EPISODES - 1}: success")
    for n in (3, 6):
        task = TaskConfig(scenarios="random", n_pursuers=n, evader=EvaderConfig(strategy="gap"))
        print(f"\nn = {n}")
        for name in ("team_ppo", "team_bc"):
            line(name, name, task)
        for label, changes in VARIANTS.items():
            gains = dataclasses.replace(TEAM_GAINS, **changes)
            line(
                f"traditional_team, {label}",
                ScriptedPolicy(TraditionalController(task, gains=gains)),
                task,
            )


if __name__ == "__main__":
    main()
