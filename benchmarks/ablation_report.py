"""The ablation study of issue 7: results/ablation/{summary.json, results.md, ablation.png}.

Reads the run folders written by `bash benchmarks/ablation_runs.sh` (and the first session's seed
runs of step 06's configuration), evaluates each run's selected model (best_model.zip: best periodic
evaluation on seeds >= 1,000,000) on the 100 test episodes (seeds 0-99, random starts, MuJoCo) and
on the two held-out sets of examples/make_heldout_scenarios.py, and writes

- summary.json: per run, its training curve (success rate on 100 evaluation episodes against env
  steps and wall time), the test and held-out results of its selected model, and the seed statistics
  of the attention-SAC and plain-SAC configurations run with three seeds (mean and 95% t-interval
  over seeds, and the attention critic's effect as the difference of means with a Welch interval),
  and whether each shipped checkpoint holds the weights of the run it came from;
- results.md: the same as tables;
- ablation.png: success against env steps and against wall time for the chain, and the seeds.

Evaluations are cached in results/ablation/runs/FOLDER/ (delete one to redo it); with the cache
alone (no run folders) the script rewrites the same files.

    python benchmarks/ablation_report.py [--runs ~/siege-runs]
"""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path

import numpy as np
from scipy import stats

from siege_mj.algorithms.policy_file import WEIGHTS_SUFFIX, read_metadata, zip_policy_sha256
from siege_mj.config import TaskConfig
from siege_mj.evaluation.runner import evaluate
from siege_mj.files import write_json_atomic

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "results" / "ablation"
SPLITS = {  # name -> scenarios of the 100 episodes (seeds 0-99)
    "test": "random",
    "heldout": str(ROOT / "results" / "heldout_scenarios.json"),
    "heldout_far": str(ROOT / "results" / "heldout_far_scenarios.json"),
}
TEST_SEEDS = range(100)

