"""One sweep trial: train (resuming its own run folder), then evaluate the best model on the sweep's
episode sets. Plain Python, no Ray: the Tune trainable (:mod:`siege_mj.sweep.tune`) calls it.

A trial's run folder ``RUNS/<trial_id>/`` is a ``siege-mj train`` run folder plus

- ``trial_starts.jsonl``: one line each time the trial function starts (pid, time, what it found),
  so retries and resumes are visible and a test can count them;
- ``result.json``: the trial, its training summary and, per episode set, the Eval JSON's summary
  and per-episode records. Written last and atomically: a trial with one is finished, and starting
  it again only reads it back;
- ``.trial.lock``: held (``flock``) while the trial runs. A trial process can outlive a driver
  killed with SIGKILL by a few seconds; the resumed trial waits for it instead of training the same
  folder at the same time.
"""

from __future__ import annotations

import contextlib
import dataclasses
import fcntl
import json
import os
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from siege_mj.files import make_folder, write_json_atomic
from siege_mj.sweep.spec import METRIC_NAMES, EvalSpec, Trial, eval_task

RESULT_FILE = "result.json"
STARTS_FILE = "trial_starts.jsonl"
RESULT_FORMAT = 1


def flat_metrics(sets: dict[str, Any]) -> dict[str, float | None]:
    """``{"test/success_rate": 0.97, ...}``: what Tune reports and searches on."""
    return {
        f"{name}/{m}": block["summary"].get(m) for name, block in sets.items() for m in METRIC_NAMES
    }


def _log_start(run_dir: Path, found: str) -> None:
    line = {
        "pid": os.getpid(),
        "utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "found": found,
    }
    with (run_dir / STARTS_FILE).open("a") as handle:
        handle.write(json.dumps(line) + "\n")


def read_result(run_dir: Path, trial: Trial) -> dict[str, Any] | None:
    """The finished trial's result, if its folder holds one for this very trial."""
    path = run_dir / RESULT_FILE
    if not path.exists():
        return None
    result = json.loads(path.read_text())
    if result.get("trial") != dataclasses.asdict(trial):
        raise RuntimeError(
            f"{path} belongs to another configuration of trial {trial.trial_id}: "
            "use a new --out for a changed sweep file"
        )
    return result


@contextlib.contextmanager
def _exclusive(run_dir: Path, log: Callable[[str], None]) -> Iterator[None]:
    with (run_dir / ".trial.lock").open("a") as handle:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            log(f"{run_dir}: another process runs this trial; waiting for it to end")
            fcntl.flock(handle, fcntl.LOCK_EX)
        yield  # the lock goes with the file's closing, or with the process


def run_trial(
    trial: Trial,
    evaluation: EvalSpec,
    runs_dir: str | Path,
    cpus: float = 1.0,
    log: Callable[[str], None] = print,
) -> dict[str, Any]:
    """Train and evaluate ``trial`` in ``runs_dir/<trial_id>`` (resumed from its newest checkpoint
    when one exists); returns the result (also written to ``result.json``)."""
    run_dir = make_folder(Path(runs_dir) / trial.trial_id)
    with _exclusive(run_dir, log):
        return _run_trial(trial, evaluation, run_dir, cpus, log)


def _run_trial(
    trial: Trial, evaluation: EvalSpec, run_dir: Path, cpus: float, log: Callable[[str], None]
) -> dict[str, Any]:
    from siege_mj.evaluation.runner import evaluate
    from siege_mj.training.registry import training_run

    result = read_result(run_dir, trial)
    if result is not None:
        _log_start(run_dir, "result")
        return result
    train, task = trial.configs()
    threads = max(1, int(cpus))  # the trial's CPU share: its torch and MuJoCo threads
    train = dataclasses.replace(train, torch_threads=threads)
    summary_path = run_dir / "summary.json"
    finished = (
        summary_path.exists()
        and json.loads(summary_path.read_text())["num_timesteps"] >= train.total_steps
    )
    started = (run_dir / "config.toml").exists()
    _log_start(run_dir, "trained" if finished else "checkpoint" if started else "nothing")
    if not finished:
        training_run(train, task, run_dir, seed=trial.seed, progress=False, log=log).run(
            resume=started
        )
    training = json.loads(summary_path.read_text())
    # an SB3 policy file, or a shared actor file (team_ppo)
    suffix = ".agent.pt" if (run_dir / "final.agent.pt").exists() else ".policy.pt"
    model = "best" if (run_dir / f"best{suffix}").exists() else "final"
    policy = run_dir / f"{model}{suffix}"
    seeds = range(evaluation.first_seed, evaluation.first_seed + evaluation.episodes)
    sets: dict[str, Any] = {}
    for name, scenarios in evaluation.sets:
        t0 = time.perf_counter()
        evaluated = evaluate(
            str(policy),
            eval_task(task, scenarios),
            evaluation.backend,
            seeds,
            progress=False,
            policy_name=f"{trial.trial_id}/{model}",
            nthread=threads,
        )
        sets[name] = {
            "scenarios": scenarios,
            "summary": evaluated.summary,
            "per_episode": evaluated.per_episode,
            "wall_s": time.perf_counter() - t0,
        }
        log(f"{trial.trial_id}: {name} success {evaluated.summary['success_rate']:.0%}")
    result = {
        "format": RESULT_FORMAT,
        "trial": dataclasses.asdict(trial),
        "model": model,
        "training": training,
        "eval": {
            "episodes": evaluation.episodes,
            "first_seed": evaluation.first_seed,
            "backend": evaluation.backend,
        },
        "sets": sets,
        "metrics": flat_metrics(sets),
    }
    write_json_atomic(run_dir / RESULT_FILE, result)
    return result
