"""Writes results/heldout_scenarios.json: 100 start poses outside the training distribution.

Training and the standard evaluation draw starts around the paper's Fig. 8 layout (pursuers on one
side of the target, within 0.3 m of their paper positions). The held-out set places the target
anywhere in a 2 m square with any heading, and the pursuers at random bearings all around it, at
0.6-1.2 m, with random headings; every pair starts at least 0.35 m apart.

    python examples/make_heldout_scenarios.py
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from siege_mj.config import TaskConfig
from siege_mj.scenarios import Scenario, default_endpoint, save_scenarios, start_problems

OUT = Path(__file__).resolve().parents[1] / "results" / "heldout_scenarios.json"
COUNT = 100
SEED = 2026


def main() -> None:
    task = TaskConfig()
    rng = np.random.default_rng(SEED)
    scenarios: list[Scenario] = []
    while len(scenarios) < COUNT:
        target_xy = rng.uniform(-1.0, 1.0, 2)
        bearings = rng.uniform(-np.pi, np.pi, task.n_pursuers)
        ranges = rng.uniform(0.6, 1.2, task.n_pursuers)
        pursuers_xy = target_xy + ranges[:, None] * np.c_[np.cos(bearings), np.sin(bearings)]
        scenario = Scenario(
            target=np.array([*target_xy, rng.uniform(-np.pi, np.pi)]),
            pursuers=np.c_[pursuers_xy, rng.uniform(-np.pi, np.pi, task.n_pursuers)],
            endpoint=default_endpoint(target_xy, pursuers_xy, task.evader.endpoint_distance_m),
        )
        if not start_problems(scenario, task, clearance_m=0.35 - task.collision_distance_m):
            scenarios.append(scenario)
    OUT.parent.mkdir(parents=True, exist_ok=True)
    save_scenarios(OUT, scenarios)
    print(f"wrote {len(scenarios)} scenarios to {OUT}")


if __name__ == "__main__":
    main()