# (name, run folder relative to --runs, label); the chain in order, then the aids tried on top of 06.
CHAIN = [
    (
        "01_paper_literal",
        "ablation/01_paper_literal",
        "paper as printed (eq. 12 obs, paper reward)",
    ),
    ("02_bearing", "ablation/02_bearing", "+ bearing observation"),
    ("03_reward_fix", "ablation/03_reward_fix", "+ shaped reward"),
    ("04_demos", "ablation/04_demos", "+ 40k demonstrations in the buffer"),
    ("05_bc", "ablation/05_bc", "+ behaviour cloning and critic warm-up"),
    ("06_bc_term", "ablation/attn_sac_seed0", "+ BC term in RL"),
    ("07_curriculum", "ablation/07_curriculum", "06 + capture-tolerance curriculum"),
    ("08_kinematic", "ablation/08_kinematic", "06 + 30k steps on the kinematic twin"),
    ("09_entity", "ablation/09_entity", "06 + shared-parameter entity critic"),
    ("10_wide_starts", "ablation/10_wide_starts", "06, trained on 'wide' starts"),
    ("11_noisy_demos", "ablation/11_noisy_demos", "06 + noisy demonstrations"),
    ("11_noisy_demos_seed1", "ablation/11_noisy_demos_seed1", "the same, training seed 1"),
    ("11_noisy_demos_seed2", "ablation/11_noisy_demos_seed2", "the same, training seed 2"),
    ("sac_11_noisy_demos", "ablation/sac_11_noisy_demos", "plain SAC with 11's aids"),
    ("td3_11_noisy_demos", "ablation/td3_11_noisy_demos", "TD3 with 11's aids"),
    ("12_relative_obs", "ablation/12_relative_obs", "11 + 'relative' observation"),
    ("td3_12_relative_obs", "ablation/td3_12_relative_obs", "TD3 with 12's aids"),
    ("13_relative_wide", "ablation/13_relative_wide", "12, 'wide' starts = final attn_sac"),
    ("13_relative_wide_seed1", "ablation/13_relative_wide_seed1", "the same, training seed 1"),
    ("13_relative_wide_seed2", "ablation/13_relative_wide_seed2", "the same, training seed 2"),
    ("sac_13_relative_wide", "ablation/shipped_sac", "final plain SAC = shipped sac"),
    ("sac_13_relative_wide_seed1", "ablation/sac_13_relative_wide_seed1", "the same, seed 1"),
    ("sac_13_relative_wide_seed2", "ablation/sac_13_relative_wide_seed2", "the same, seed 2"),
    ("td3_13_relative_wide", "ablation/shipped_td3", "final TD3 = shipped td3"),
]
MAIN_LINE = ("01", "02", "03", "04", "05", "06", "11", "12", "13")  # solid in the plot; aids dashed
# Configurations over training seeds: the final ones (baselines/attn_sac.toml, baselines/sac.toml),
# step 11's (noisy demonstrations, paper_bearing observation) and step 06's (clean demonstrations).
SEEDS = {
    "attn_sac": [
        "ablation/13_relative_wide",
        "ablation/13_relative_wide_seed1",
        "ablation/13_relative_wide_seed2",
    ],
    "sac": [
        "ablation/shipped_sac",
        "ablation/sac_13_relative_wide_seed1",
        "ablation/sac_13_relative_wide_seed2",
    ],
    "attn_sac_11": [
        "ablation/11_noisy_demos",
        "ablation/11_noisy_demos_seed1",
        "ablation/11_noisy_demos_seed2",
    ],
    "sac_11": [
        "ablation/sac_11_noisy_demos",
        "ablation/sac_11_noisy_demos_seed1",
        "ablation/sac_11_noisy_demos_seed2",
    ],
    "attn_sac_06": [
        "ablation/attn_sac_seed0",
        "attn_sac_bcreg50_seed1",
        "attn_sac_bcreg50_seed2",
    ],
    "sac_06": ["sac_bcreg50_seed0", "ablation/sac_seed1", "ablation/sac_seed2"],
}
# The attention critic's effect: (attention configuration, plain-SAC configuration) in SEEDS.
COMPARISONS = {
    "final (relative observation, wide starts, noisy demonstrations)": ("attn_sac", "sac"),
    "step 11 (paper_bearing observation, noisy demonstrations)": ("attn_sac_11", "sac_11"),
    "step 06 (paper_bearing observation, clean demonstrations)": ("attn_sac_06", "sac_06"),
}
# Pairs that should hold the same network weights: each shipped checkpoint and the run it was
# copied from, and re-runs of one configuration and seed (training is deterministic for a seed on
# this CPU with one torch thread). Paths under baselines/ are files; the others are run folders.
SAME_WEIGHTS = [
    ("baselines/checkpoints/attn_sac.policy.pt", "ablation/13_relative_wide"),
    ("baselines/checkpoints/sac.policy.pt", "ablation/shipped_sac"),
    ("baselines/checkpoints/td3.policy.pt", "ablation/shipped_td3"),
    ("ablation/12_relative_obs", "ablation/12_relative_obs_rerun"),
    ("ablation/attn_sac_seed0", "attn_sac_bcreg50_seed0"),
]


def _summary(result: dict) -> dict:
    keys = ("episodes", "success_rate", "success_rate_ci95", "capture_time_s", "collision_rate")
    return {k: result[k] for k in keys}


def policy_sha256(path: Path) -> str:
    """Digest of a checkpoint's network weights (``policy.pth`` inside the SB3 zip).

    ``path`` is a .zip, a run folder (its best_model.zip) or a shipped ``NAME.policy.pt``, whose
    JSON records the digest of the zip it was converted from (scripts/ship_checkpoint.py)."""
    if path.name.endswith(WEIGHTS_SUFFIX):
        return read_metadata(path)["source"]["policy_pth_sha256"]
    model = path / "best_model.zip" if path.is_dir() else path
    return zip_policy_sha256(model)


