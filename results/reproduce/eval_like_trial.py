"""The shipped attn_sac evaluated exactly as a table2 trial evaluates its own best model (the
trial's task on each episode set, batched worlds, one thread): success, capture time, collisions.

    python results/reproduce/eval_like_trial.py
"""

from __future__ import annotations

from siege_mj.evaluation.runner import evaluate
from siege_mj.sweep.spec import load_sweep
from siege_mj.sweep.trial import eval_task

spec = load_sweep("baselines/sweeps/table2.toml")
trial = next(t for t in spec.trials() if t.trial_id == "attn_sac_seed0")
_, task = trial.configs()
for name, scenarios in spec.eval.sets:
    summary = evaluate(
        "attn_sac", eval_task(task, scenarios), "mujoco", range(100), progress=False, nthread=1
    ).summary
    print(
        f"{name}: success {summary['success_rate']:.2f}, capture time "
        f"{summary['capture_time_s']:.4f} s, collisions {summary['collision_rate']:.2f}"
    )
