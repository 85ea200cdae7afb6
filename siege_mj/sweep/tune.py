"""``siege-mj sweep`` on Ray Tune: each trial trains and evaluates (:func:`run_trial`) as a Tune
function trainable with its CPU share as resources.

The output folder::

    OUT/sweep.toml          the sweep file as run (a resume must run the same text)
    OUT/planned_trials.json the trials it is to run (``bench --runs`` names those without a result)
    OUT/tune/NAME/          Tune's experiment state: what ``--resume`` restores
    OUT/runs/TRIAL_ID/      each trial's run folder and result.json (siege_mj/sweep/trial.py)
    OUT/sweep_results.json  every trial's status, error and metrics, written when the sweep ends

Resuming is two-level: Tune's experiment checkpoint says which trials finished (they are not run
again) and which were pending, running or crashed (they are started again); a restarted trial's
function continues its training run from that run's newest checkpoint, so no finished step is lost
and the result equals an uninterrupted trial's bit for bit (training is deterministic per seed on
one CPU thread). Stopped before Tune saved its state, a sweep resumes as a new Tune experiment
over the same run folders, which the trial functions continue in the same way.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import os
import shutil
import signal
import threading
import time
import traceback
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from siege_mj.files import make_folder, write_json_atomic
from siege_mj.sweep.spec import (
    DISTRIBUTIONS,
    METRIC_NAMES,
    SweepSpec,
    Trial,
    load_sweep,
    make_trial,
)
from siege_mj.sweep.trial import run_trial

SWEEP_FILE = "sweep.toml"
RESULTS_FILE = "sweep_results.json"
# The trials a sweep is to run, written when it starts: what `bench --runs` names as unfinished.
PLANNED_FILE = "planned_trials.json"


class SweepError(RuntimeError):
    """A sweep cannot start or resume; the message says what to do."""


def _finite(metrics: dict[str, Any]) -> dict[str, float]:
    """Tune compares metrics as numbers: a time with no data (no capture) becomes NaN."""
    return {k: math.nan if v is None else float(v) for k, v in metrics.items()}


def grid_trainable(config: dict[str, Any], spec: SweepSpec, runs_dir: str) -> None:
    """A grid trial: ``config["trial"]`` is a :class:`Trial` as a dict."""
    from ray import tune

    trial = Trial(**config["trial"])
    result = run_trial(trial, spec.eval, runs_dir, spec.cpus_per_trial)
    tune.report({**_finite(result["metrics"]), "run": trial.trial_id})


def search_key(dotted: str) -> str:
    """Tune flattens nested configs with '/', and Optuna names parameters freely: dots become '__'."""
    return dotted.replace(".", "__")


def search_trainable(config: dict[str, Any], spec: SweepSpec, runs_dir: str) -> None:
    """A search trial: the sampled values, trained at every seed of the sweep (one after another);
    reports each metric's mean over the seeds."""
    from ray import tune

    assert spec.search is not None
    overrides = {key: config[search_key(key)] for key in spec.search.space}
    name = f"{spec.rows[0].name}_{tune.get_context().get_trial_id()}"
    per_seed = []
    for seed in spec.seeds:
        trial = make_trial(spec.rows[0], seed, overrides, spec.path)
        trial = dataclasses.replace(trial, trial_id=f"{name}_seed{seed}")
        per_seed.append(run_trial(trial, spec.eval, runs_dir, spec.cpus_per_trial)["metrics"])
    means = {}
    for key in per_seed[0]:
        values = [m[key] for m in per_seed if m[key] is not None]
        means[key] = sum(values) / len(values) if values else None
    tune.report({**_finite(means), "run": name})