def cached_policy_sha256(run_dir: Path) -> str | None:
    """The run's best_model digest, cached in results/ablation/runs/FOLDER/model.json."""
    cache = OUT / "runs" / run_dir.name
    if (run_dir / "best_model.zip").exists():
        write_json_atomic(cache / "model.json", {"policy_sha256": policy_sha256(run_dir)})
    path = cache / "model.json"
    return json.loads(path.read_text())["policy_sha256"] if path.exists() else None


def _digest(path: str, runs: Path) -> str | None:
    """A shipped file's weights digest, or a run folder's (cached) one."""
    return (
        policy_sha256(ROOT / path)
        if path.startswith("baselines/")
        else cached_policy_sha256(runs / path)
    )


def _same_weights(a: str | None, b: str | None) -> bool | None:
    return None if a is None or b is None else a == b


def evaluate_run(run_dir: Path) -> dict | None:
    """Cache the run's files under results/ablation/runs/FOLDER and evaluate its selected model.

    Without the run folder (another machine), the committed cache stands in for it.
    """
    name = run_dir.name
    cache = OUT / "runs" / name
    if (run_dir / "eval_history.json").exists():
        cache.mkdir(parents=True, exist_ok=True)
        for file in ("eval_history.json", "config.toml", "summary.json"):
            if (run_dir / file).exists():
                shutil.copyfile(run_dir / file, cache / file)
        states = sorted(run_dir.glob("checkpoints/step_*/state.json"))
        if states:  # demonstration outcomes and cloning losses, for the README's figures
            demos = json.loads(states[-1].read_text()).get("demonstrations")
            write_json_atomic(cache / "demonstrations.json", demos)
        cached_policy_sha256(run_dir)
    elif not (cache / "eval_history.json").exists():
        print(f"{name}: neither {run_dir} nor {cache} has an eval_history.json yet, skipped")
        return None
    finished = (cache / "summary.json").exists()
    record: dict = {
        "run": str(run_dir),
        "finished": finished,
        "curve": json.loads((cache / "eval_history.json").read_text()),
    }
    for file, key in (("demonstrations.json", "demonstrations"), ("model.json", "model")):
        if (cache / file).exists():
            record[key] = json.loads((cache / file).read_text())
    if finished:
        record["training"] = json.loads((cache / "summary.json").read_text())
        for split, scenarios in SPLITS.items():
            path = cache / f"{split}.json"
            if not path.exists():
                # the policy acts on its own observation (the config.toml beside it)
                task = TaskConfig(scenarios=scenarios)
                # The ablation's own run folder: its zips are trusted.
                result = evaluate(
                    run_dir / "best_model.zip",
                    task,
                    seeds=TEST_SEEDS,
                    policy_name=name,
                    trust=True,
                )
                write_json_atomic(path, _summary(result.to_json()))
            record[split] = json.loads(path.read_text())
    return record


def seed_statistics(values: list[float]) -> dict:
    """Mean and 95% t-interval over training seeds."""
    interval = stats.ttest_1samp(values, 0.0).confidence_interval(0.95)
    return {"values": values, "mean": float(np.mean(values)), "ci95": list(interval)}


def welch_difference(a: list[float], b: list[float]) -> dict:
    """Difference of means a - b with its 95% Welch interval."""
    test = stats.ttest_ind(a, b, equal_var=False)
    return {
        "difference": float(np.mean(a) - np.mean(b)),
        "ci95": list(test.confidence_interval(0.95)),
        "welch_dof": float(test.df),
    }


def _pct(x: float | None) -> str:
    return "–" if x is None else f"{100 * x:.0f} %"


def _clipped_percent(ci: list[float]) -> tuple[float, float]:
    """A success-rate interval in percent; t-intervals over 3 seeds can pass 0 or 100: clipped."""
    low, high = (100 * min(max(v, 0.0), 1.0) for v in ci)
    return low, high


def _ci(ci: list[float]) -> str:
    low, high = _clipped_percent(ci)
    return f"[{low:.0f}, {high:.0f}]"


