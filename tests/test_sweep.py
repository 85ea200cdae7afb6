"""siege-mj sweep: sweep files are checked before Ray starts; baselines/sweeps/tiny.toml runs on a
local Ray; a sweep killed with SIGKILL finishes with --resume, no finished trial trained twice, and
aggregates (bench --runs) to exactly what the uninterrupted sweep gives."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from siege_mj.cli import main
from siege_mj.config import ConfigError, TaskConfig
from siege_mj.sweep.spec import load_sweep
from siege_mj.sweep.tune import SweepError
from siege_mj.task.scenarios import random_scenario, save_scenarios

ray = pytest.importorskip("ray", reason="the [sweep] extra is not installed")
pytest.importorskip("rliable")

ROOT = Path(__file__).resolve().parents[1]
TINY = ROOT / "baselines" / "sweeps" / "tiny.toml"
TABLE2 = ROOT / "baselines" / "sweeps" / "table2.toml"
CLI = [sys.executable, "-m", "siege_mj.cli"]


def sweep_file(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "s.toml"
    path.write_text(text.replace("BASELINES", str(ROOT / "baselines")))
    return path


ROW = '[[row]]\nname = "sac"\nalgo = "sac"\nconfig = "BASELINES/sac.toml"\n'


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("[sweep]\nseedz = [0]\n" + ROW, "unknown key 'seedz'"),
        ("[sweep]\nseeds = [0, 0]\n" + ROW, "lists a seed twice"),
        ("[sweep]\n", "add at least one [[row]]"),
        (ROW.replace('algo = "sac"', 'algo = "ppo9"'), "unknown algorithm 'ppo9'"),
        (ROW.replace("sac.toml", "nope.toml"), "nope.toml not found"),
        (ROW + "train = { learning_rat = 0.1 }\n", "train.learning_rat: sac does not take it"),
        (ROW + "train = { tau = 2.0 }\n", "tau must be in"),
        (ROW + ROW, "two [[row]] tables are named 'sac'"),
        (ROW + '[grid]\n"train.gamma" = []\n', "non-empty list"),
        (ROW + '[grid]\n"gamma" = [0.9]\n', "must start with 'train.' or 'task.'"),
        (ROW + '[grid]\n"task.n_pursuers" = [3, 99]\n', "n_pursuers"),
        (ROW + '[eval]\nsets = { test = "missing.json" }\n', "missing.json not found"),
        # What trains is what is recorded: the row's algorithm, which nothing may change.
        (ROW + '[grid]\n"train.algo" = ["td3"]\n', "'train.algo' cannot be a grid or search"),
        (ROW + 'train = { algo = "td3" }\n', "train.algo = 'td3' differs from the row's algo"),
        (ROW.replace("sac.toml", "td3.toml"), "is for algo 'td3', the row trains 'sac'"),
        # Checked when the sweep starts, not inside Ray: the team's starts, an eval set's team.
        (ROW + '[grid]\n"task.n_pursuers" = [10]\n', "n_pursuers = 10 does not fit the built-in"),
        (ROW + '[eval]\nsets = { test = "four.json" }\n', "[eval].sets.test on trial sac_seed0"),
        (ROW + 'task = { scenarios = "four.json" }\n', "expected 3 pursuers, got 4"),
        ('[sweep]\nmetric = "test/reward"\n' + ROW, "expected one of test/success_rate"),
        (
            ROW + '[search]\nspace = { "train.learning_rate" = { log_uniform = [0.0, 1e-3] } }\n',
            "low end must be > 0",
        ),
        (
            ROW + '[search]\nspace = { "train.learning_rate" = { normal = [1, 2] } }\n',
            "expected one of {uniform",
        ),
        (
            ROW
            + '[grid]\n"train.gamma" = [0.9]\n[search]\nspace = { "train.tau" = { uniform = [0.001, 0.01] } }\n',
            "use [grid] or [search], not both",
        ),
    ],
)
def test_bad_sweep_files_name_the_key(tmp_path: Path, text: str, message: str) -> None:
    # Starts for 4 pursuers, beside the sweep file (a relative path is relative to the file that
    # names it)
    four = TaskConfig(n_pursuers=4)
    save_scenarios(tmp_path / "four.json", [random_scenario(four, np.random.default_rng(0))])
    with pytest.raises(ConfigError, match=re_escape(message)):
        load_sweep(sweep_file(tmp_path, text))


def re_escape(text: str) -> str:
    import re

    return re.escape(text)


def test_the_committed_sweeps_expand_seed_by_seed() -> None:
    spec = load_sweep(TABLE2)
    ids = [t.trial_id for t in spec.trials()]
    assert len(ids) == 20 and len(set(ids)) == 20
    assert ids[:4] == ["attn_sac_seed0", "sac_seed0", "td3_seed0", "paper_as_printed_seed0"]
    paper = next(t for t in spec.trials() if t.row == "paper_as_printed")
    train, task = paper.configs()
    # Table 1 as printed, with the paper's reward and observation
    assert (train.ent_coef, train.tau, train.buffer_size) == (0.1, 5e-4, 10_000_000)
    assert (task.reward.kind, task.observation, train.demo_transitions) == ("paper", "paper", 0)
    assert [name for name, _ in spec.eval.sets] == ["test", "heldout", "heldout_far"]
    assert all(Path(s).is_file() for name, s in spec.eval.sets if name != "test")


def test_grid_points_name_their_trials(tmp_path: Path) -> None:
    spec = load_sweep(sweep_file(tmp_path, ROW + '[grid]\n"task.n_pursuers" = [3, 4]\n'))
    assert [t.trial_id for t in spec.trials()] == ["sac_n_pursuers3_seed0", "sac_n_pursuers4_seed0"]
    assert spec.trials()[1].configs()[1].n_pursuers == 4


def test_grid_values_that_print_alike_name_their_trials_apart(tmp_path: Path) -> None:
    grid = '[grid]\n"train.learning_rate" = [0.001, 0.00100001]\n"train.gamma" = [0.9995]\n'
    trials = load_sweep(sweep_file(tmp_path, ROW + grid)).trials()
    assert [t.trial_id for t in trials] == [
        "sac_learning_rate0.001_gamma0.9995_seed0",  # the ids %g always gave ...
        "sac_learning_rate0.00100001_gamma0.9995_seed0",  # ... unless it rounds (to 0.001)
    ]
    assert [t.configs()[0].learning_rate for t in trials] == [0.001, 0.00100001]


def test_a_config_files_scenarios_are_relative_to_its_own_folder(tmp_path: Path) -> None:
    """sweep/spec.py: a row's config file names its starts relative to itself; the sweep file's
    folder is not searched for them."""
    folder = tmp_path / "configs"
    folder.mkdir()
    text = (ROOT / "baselines" / "sac.toml").read_text()
    assert 'scenarios = "wide"' in text
    (folder / "sac.toml").write_text(text.replace('scenarios = "wide"', 'scenarios = "four.json"'))
    row = ROW.replace("BASELINES/sac.toml", "configs/sac.toml")
    four = [random_scenario(TaskConfig(n_pursuers=4), np.random.default_rng(0))]
    save_scenarios(tmp_path / "four.json", four)  # beside the sweep file only: not the config's
    with pytest.raises(ConfigError, match=re_escape(f"{folder / 'four.json'}")):
        load_sweep(sweep_file(tmp_path, row))
    save_scenarios(folder / "four.json", four)  # beside the config: found, and checked
    with pytest.raises(ConfigError, match="expected 3 pursuers, got 4"):
        load_sweep(sweep_file(tmp_path, row))
    three = [random_scenario(TaskConfig(), np.random.default_rng(0))]
    save_scenarios(folder / "four.json", three)
    (trial,) = load_sweep(sweep_file(tmp_path, row)).trials()
    assert trial.task["scenarios"] == str(folder / "four.json")


def test_a_search_checks_every_team_size_of_a_small_integer_range() -> None:
    from siege_mj.sweep.spec import _values_to_check

    assert _values_to_check("int", (3, 5)) == (3, 4, 5)
    assert _values_to_check("int", (32, 512)) == (32, 512)
    assert _values_to_check("uniform", (0.1, 0.2)) == (0.1, 0.2)
    assert _values_to_check("choice", ("a", "b", "c")) == ("a", "b", "c")


def run_cli(*args: str, **kwargs) -> subprocess.CompletedProcess:
    env = {**os.environ, "RAY_DEDUP_LOGS": "0"}
    return subprocess.run(
        [*CLI, *args], capture_output=True, text=True, env=env, timeout=600, **kwargs
    )


def starts(run_dir: Path) -> list[str]:
    lines = (run_dir / "trial_starts.jsonl").read_text().splitlines()
    return [json.loads(line)["found"] for line in lines]


def comparable(report: Path) -> dict:
    """The aggregate without what names the folder or the time."""
    payload = json.loads((report / "results.json").read_text())
    for key in ("sweep_dir", "created_utc", "command"):
        payload.pop(key)
    for group in payload["groups"].values():
        for run in group["runs"]:
            run.pop("train_wall_s")
    return payload


@pytest.mark.waits
@pytest.mark.slow
def test_tiny_sweep_resumes_after_sigkill_to_the_same_aggregate(tmp_path: Path) -> None:
    whole, killed = tmp_path / "whole", tmp_path / "killed"
    done = run_cli("sweep", str(TINY), "--out", str(whole))
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    results = json.loads((whole / "sweep_results.json").read_text())
    assert sorted(t["trial_id"] for t in results["trials"]) == [
        "sac_seed0",
        "sac_seed1",
        "td3_seed0",
        "td3_seed1",
    ]
    assert all(t["status"] == "done" for t in results["trials"])
    assert all(starts(whole / "runs" / t["trial_id"]) == ["nothing"] for t in results["trials"])
    planned = json.loads((whole / "planned_trials.json").read_text())["trials"]
    assert sorted(planned) == sorted(t["trial_id"] for t in results["trials"])

    # Kill the driver once a trial has finished and another is between two checkpoints.
    driver = subprocess.Popen(
        [*CLI, "sweep", str(TINY), "--out", str(killed)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    runs = killed / "runs"
    deadline = time.monotonic() + 300
    finished: set[str] = set()
    while time.monotonic() < deadline:
        finished = {p.parent.name for p in runs.glob("*/result.json")}
        midway = [
            p.parents[1].name
            for p in runs.glob("*/checkpoints/step_*")
            if not (p.parents[1] / "result.json").exists()
        ]
        if finished and midway:
            break
        time.sleep(0.1)
    assert finished and midway, "the sweep never reached a trial midway after a finished one"
    os.kill(driver.pid, signal.SIGKILL)
    driver.wait()
    assert len(finished) < 4
    before = {name: starts(runs / name) for name in finished}

    resumed = run_cli("sweep", str(TINY), "--out", str(killed), "--resume")
    assert resumed.returncode == 0, resumed.stdout[-3000:] + resumed.stderr[-3000:]
    for name in finished:  # a finished trial is at most read back, never trained again
        assert set(starts(runs / name)[len(before[name]) :]) <= {"result"}
    for run_dir in runs.iterdir():
        assert starts(run_dir).count("nothing") == 1, run_dir.name
    # The trial stopped midway continued from its checkpoint, or (its process outlived the driver
    # by the seconds it needed) found its training or its result done.
    assert set(starts(runs / midway[0])[1:]) & {"checkpoint", "trained", "result"}

    for folder in (whole, killed):  # the CLI's own entry point, in this process
        assert main(["bench", "--runs", str(folder), "--reps", "500"]) == 0
    assert comparable(whole / "report") == comparable(killed / "report")
    aggregate = comparable(whole / "report")
    assert aggregate["unfinished"] == []
    assert set(aggregate["groups"]) == {"sac", "td3"}
    assert len(aggregate["groups"]["sac"]["runs"]) == 2
    assert "sac vs td3" in aggregate["pairs"]["all"]
    assert (whole / "report" / "profiles.png").stat().st_size > 1000


def test_resume_needs_a_sweep_and_a_fresh_start_an_empty_folder(tmp_path: Path, capsys) -> None:
    assert main(["sweep", str(TINY), "--out", str(tmp_path / "none"), "--resume"]) == 2
    assert "holds no sweep to resume" in capsys.readouterr().err
    begun = tmp_path / "used" / "runs" / "sac_seed0"
    begun.mkdir(parents=True)
    (begun / "config.toml").write_text("")
    assert main(["sweep", str(TINY), "--out", str(tmp_path / "used")]) == 2
    assert "already holds a sweep" in capsys.readouterr().err


def test_a_sweep_stopped_before_tune_saved_its_state_can_resume_or_restart(tmp_path: Path) -> None:
    """Ctrl-C between the sweep's set-up and Tune's first save: a fresh start takes the folder
    where no trial began, and --resume starts Tune again over the run folders where some did."""
    from siege_mj.sweep.tune import _prepare_out

    spec, out, said = load_sweep(TINY), tmp_path / "out", []
    _prepare_out(spec, out, resume=False)  # the set-up files of a start that went no further
    (out / "tune" / spec.name).mkdir(parents=True)  # Tune's folder, no state in it
    assert _prepare_out(spec, out, resume=False, log=said.append)[1] is False
    (out / "runs" / "sac_seed0").mkdir(parents=True)
    (out / "runs" / "sac_seed0" / "config.toml").write_text("")  # a trial began
    with pytest.raises(SweepError, match="pass --resume"):
        _prepare_out(spec, out, resume=False)
    experiment, restore = _prepare_out(spec, out, resume=True, log=said.append)
    assert not restore and not experiment.exists() and "starting Tune again" in said[-1]
    assert (out / "runs" / "sac_seed0" / "config.toml").exists()  # the trial's run is kept


@pytest.mark.waits
@pytest.mark.slow
def test_an_optuna_search_trains_each_sample_and_names_the_best(tmp_path: Path) -> None:
    tiny = load_sweep(TINY).rows[0]
    text = (
        '[sweep]\nname = "search"\nseeds = [0]\n[eval]\nepisodes = 3\nbackend = "kinematic"\n'
        + f'[[row]]\nname = "sac"\nalgo = "sac"\nconfig = "{tiny.config}"\n'
        + "train = { "
        + ", ".join(f"{k} = {json.dumps(v)}" for k, v in tiny.train.items())
        + " }\n"
        + '[search]\nnum_samples = 2\nspace = { "train.learning_rate" = '
        + "{ log_uniform = [1e-4, 1e-3] } }\n"
    )
    out = tmp_path / "out"
    done = run_cli("sweep", str(sweep_file(tmp_path, text)), "--out", str(out))
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    results = json.loads((out / "sweep_results.json").read_text())
    assert [t["status"] for t in results["trials"]] == ["done", "done"]
    rates = [
        json.loads(p.read_text())["trial"]["train"]["learning_rate"]
        for p in out.glob("runs/*/result.json")
    ]
    assert len(set(rates)) == 2 and all(1e-4 <= r <= 1e-3 for r in rates)
    assert results["best"]["params"]["train.learning_rate"] in rates


@pytest.mark.waits
@pytest.mark.slow
def test_a_crashing_trial_is_retried_then_reported(tmp_path: Path) -> None:
    """The sweep's evaluation file, valid when the sweep starts, is broken before the trial
    evaluates: the trial fails at its evaluation, is retried from its trained run and fails again;
    the sweep exits 2 and sweep_results.json keeps the trial's own error."""
    starts_file = tmp_path / "starts.json"
    save_scenarios(starts_file, [random_scenario(TaskConfig(), np.random.default_rng(0))])
    text = (
        '[sweep]\nname = "crash"\nmax_failures = 1\n[eval]\nepisodes = 2\nbackend = "kinematic"\n'
        + f'sets = {{ test = "{starts_file}" }}\n'
        + ROW
        + 'train = { total_steps = 200, backend = "kinematic", demo_transitions = 0, '
        + "bc_pretrain_steps = 0, critic_warmup_steps = 0, bc_weight = 0.0 }\n"
    )
    out = tmp_path / "out"
    env = {**os.environ, "RAY_DEDUP_LOGS": "0"}
    driver = subprocess.Popen(
        [*CLI, "sweep", str(sweep_file(tmp_path, text)), "--out", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
    )  # fmt: skip
    deadline = time.monotonic() + 120
    while not (out / "planned_trials.json").exists() and time.monotonic() < deadline:
        time.sleep(0.05)  # written once the sweep's checks passed, before Ray starts
    starts_file.write_text("{not json")
    _, stderr = driver.communicate(timeout=600)
    assert driver.returncode == 2, stderr[-3000:]
    assert "1 of 1 trials did not finish (after 1 retries each)" in stderr
    results = json.loads((out / "sweep_results.json").read_text())
    (trial,) = results["trials"]
    assert trial["status"] == "error"
    assert trial["error"].startswith("ScenarioError: ") and "invalid JSON" in trial["error"]
    # and where: the last lines of the worker's traceback, its frames in the trial's evaluation
    assert "in _run_trial" in trial["traceback"] and "in load_scenarios" in trial["traceback"]
    assert starts(out / "runs" / "sac_seed0") == ["nothing", "trained"]  # the retry


def session_processes(sid: int) -> list[str]:
    """The processes of session ``sid`` (pid and command line), from /proc."""
    found = []
    for entry in Path("/proc").iterdir():
        try:
            stat = (entry / "stat").read_text()
            command = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode()
        except (OSError, ValueError):
            continue  # not a process, or one that ended while we looked
        fields = stat[stat.rindex(")") + 2 :].split()  # state, ppid, pgrp, session, ...
        if int(fields[3]) == sid and fields[0] != "Z":
            found.append(f"{entry.name} {command[:120]}")
    return found


# One sac trial long enough to be stopped midway (checkpoints every 200 steps).
ONE_TRIAL = TINY.read_text().replace("seeds = [0, 1]", "seeds = [0]").split("[[row]]")
ONE_TRIAL = ("[[row]]".join(ONE_TRIAL[:2])).replace("total_steps = 300", "total_steps = 4000")
ONE_TRIAL = ONE_TRIAL.replace("checkpoint_every_steps = 100", "checkpoint_every_steps = 200")
ONE_TRIAL = ONE_TRIAL.replace("eval_every_steps = 150", "eval_every_steps = 2000")


@pytest.mark.waits
@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc").is_dir(), reason="reads /proc")
@pytest.mark.parametrize("moment", ["while Ray starts", "midway through a trial"])
def test_ctrl_c_leaves_no_ray_process_and_a_folder_that_goes_on(tmp_path: Path, moment: str):
    """Ctrl-C (SIGINT to the driver's whole process group, as a terminal sends it) early in a
    sweep: the driver ends with no process of its session left, sweep_results.json (where Tune
    ran) calls the trial unfinished, and the folder goes on: resumed with --resume, or started
    afresh where no trial began."""
    path = tmp_path / "one.toml"
    steps = 300 if moment == "while Ray starts" else 4000  # a stop midway needs a longer trial
    text = ONE_TRIAL.replace("total_steps = 4000", f"total_steps = {steps}")
    path.write_text(text.replace('config = "../', f'config = "{ROOT / "baselines"}/'))
    out = tmp_path / "out"
    env = {**os.environ, "RAY_DEDUP_LOGS": "0"}
    driver = subprocess.Popen(
        [*CLI, "sweep", str(path), "--out", str(out)],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=env,
        start_new_session=True,
    )  # fmt: skip
    run_dir = out / "runs" / "sac_seed0"
    ready = (
        (lambda: (out / "planned_trials.json").exists())  # checks passed, Ray not yet up
        if moment == "while Ray starts"
        else (lambda: any(run_dir.glob("checkpoints/step_*")))
    )
    deadline = time.monotonic() + 240
    while not ready() and driver.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    assert ready(), f"the sweep never got {moment}"
    os.killpg(driver.pid, signal.SIGINT)
    try:
        _, stderr = driver.communicate(timeout=120)
    finally:
        if driver.poll() is None:
            os.killpg(driver.pid, signal.SIGKILL)
    assert session_processes(driver.pid) == []  # nothing of Ray outlives the driver
    assert not (run_dir / "result.json").exists()
    if moment == "while Ray starts":
        assert driver.returncode == 130 and "interrupted" in stderr, stderr[-3000:]
        again = run_cli("sweep", str(path), "--out", str(out))  # no trial began: a fresh start
    else:
        assert driver.returncode == 2, stderr[-3000:]
        assert "the sweep stopped before 1 of 1 trials finished (sac_seed0)" in stderr
        assert "--resume" in stderr
        (trial,) = json.loads((out / "sweep_results.json").read_text())["trials"]
        assert trial["status"] == "unfinished"  # not "done": Tune reports no error for a stop
        assert run_cli("sweep", str(path), "--out", str(out)).returncode == 2  # "pass --resume"
        again = run_cli("sweep", str(path), "--out", str(out), "--resume")
    assert again.returncode == 0, again.stdout[-3000:] + again.stderr[-3000:]
    (trial,) = json.loads((out / "sweep_results.json").read_text())["trials"]
    assert trial["status"] == "done"
    assert json.loads((run_dir / "result.json").read_text())["training"]["num_timesteps"] == steps
    expected = ["nothing"] if moment == "while Ray starts" else ["nothing", "checkpoint"]
    assert starts(run_dir) == expected  # the stopped trial continued from its checkpoint
    assert session_processes(driver.pid) == []

    # The runs' result.json files alone (as a report commits them) aggregate to the same table.
    from siege_mj.reporting.runs import aggregate_runs

    copied = tmp_path / "copied" / "runs" / "sac_seed0"
    copied.mkdir(parents=True)
    shutil.copy(run_dir / "result.json", copied / "result.json")
    whole = aggregate_runs(out, log=lambda text: None, reps=100)
    alone = aggregate_runs(tmp_path / "copied", log=lambda text: None, reps=100)
    assert alone["groups"] == whole["groups"] and alone["unfinished"] == whole["unfinished"] == []


def test_a_ctrl_c_while_ray_starts_is_raised_when_it_has_started() -> None:
    """The flag a first Ctrl-C sets inside the block is raised after it (a KeyboardInterrupt
    raised in an after-fork hook of ray.init was dropped); a second one is raised at once."""
    from siege_mj.sweep.tune import _ctrl_c_deferred

    said: list[str] = []
    finished = False
    before = signal.getsignal(signal.SIGINT)  # not always Python's default under pytest-xdist
    with pytest.raises(KeyboardInterrupt), _ctrl_c_deferred(said.append):
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(0.05)  # the handler runs here: it must not raise
        finished = True
    assert finished and said == ["Ctrl-C while Ray started: stopping it"]
    assert signal.getsignal(signal.SIGINT) is before  # restored
    with pytest.raises(KeyboardInterrupt), _ctrl_c_deferred(said.append):
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(0.05)
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(0.05)
        pytest.fail("the second Ctrl-C did not stop the block")


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="reads /proc")
def test_the_processes_a_sweep_started_are_ended_after_ray_shutdown() -> None:
    from siege_mj.sweep.tune import _descendants, _end_processes

    older = subprocess.Popen(["sleep", "30"])  # the caller's own: not the sweep's to end
    try:
        before = set(_descendants(os.getpid()))
        assert older.pid in before
        # a child that ignores SIGTERM and SIGINT, like a Ray process started with SIGINT blocked
        ours = subprocess.Popen(["sh", "-c", "trap '' TERM INT; sleep 30"])
        started = {p: s for p, s in _descendants(os.getpid()).items() if p not in before}
        assert ours.pid in started and older.pid not in started
        t0 = time.monotonic()
        assert ours.pid in _end_processes(started, grace_s=0.3)
        assert ours.wait(timeout=10) == -signal.SIGKILL and time.monotonic() - t0 < 5
        assert older.poll() is None  # left alone
        assert _end_processes(started, grace_s=0.3) == []  # ended (not a reused pid) stays ended
    finally:
        older.kill()
        older.wait()