def _param_space(spec: SweepSpec) -> dict[str, Any]:
    from ray import tune

    if spec.search is None:
        return {"trial": tune.grid_search([dataclasses.asdict(t) for t in spec.trials()])}
    space = {}
    for key, (kind, values) in spec.search.space.items():
        function = getattr(tune, DISTRIBUTIONS[kind][0])
        if kind == "choice":
            space[search_key(key)] = function(list(values))
        elif kind == "int":
            space[search_key(key)] = function(values[0], values[1] + 1)  # randint excludes high
        else:
            space[search_key(key)] = function(*values)
    return space


def _trial_name(trial: Any) -> str:
    config = trial.config
    return config["trial"]["trial_id"] if "trial" in config else f"trial_{trial.trial_id}"


def _reporter(spec: SweepSpec) -> Any:
    from ray.tune import CLIReporter

    sets = [name for name, _ in spec.eval.sets]
    columns = {f"{s}/success_rate": f"{s} success" for s in sets}
    columns[f"{sets[0]}/capture_time_s"] = f"{sets[0]} capture s"
    return CLIReporter(
        metric_columns=columns,
        parameter_columns={"trial/seed": "seed"}
        if spec.search is None
        else [search_key(k) for k in spec.search.space],
        max_report_frequency=60,
        max_progress_rows=50,
        sort_by_metric=False,
    )


def check_reachable(address: str, timeout_s: float = 5.0) -> None:
    """Fail fast where nothing listens at a ``host:port`` address: Ray itself retries for minutes,
    printing connection warnings. ``auto`` and ``ray://`` addresses are left to Ray."""
    import socket

    if address == "auto" or "://" in address:
        return
    host, _, port = address.rpartition(":")
    if not host or not port.isdigit():
        raise SweepError(
            f"--address {address!r}: expected HOST:PORT (e.g. 127.0.0.1:6379) or 'auto'"
        )
    try:
        socket.create_connection((host, int(port)), timeout=timeout_s).close()
    except OSError as err:
        raise SweepError(
            f"--address {address}: nothing answers there ({err.strerror or err}); start a head with "
            "`ray start --head --port PORT`, or leave out --address for a local Ray"
        ) from None


def _too_many_cpus(spec: SweepSpec, cpus: float, where: str) -> str:
    return (
        f"{spec.path}: [sweep].cpus_per_trial = {spec.cpus_per_trial:g}, but {where} has "
        f"{cpus:g} CPUs: no trial could ever start; ask for at most {cpus:g}"
    )