def write_markdown(summary: dict) -> str:
    lines = [
        "# Ablation results",
        "",
        "Generated by `python benchmarks/ablation_report.py` from the runs of "
        "`bash benchmarks/ablation_runs.sh`. Selected model: best periodic evaluation (100 episodes "
        "on seeds ≥ 1,000,000). Test: seeds 0–99, random starts, MuJoCo. Held-out (pursuers "
        "all around the target at 0.6–1.2 m) and far (1.0–1.5 m): "
        "results/heldout_scenarios.json, results/heldout_far_scenarios.json.",
        "",
        "## The chain and the aids (training seed 0 unless named, 100k env steps each)",
        "",
        "| step | success during training (0, 20k, …, 100k steps) | selected: test (95% CI) "
        "| capture time | held-out | far | wall time |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, label in ((n, lab) for n, _, lab in CHAIN):
        run = summary["runs"].get(name)
        if run is None:
            lines.append(f"| {name}: {label} | not run | | | | | |")
            continue
        curve = " / ".join(f"{100 * e['success_rate']:.0f}" for e in run["curve"])
        if run["finished"]:
            test = run["test"]
            ct = test["capture_time_s"]
            lines.append(
                f"| {name}: {label} | {curve} | {_pct(test['success_rate'])} "
                f"{_ci(test['success_rate_ci95'])} | {'–' if ct is None else f'{ct:.2f} s'} "
                f"| {_pct(run['heldout']['success_rate'])} "
                f"| {_pct(run['heldout_far']['success_rate'])} "
                f"| {run['training']['wall_s'] / 60:.1f} min |"
            )
        else:
            lines.append(f"| {name}: {label} | {curve} (running) | | | | | |")
    lines += ["", "## Configurations over training seeds (test episodes)", ""]
    lines += [
        "| configuration | test, per seed | test mean (95% t-interval, clipped to 0–100) "
        "| held-out mean | far mean |",
        "|---|---|---|---|---|",
    ]
    for algo, block in summary["seeds"].items():
        if "test" not in block:
            lines.append(f"| {algo} | incomplete | | | |")
            continue
        t = block["test"]
        per_seed = ", ".join(_pct(v) for v in t["values"])
        lines.append(
            f"| {algo} | {per_seed} | {_pct(t['mean'])} {_ci(t['ci95'])} "
            f"| {_pct(block['heldout']['mean'])} | {_pct(block['heldout_far']['mean'])} |"
        )
    if summary.get("attention_effect"):
        lines += [
            "",
            "## The attention critic's effect (attention SAC minus plain SAC, mean over seeds)",
            "",
            "Points of success, with the 95% Welch interval.",
            "",
            "| aids | test | held-out | far |",
            "|---|---|---|---|",
        ]
    for label, effects in summary.get("attention_effect", {}).items():
        cells = " | ".join(
            f"{100 * e['difference']:+.1f} [{100 * e['ci95'][0]:+.1f}, {100 * e['ci95'][1]:+.1f}]"
            for e in (effects[split] for split in SPLITS)
        )
        lines.append(f"| {label} | {cells} |")
    if summary.get("same_weights"):
        lines += [
            "",
            "## Shipped checkpoints and re-runs: same network weights?",
            "",
            "sha256 of policy.pth; a run folder stands for its selected model, a shipped "
            "`.policy.pt` for the zip it was converted from (its `.policy.json` records the digest).",
            "",
        ]
    for check in summary.get("same_weights", []):
        same = check["same"]
        verdict = "no model yet" if same is None else "the same" if same else "DIFFERENT"
        lines.append(f"- `{check['a']}` and `{check['b']}`: {verdict}")
    return "\n".join(lines) + "\n"


def plot(summary: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(18, 6.5), width_ratios=[1, 1, 0.9])
    # Seed 0 of each configuration; the other seeds are in the right-hand panel.
    curves = [(n, lab) for n, _, lab in CHAIN if "seed" not in n and n in summary["runs"]]
    colours = plt.colormaps["tab20"].resampled(len(curves))
    for i, (name, label) in enumerate(curves):
        run = summary["runs"][name]
        steps = [e["step"] / 1000 for e in run["curve"]]
        minutes = [e["wall_s"] / 60 for e in run["curve"]]
        success = [100 * e["success_rate"] for e in run["curve"]]
        short = name.split("_")[0]
        if short in ("sac", "td3"):
            short = "_".join(name.split("_")[:2])
        style = "-o" if short in MAIN_LINE else ":^" if "_" in short else "--s"
        kwargs = {"color": colours(i), "ms": 4}
        axes[0].plot(steps, success, style, label=f"{short} {label}", **kwargs)
        axes[1].plot(minutes, success, style, **kwargs)
    axes[0].set(xlabel="env steps (thousands)", ylabel="success, 100 eval episodes (%)")
    axes[1].set(xlabel="wall time (min, 2 runs sharing 2 cores)")
    if axes[0].lines:  # below the plots: the curves fill the axes
        fig.legend(fontsize=8, loc="lower center", ncol=4, frameon=False)
    for ax in axes[:2]:
        ax.set_ylim(-3, 103)
        ax.grid(alpha=0.3)
    ax = axes[2]
    for i, block in enumerate(summary["seeds"].values()):
        if "test" not in block:
            continue
        t = block["test"]
        ax.scatter([i] * len(t["values"]), [100 * v for v in t["values"]], color="0.5", zorder=3)
        low, high = _clipped_percent(t["ci95"])
        ax.errorbar(
            [i + 0.15],
            [100 * t["mean"]],
            yerr=[[100 * t["mean"] - low], [high - 100 * t["mean"]]],
            fmt="o",
            capsize=5,
        )
    ax.set_xticks(range(len(summary["seeds"])), list(summary["seeds"]), rotation=30)
    ax.set(ylabel="test success (%)", title="seeds: values, mean ± 95% t-interval")
    ax.set_xlim(-0.5, len(summary["seeds"]) - 0.5)
    ax.grid(alpha=0.3)
    fig.tight_layout(rect=(0, 0.16, 1, 1))
    fig.savefig(path, dpi=110)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=Path, default=Path.home() / "siege-runs")
    args = parser.parse_args()
    runs: dict[str, dict] = {}
    folders = {f for _, f, _ in CHAIN} | {f for fs in SEEDS.values() for f in fs}
    records = {f: evaluate_run(args.runs / f) for f in sorted(folders)}
    for name, folder, _ in CHAIN:
        if records[folder] is not None:
            runs[name] = records[folder]
    seeds: dict[str, dict] = {}
    for algo, folders_of_algo in SEEDS.items():
        seed_records = [records[f] for f in folders_of_algo]
        block: dict = {"runs": folders_of_algo}
        if all(r is not None and r["finished"] for r in seed_records):
            for split in SPLITS:
                block[split] = seed_statistics([r[split]["success_rate"] for r in seed_records])
            block["capture_time_s"] = [r["test"]["capture_time_s"] for r in seed_records]
        seeds[algo] = block
    summary: dict = {
        "episode_seeds": "0-99",
        "splits": {
            k: str(Path(v).relative_to(ROOT)) if k != "test" else v for k, v in SPLITS.items()
        },
    }
    summary.update(runs=runs, seeds=seeds)
    summary["same_weights"] = [
        {"a": a, "b": b, "same": _same_weights(_digest(a, args.runs), _digest(b, args.runs))}
        for a, b in SAME_WEIGHTS
    ]
    summary["attention_effect"] = {
        label: {
            split: welch_difference(seeds[a][split]["values"], seeds[b][split]["values"])
            for split in SPLITS
        }
        for label, (a, b) in COMPARISONS.items()
        if "test" in seeds[a] and "test" in seeds[b]
    }
    write_json_atomic(OUT / "summary.json", summary)
    text = write_markdown(summary)
    (OUT / "results.md").write_text(text)
    plot(summary, OUT / "ablation.png")
    print(text)


if __name__ == "__main__":
    main()
