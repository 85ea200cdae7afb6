"""Copy a training run's selected model into baselines/checkpoints/ as a shipped policy.

Writes ALGO.zip (the run's best_model.zip by default: best periodic evaluation, on seeds disjoint
from the test seeds), ALGO.toml (the run's config.toml: the observation it was trained on),
ALGO_curve.json (success rate and episode reward against steps) and ALGO_budget.json (steps, wall
time, the evaluation that selected the model, and the command that trained it).

    python scripts/ship_checkpoint.py ALGO RUN_DIR [--model best|final] [--command "siege-mj train ..."]
"""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path

from siege_mj.reporting.plots import load_run_curve
from siege_mj.training.run import latest_valid_checkpoint

CHECKPOINTS = Path(__file__).resolve().parents[1] / "baselines" / "checkpoints"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("algo")
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("--model", choices=("best", "final"), default="best")
    parser.add_argument(
        "--command", help="the command that trained the run (recorded in the budget file)"
    )
    args = parser.parse_args()
    run = args.run_dir
    model = run / f"{args.model}_model.zip"
    if not model.exists():
        raise SystemExit(f"{model} not found")
    found = latest_valid_checkpoint(run)
    if found is None:
        raise SystemExit(f"{run}: no valid checkpoint to read the budget from")
    _, state = found
    history = state["eval_history"]
    selected = (
        max(history, key=lambda p: p["success_rate"])
        if args.model == "best" and history
        else (history[-1] if history else None)
    )
    CHECKPOINTS.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(model, CHECKPOINTS / f"{args.algo}.zip")
    shutil.copyfile(run / "config.toml", CHECKPOINTS / f"{args.algo}.toml")
    (CHECKPOINTS / f"{args.algo}_curve.json").write_text(json.dumps(load_run_curve(run)) + "\n")
    budget = {
        "algo": args.algo,
        "model": f"{args.model}_model.zip",
        "trained_steps": state["num_timesteps"],
        "wall_s": round(state["wall_s"], 1),
        "selected_at_step": selected["step"] if selected else None,
        "selection_eval": {k: selected[k] for k in ("success_rate", "capture_time_s", "episodes")}
        if selected
        else None,
        "seed": state["seed"],
        "command": args.command or f"siege-mj train {args.algo} --seed {state['seed']} --out {run}",
    }
    (CHECKPOINTS / f"{args.algo}_budget.json").write_text(json.dumps(budget, indent=1) + "\n")
    size_kb = (CHECKPOINTS / f"{args.algo}.zip").stat().st_size / 1024
    print(
        f"shipped {args.algo}: {model} ({size_kb:.0f} KB), {budget['trained_steps']} steps, {budget['wall_s'] / 60:.1f} min"
    )


if __name__ == "__main__":
    main()