def fake_result(folder: Path, row: str, seed: int, success: dict[str, float]) -> None:
    run = folder / "runs" / f"{row}_seed{seed}"
    run.mkdir(parents=True)
    sets = {
        name: {
            "scenarios": "random",
            "summary": {"episodes": 100, "success_rate": rate, "collision_rate": 1 - rate,
                        "capture_time_s": 8.0},
            "per_episode": [],
        }
        for name, rate in success.items()
    }  # fmt: skip
    result = {
        "trial": {"trial_id": run.name, "row": row, "algo": "sac", "seed": seed, "overrides": {}},
        "model": "best",
        "training": {"num_timesteps": 100, "wall_s": 1.0},
        "eval": {"episodes": 100},
        "sets": sets,
    }
    (run / "result.json").write_text(json.dumps(result))


@pytest.mark.slow
def test_the_aggregate_is_rliables_and_marks_a_single_run(tmp_path: Path) -> None:
    from siege_mj.reporting.runs import ONE_RUN, aggregate_runs, format_console

    a = [0.90, 0.95, 0.97, 0.99]
    for seed, rate in enumerate(a):
        fake_result(tmp_path, "a", seed, {"test": rate, "heldout": rate - 0.3})
    fake_result(tmp_path, "b", 0, {"test": 0.5, "heldout": 0.2})
    # 500 resamples (the report's 5,000 take 20 s a call here): the same seeded statistics
    payload = aggregate_runs(tmp_path, log=lambda text: None, reps=500)
    again = aggregate_runs(tmp_path, log=lambda text: None, reps=500)  # the bootstraps are seeded
    assert again["pairs"] == payload["pairs"] and again["groups"] == payload["groups"]
    a_all = payload["groups"]["a"]["success_rate"]["all"]
    assert a_all["runs"] == 4
    assert a_all["mean"] == pytest.approx(sum(a) / 4 - 0.15)
    low, high = payload["groups"]["a"]["success_rate"]["test"]["mean_ci95"]
    assert min(a) <= low < sum(a) / 4 < high <= max(a)
    pair = payload["pairs"]["all"]["a vs b"]
    assert pair["probability_of_improvement"] == 1.0
    assert pair["mean_difference"] == pytest.approx(sum(a) / 4 - 0.15 - 0.35)
    text = format_console(payload)
    assert f"50.0% {ONE_RUN}" in text  # b's single run has no interval
    assert ONE_RUN not in text.splitlines()[2]  # a's row (4 runs) has intervals


def test_more_cpus_per_trial_than_the_machine_has_is_refused_before_ray(tmp_path, capsys):
    text = TINY.read_text().replace("cpus_per_trial = 1", "cpus_per_trial = 1024")
    path = tmp_path / "tiny.toml"
    path.write_text(text.replace('config = "../', f'config = "{ROOT / "baselines"}/'))
    assert main(["sweep", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "cpus_per_trial = 1024" in err and "no trial could ever start" in err
    assert not (tmp_path / "o").exists()


def test_an_address_where_nothing_listens_fails_at_once(tmp_path: Path, capsys) -> None:
    out = ["--out", str(tmp_path / "o")]
    assert main(["sweep", str(TINY), "--address", "127.0.0.1:1", *out]) == 2
    assert "nothing answers there" in capsys.readouterr().err
    assert main(["sweep", str(TINY), "--address", "nonsense", *out]) == 2
    assert "expected HOST:PORT" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()  # nothing written before the check
