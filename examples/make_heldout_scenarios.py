"""Writes the held-out start sets: 100 start poses each, outside the training distributions.

Training and the standard evaluation draw starts around the paper's Fig. 8 layout ("random":
pursuers on one side of the target, within 0.3 m of their paper positions). Both sets place the
target anywhere in a 2 m square with any heading and the pursuers at random bearings all around it
with random headings; every pair starts at least 0.35 m apart.

- results/heldout_scenarios.json: pursuers at 0.6-1.2 m from the target. Outside "random"; the
  "wide" training distribution (half its starts all around the target at 0.35-0.9 m) covers
  its nearer part.
- results/heldout_far_scenarios.json (--far): pursuers at 1.0-1.5 m, outside both.

    python examples/make_heldout_scenarios.py [--far]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from siege_mj.config import TaskConfig
from siege_mj.task.scenarios import Scenario, save_scenarios, scenario_around, start_problems

RESULTS = Path(__file__).resolve().parents[1] / "results"
COUNT = 100
SEED = 2026


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--far", action="store_true", help="pursuers at 1.0-1.5 m instead")
    args = parser.parse_args()
    ranges_m, out = (
        ((1.0, 1.5), RESULTS / "heldout_far_scenarios.json")
        if args.far
        else ((0.6, 1.2), RESULTS / "heldout_scenarios.json")
    )
    task = TaskConfig()
    rng = np.random.default_rng(SEED)
    scenarios: list[Scenario] = []
    while len(scenarios) < COUNT:
        scenario = scenario_around(task, rng, rng.uniform(-1.0, 1.0, 2), ranges_m)
        if not start_problems(scenario, task, clearance_m=0.35 - task.collision_distance_m):
            scenarios.append(scenario)
    out.parent.mkdir(parents=True, exist_ok=True)
    save_scenarios(out, scenarios)
    print(f"wrote {len(scenarios)} scenarios to {out}")


if __name__ == "__main__":
    main()