@contextlib.contextmanager
def _ctrl_c_deferred(log: Callable[[str], None]) -> Iterator[None]:
    """A first Ctrl-C inside the block is raised (as KeyboardInterrupt) when the block ends, a
    second one at once. ``ray.init`` forks Ray's processes, and a KeyboardInterrupt raised in one
    of Python's after-fork hooks is printed and dropped ("Exception ignored in ..."): the sweep then
    ran on as if no key was pressed. A handler that only sets a flag cannot be dropped."""
    if threading.current_thread() is not threading.main_thread():
        yield  # only the main thread may set signal handlers (and receives SIGINT)
        return
    pressed = threading.Event()

    def handler(signum: int, frame: Any) -> None:
        # no printing here: the main thread may be inside a print (a reentrant-call error)
        if pressed.is_set():
            raise KeyboardInterrupt
        pressed.set()

    previous = signal.signal(signal.SIGINT, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
    if pressed.is_set():
        log("Ctrl-C while Ray started: stopping it")
        raise KeyboardInterrupt


def _processes() -> dict[int, tuple[int, str, str]]:
    """Every process as ``pid -> (parent pid, state, start time)``, from /proc (empty without it)."""
    proc = Path("/proc")
    table = {}
    for entry in proc.iterdir() if proc.is_dir() else ():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
        except OSError:
            continue  # ended while we looked
        # after "(comm)": state, ppid, ..., starttime (the 22nd field of the line)
        fields = stat[stat.rindex(")") + 2 :].split()
        table[int(entry.name)] = (int(fields[1]), fields[0], fields[19])
    return table


def _descendants(pid: int) -> dict[int, str]:
    """The processes below ``pid`` (children, theirs, ...), each with its start time (so that a
    reused pid is not taken for it)."""
    table = _processes()
    found: dict[int, str] = {}
    todo = [pid]
    while todo:
        parent = todo.pop()
        for child, (ppid, _, started) in table.items():
            if ppid == parent and child not in found:
                found[child] = started
                todo.append(child)
    return found


def _end_processes(started: dict[int, str], grace_s: float = 5.0) -> list[int]:
    """Wait up to ``grace_s`` for the processes ``started`` to end, then SIGKILL the rest; returns
    the pids killed. Ray's workers outlived ``ray.shutdown()`` by seconds, a minute under load."""
    deadline = time.monotonic() + grace_s
    while True:
        table = _processes()
        alive = [
            pid
            for pid, start in started.items()
            if pid in table and table[pid][2] == start and table[pid][1] != "Z"
        ]
        if not alive or time.monotonic() >= deadline:
            break
        time.sleep(0.1)
    for pid in alive:
        with contextlib.suppress(ProcessLookupError):  # it ended after we looked
            os.kill(pid, signal.SIGKILL)
    return alive


def _init_ray(address: str | None, log: Callable[[str], None]) -> None:
    import ray

    if address:
        try:
            ray.init(address=address, include_dashboard=False, log_to_driver=True)
        except (ConnectionError, RuntimeError, ValueError) as err:
            raise SweepError(
                f"cannot connect to the Ray cluster at {address}: {err} "
                "(start one with `ray start --head`, or leave out --address for a local Ray)"
            ) from None
        log(
            f"connected to the Ray cluster at {address}: {ray.cluster_resources().get('CPU', 0):g} CPUs"
        )
    else:
        ray.init(
            # "local": always a new Ray of this process; without it ray.init joins whatever cluster
            # /tmp/ray/ray_current_cluster names (a `ray start --head` from earlier, even a dead one)
            address="local",
            num_cpus=os.cpu_count(),
            include_dashboard=False,
            object_store_memory=256 * 1024**2,  # trials pass only small metrics dicts
            log_to_driver=True,
        )
        log(f"local Ray: {ray.cluster_resources().get('CPU', 0):g} CPUs")


def _prepare_out(
    spec: SweepSpec, out: Path, resume: bool, log: Callable[[str], None] = print
) -> tuple[Path, bool]:
    """``OUT/sweep.toml`` (written on a fresh start, compared on --resume), and whether Tune's
    experiment is restored.

    A sweep stopped at any moment can go on: with its Tune state restored, or, where Tune had not
    saved one yet, as a new Tune experiment over the same run folders (a trial reads back its
    result or continues from its checkpoint, siege_mj/sweep/trial.py). A folder where no trial began
    takes a fresh start too.
    """
    from ray import tune

    experiment = out / "tune" / spec.name
    copy = out / SWEEP_FILE
    text = Path(spec.path).read_text()
    restorable = tune.Tuner.can_restore(str(experiment))
    began = any(p.is_dir() and any(p.iterdir()) for p in (out / "runs").glob("*"))
    if resume:
        if not (restorable or began or copy.exists()):
            raise SweepError(
                f"--resume: {out} holds no sweep to resume (start the sweep without --resume)"
            )
        if copy.exists() and copy.read_text() != text:
            raise SweepError(
                f"--resume: {spec.path} differs from the file the sweep in {out} ran ({copy}); "
                "resume with that file, or start the changed sweep with a new --out"
            )
        if not restorable:
            log(
                f"{experiment} holds no Tune state (the sweep stopped before Tune saved one): "
                "starting Tune again over the same run folders"
            )
    elif restorable or began:
        raise SweepError(
            f"{out} already holds a sweep: pass --resume to finish it, or choose a new --out"
        )
    if not restorable and experiment.exists():
        shutil.rmtree(experiment)  # Tune's partial files of a start it never saved
    make_folder(out)
    copy.write_text(text)
    planned: dict[str, Any] = (
        {"trials": [trial.trial_id for trial in spec.trials()]}
        if spec.search is None
        else {"samples": spec.search.num_samples}
    )
    write_json_atomic(out / PLANNED_FILE, planned)
    return experiment, restorable


def _trial_error(error: BaseException) -> str:
    """The trial's own error, not the Ray task banner around it (a RayTaskError's cause)."""
    cause = getattr(error, "cause", None) or error
    lines = str(cause).strip().splitlines() or [""]
    return f"{type(cause).__name__}: {lines[0]}"[:500]


TRACEBACK_LINES = 20  # ten frames: a failed evaluation raises six below the trial function


def _trial_traceback(error: BaseException, trial_path: str | None) -> str:
    """The last lines of the trial's own traceback (where in the trial it failed, not only what):
    from the ``error.txt`` Tune writes in the trial's folder, else the text Ray carries."""
    file = Path(trial_path or "") / "error.txt"
    cause = getattr(error, "cause", None) or error
    if trial_path and file.is_file():
        text = file.read_text(errors="replace")
    else:
        text = getattr(error, "traceback_str", None) or "".join(
            traceback.format_exception(type(cause), cause, cause.__traceback__)
        )
    # without Python's ^^^^ markers under each line: more frames in the same lines
    lines = [line for line in text.strip().splitlines() if line.strip(" ^~")]
    return "\n".join(lines[-TRACEBACK_LINES:])[-3000:]


def _trial_rows(results: Any) -> list[dict[str, Any]]:
    rows = []
    for result in results:
        config = result.config or {}
        error = None if result.error is None else _trial_error(result.error)
        metrics = result.metrics or {}
        # Tune fills in its own keys for a trial that never reported: only the trainables' "run"
        # says that it finished (a sweep stopped by Ctrl-C had called those "done")
        reported = "run" in metrics
        rows.append(
            {
                # Tune's own "trial_id" key would shadow ours: the trainables report "run".
                "trial_id": metrics.get("run") or config.get("trial", {}).get("trial_id"),
                "status": "error" if error else "done" if reported else "unfinished",
                "error": error,
                "traceback": None
                if result.error is None
                else _trial_traceback(result.error, result.path),
                "metrics": {
                    k: None if isinstance(v, float) and math.isnan(v) else v
                    for k, v in metrics.items()
                    if "/" in k and k.split("/")[1] in METRIC_NAMES
                },
                "tune_path": result.path,
            }
        )
    return sorted(rows, key=lambda r: str(r["trial_id"]))


def run_sweep(
    sweep_file: str | Path,
    out_dir: str | Path,
    address: str | None = None,
    resume: bool = False,
    log: Callable[[str], None] = print,
) -> dict[str, Any]:
    """Run (or with ``resume`` finish) the sweep of ``sweep_file`` into ``out_dir``; returns the
    sweep_results.json payload. Raises :class:`SweepError` when a trial failed after its retries."""
    spec = load_sweep(sweep_file)
    # The classic CLIReporter table (Ray's newer output prints one line per trial event instead).
    os.environ.setdefault("RAY_AIR_NEW_OUTPUT", "0")
    import ray
    from ray import tune

    if address:
        check_reachable(address)
    elif spec.cpus_per_trial > (os.cpu_count() or 1):
        raise SweepError(_too_many_cpus(spec, os.cpu_count() or 1, "this machine"))
    out = Path(out_dir).resolve()
    experiment, restore = _prepare_out(spec, out, resume, log)
    runs_dir = str(make_folder(out / "runs"))
    function = grid_trainable if spec.search is None else search_trainable
    trainable = tune.with_resources(
        tune.with_parameters(function, spec=spec, runs_dir=runs_dir),
        {"cpu": spec.cpus_per_trial},
    )
    n_trials = len(spec.trials()) if spec.search is None else spec.search.num_samples
    log(f"sweep {spec.name}: {n_trials} trials, {spec.cpus_per_trial:g} CPU each -> {out}")
    started = time.perf_counter()
    # Ray's processes are the driver's new descendants: what must not outlive it (a process that
    # ran before the sweep, in a library user's program, is left alone).
    before = set(_descendants(os.getpid()))
    try:
        with _ctrl_c_deferred(log):  # inside the try: a Ctrl-C while Ray starts shuts it down
            _init_ray(address, log)
        cluster_cpus = ray.cluster_resources().get("CPU", 0)
        if spec.cpus_per_trial > cluster_cpus:
            raise SweepError(_too_many_cpus(spec, cluster_cpus, f"the cluster at {address}"))
        if restore:
            tuner = tune.Tuner.restore(str(experiment), trainable=trainable, resume_errored=True)
        else:
            search_alg = None
            metric = mode = None
            if spec.search is not None:
                from ray.tune.search.optuna import OptunaSearch

                metric, mode = spec.search.metric, spec.search.mode
                search_alg = OptunaSearch(metric=metric, mode=mode, seed=spec.seeds[0])
            tuner = tune.Tuner(
                trainable,
                param_space=_param_space(spec),
                tune_config=tune.TuneConfig(
                    metric=metric,
                    mode=mode,
                    search_alg=search_alg,
                    num_samples=1 if spec.search is None else spec.search.num_samples,
                    max_concurrent_trials=spec.max_concurrent,
                    trial_name_creator=_trial_name,
                    trial_dirname_creator=_trial_name,
                ),
                run_config=tune.RunConfig(
                    name=spec.name,
                    storage_path=str(out / "tune"),
                    failure_config=tune.FailureConfig(max_failures=spec.max_failures),
                    progress_reporter=_reporter(spec),
                    verbose=1,
                ),
            )
        results = tuner.fit()
        rows = _trial_rows(results)
    finally:
        ours = {p: s for p, s in _descendants(os.getpid()).items() if p not in before}
        ray.shutdown()
        killed = _end_processes(ours)
        if killed:
            log(f"ended {len(killed)} Ray process(es) still running after ray.shutdown()")
    payload = {
        "sweep": spec.name,
        "sweep_file": str(sweep_file),
        "runs_dir": runs_dir,
        "wall_s": time.perf_counter() - started,
        "trials": rows,
    }
    if spec.search is not None and any(r["status"] == "done" for r in rows):
        best = results.get_best_result(metric=spec.search.metric, mode=spec.search.mode)
        payload["best"] = {
            "run": best.metrics.get("run"),
            "params": {key: best.config[search_key(key)] for key in spec.search.space},
            spec.search.metric: best.metrics.get(spec.search.metric),
        }
        log(f"best of the search: {payload['best']}")
    write_json_atomic(out / RESULTS_FILE, payload)
    done = sum(r["status"] == "done" for r in rows)
    log(
        f"sweep {spec.name}: {done}/{len(rows)} trials done in {payload['wall_s'] / 60:.1f} min -> {out / RESULTS_FILE}"
    )
    for row in rows:
        if row["status"] != "done":
            log(f"  {row['trial_id']}: {row['status']}: {row['error'] or 'not run to its end'}")
    failed = [r for r in rows if r["status"] == "error"]
    if failed:
        raise SweepError(
            f"{len(failed)} of {len(rows)} trials did not finish (after {spec.max_failures} "
            f"retries each); fix the cause and run again with --resume"
        )
    unfinished = [r["trial_id"] for r in rows if r["status"] == "unfinished"]
    if unfinished:  # Tune ends without an error when it is stopped (Ctrl-C): not a finished sweep
        raise SweepError(
            f"the sweep stopped before {len(unfinished)} of {len(rows)} trials finished "
            f"({', '.join(map(str, unfinished))}): run it again with --resume to finish them "
            "(finished trials are kept, stopped ones continue from their last checkpoint)"
        )
    return payload
