"""Ship a training run's selected model as a policy-only checkpoint in baselines/checkpoints/.

Writes ALGO.policy.pt (the actor weights of the run's best_model.zip by default: best periodic
evaluation, on seeds disjoint from the test seeds) and ALGO.policy.json (how to rebuild the policy,
the spaces, the observation it was trained on, the source zip's sha256 and this command; format:
siege_mj/algorithms/policy_file.py), ALGO.toml (the run's config.toml), ALGO_curve.json (success
rate and episode reward against steps) and ALGO_budget.json (steps, wall time, the evaluation that
selected the model, and the command that trained it).

    python scripts/ship_checkpoint.py ALGO RUN_DIR [--model best|final] [--command "siege-mj train ..."]
    python scripts/ship_checkpoint.py ALGO --convert ZIP   # ZIP with ALGO.toml already shipped
    python scripts/ship_checkpoint.py --resign FILE.policy.pt|FILE.agent.pt [...]

--convert rewrites an SB3 zip that was shipped before (its ALGO.toml, budget and curve files stay
as they are) in the policy-only format.

--resign signs the JSON of policy files (``.policy.pt`` / ``.agent.pt``) of the unsigned format
(``siege_mj.policy/1``, ``siege_mj.agent_actor/1``), or of a file whose JSON you edited on purpose:
it checks the weights' checksum and every field, sets the format to the signed one and writes the
signature over the weights and the JSON (:func:`siege_mj.files.file_signature`). The weights' bytes
are not touched. Sign only files you have looked at: the loaders trust a signed file's JSON.

Loading an SB3 zip unpickles objects that can run code, so ``siege-mj eval`` and the other commands
refuse zips without ``--trust-checkpoint``; this script loads the zip it is given as trusted (with a
warning on stderr): run it only on your own run folders.
"""

from __future__ import annotations

import argparse
import json
import shlex
import shutil
import sys
from pathlib import Path

from siege_mj import algorithms
from siege_mj.algorithms.policy_file import (
    WEIGHTS_SUFFIX,
    PolicyFileError,
    resign,
    save_policy_file,
    zip_policy_sha256,
)
from siege_mj.config import load_train_config
from siege_mj.evaluation import shared
from siege_mj.evaluation.policies import load_sb3_model
from siege_mj.files import sha256_file
from siege_mj.reporting.plots import load_run_curve
from siege_mj.resources import checkpoint_dir
from siege_mj.training.checkpoints import latest_valid_checkpoint

ROOT = Path(__file__).resolve().parents[1]


def _display(path: Path) -> str:
    try:
        return str(path.resolve().relative_to(ROOT))
    except ValueError:
        return str(path)


def write_policy(name: str, model_zip: Path, config_toml: Path, command: str) -> Path:
    """Load ``model_zip`` with its algorithm's SB3 class and write NAME.policy.pt/.json."""
    train, task = load_train_config(config_toml)
    # The zip is the maintainer's own run (or one shipped before), so it is trusted explicitly.
    model = load_sb3_model(model_zip, algorithms.get(train.algo).model_class(), trust=True)
    # The digest benchmarks/ablation_report.py compares with the run folders' best models.
    policy_pth = zip_policy_sha256(model_zip)
    source = {
        "file": _display(model_zip),
        "sha256": sha256_file(model_zip),
        "policy_pth_sha256": policy_pth,
    }
    weights, _ = save_policy_file(
        model, train, task, checkpoint_dir() / f"{name}{WEIGHTS_SUFFIX}", source, command
    )
    return weights


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("algo", nargs="?")
    parser.add_argument("run_dir", type=Path, nargs="?")
    parser.add_argument("--model", choices=("best", "final"), default="best")
    parser.add_argument("--convert", type=Path, metavar="ZIP", help="a previously shipped SB3 zip")
    parser.add_argument(
        "--command", help="the command that trained the run (recorded in the budget file)"
    )
    parser.add_argument(
        "--resign",
        type=Path,
        nargs="+",
        metavar="FILE",
        help="sign the JSON of these .policy.pt / .agent.pt files (weights untouched)",
    )
    args = parser.parse_args()
    if args.resign:
        for weights in args.resign:
            try:
                if weights.name.endswith(shared.WEIGHTS_SUFFIX):
                    path = shared.resign(weights)
                elif weights.name.endswith(WEIGHTS_SUFFIX):
                    path = resign(weights)
                else:
                    raise SystemExit(
                        f"{weights}: --resign takes {WEIGHTS_SUFFIX} or {shared.WEIGHTS_SUFFIX} files"
                    )
            except (PolicyFileError, shared.AgentFileError) as err:
                raise SystemExit(f"ship_checkpoint: {err}") from None
            print(f"signed {_display(path)}")
        return
    if args.algo is None:
        parser.error("ALGO is required (or --resign FILE ...)")
    this_command = shlex.join(["python", "scripts/ship_checkpoint.py", *sys.argv[1:]])
    folder = checkpoint_dir()
    if args.convert is not None:
        config = folder / f"{args.algo}.toml"
        if not config.exists():
            raise SystemExit(f"{config} not found: --convert needs the shipped training config")
        weights = write_policy(args.algo, args.convert, config, this_command)
        print(f"converted {args.convert} -> {weights} ({weights.stat().st_size / 1024:.0f} KB)")
        return
    if args.run_dir is None:
        raise SystemExit("RUN_DIR is required (or --convert ZIP)")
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
    folder.mkdir(parents=True, exist_ok=True)
    weights = write_policy(args.algo, model, run / "config.toml", this_command)
    shutil.copyfile(run / "config.toml", folder / f"{args.algo}.toml")
    (folder / f"{args.algo}_curve.json").write_text(json.dumps(load_run_curve(run)) + "\n")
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
    (folder / f"{args.algo}_budget.json").write_text(json.dumps(budget, indent=1) + "\n")
    size_kb = weights.stat().st_size / 1024
    print(
        f"shipped {args.algo}: {model} -> {weights} ({size_kb:.0f} KB), "
        f"{budget['trained_steps']} steps, {budget['wall_s'] / 60:.1f} min"
    )


if __name__ == "__main__":
    main()
