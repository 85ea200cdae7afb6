"""Fit the two real robots from the shared logs and measure every model's prediction on held-out runs.

Issue 28. Reads the real logs from ``--realdata`` (default ``../shared/realdata`` beside the
repository; they are not the project's and are never copied into it: the converted logs live in
a temporary folder), then runs the project's own commands, each printed before it runs:

- **iRobot Create** (MRCLAM dataset 6, commanded (v, w) + Vicon): fitted on robot 1, 120 s from
  t = 20 s; predicted on robots 2-5, whole logs (held-out robots).
- **GRITSbot-X** (Robotarium): fitted on the first 60 s of ``disturbanceCircleTrain1`` and the
  first line run (three robots); predicted on ``disturbanceCircleTrain2`` and the other four line
  runs (held-out runs).

For each robot: ``siege-mj calibrate --vehicle NAME --params speed_scale,yaw_rate_scale,
actuation_latency_s --objective open-loop --reference twin --horizon-s 5`` (5 s segments, each
started at a logged pose and scored as simulated, as ``predict`` scores them, the span of the
issue's goal; a poor fit is one that predicts worse than the nominal kinematic twin; growing the
horizon over 1-6 s, ``--horizon-s grown``, costs about four such fits) writes ``baselines/real/NAME.toml`` (and its report to
``reports/real/NAME_calibrate.txt``); the same command with ``--backend kinematic`` fits the twin on
its own (``baselines/real/NAME_twin.toml``, ``reports/real/NAME_twin_calibrate.txt``: the
``kinematic_fitted`` model, ``predict --twin-params``); then ``siege-mj predict`` on the held-out log writes
``reports/real/predict_NAME.json`` and, on the fitting log, ``reports/real/predict_NAME_train.json``.
``reports/real/README.md`` gathers the tables and the run times.

    python benchmarks/real_robots.py [--realdata DIR] [--horizon-s 5|grown] [--stride-s 2]
"""

from __future__ import annotations

import argparse
import concurrent.futures
import json
import shlex
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from siege_mj.sim2real.logio import TrajectoryLog, VehicleTrack, read_log, write_log

ROOT = Path(__file__).resolve().parents[1]
PARAMS = "speed_scale,yaw_rate_scale,actuation_latency_s"
# The fits' spans: a calibration's cost grows with the log's length (about 0.3 s of two cores per
# parameter set for 120 s of the Create at the 5 ms step), and it evaluates hundreds of sets.
FIT_CREATE_S = "120"
FIT_GRITSBOT_S = 60.0
MODELS = ("kinematic_nominal", "kinematic_fitted", "mujoco_nominal", "mujoco_fitted")


def siege_mj(*argv: str, out: Path | None = None, cwd: Path = ROOT) -> tuple[str, float]:
    """Run ``siege-mj ARGV`` in ``cwd`` (printed first); its stdout (also written to ``out``) and
    seconds."""
    print("$ siege-mj " + shlex.join(argv), flush=True)
    start = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-m", "siege_mj.cli", *argv],
        cwd=cwd,
        capture_output=True,
        text=True,
        check=False,
    )
    seconds = time.perf_counter() - start
    if done.returncode not in (0,):
        sys.exit(f"siege-mj {argv[0]} failed ({done.returncode}):\n{done.stdout}\n{done.stderr}")
    if out is not None:
        out.write_text(f"$ siege-mj {shlex.join(argv)}\n{done.stdout}")
    print(done.stdout, end="", flush=True)
    return done.stdout, seconds


def combine(paths: list[Path], out: Path, first_s: float | None = None) -> list[str]:
    """One log of every vehicle of ``paths``, renamed pursuer0, pursuer1, ...; their sources.
    ``first_s`` keeps only each track's first seconds."""
    tracks, sources = [], []
    for path in paths:
        for name, track in read_log(path).tracks.items():
            new = f"pursuer{len(tracks)}"
            keep = track.t <= (track.t[0] + first_s if first_s is not None else float("inf"))
            tracks.append(VehicleTrack(new, track.t[keep], track.pose[keep], track.cmd[keep]))
            span = f", first {first_s:g} s" if first_s is not None and not keep.all() else ""
            sources.append(f"{new}: {path.stem} {name}{span}")
    write_log(out, TrajectoryLog.from_tracks(tracks))
    return sources


def table(result: dict, horizons: list[str]) -> str:
    """Markdown: position RMSE (mm) / heading RMSE (deg) per model and horizon."""
    import math

    lines = ["| model | " + " | ".join(f"{h} s" for h in horizons) + " |"]
    lines.append("|---|" + "---:|" * len(horizons))
    for model in MODELS:
        cells = []
        for h in horizons:
            e = result["models"][model][h]
            cells.append(
                "-"
                if not e["segments"]
                else f"{1000 * e['position_rmse_m']:.1f} mm / "
                f"{math.degrees(e['heading_rmse_rad']):.2f} deg"
            )
        lines.append(f"| {model} | " + " | ".join(cells) + " |")
    counts = [str(result["models"][MODELS[0]][h]["segments"]) for h in horizons]
    lines.append("| segments | " + " | ".join(counts) + " |")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--realdata", type=Path, default=ROOT.parent / "shared" / "realdata")
    parser.add_argument(
        "--horizon-s",
        default="5",
        help="calibrate's segment length, s ('grown': calibrate's default, 1-6 s; default 5)",
    )
    parser.add_argument("--stride-s", default="2")
    parser.add_argument("--horizons", default="1,2,5,10")
    parser.add_argument(
        "--report-only",
        action="store_true",
        help="only redraw the report (plots, index.html) from the committed fits and JSON",
    )
    args = parser.parse_args()
    if not args.realdata.is_dir():
        sys.exit(f"no real logs at {args.realdata} (see its README)")
    reports = ROOT / "reports" / "real"
    baselines = ROOT / "baselines" / "real"
    reports.mkdir(parents=True, exist_ok=True)
    baselines.mkdir(parents=True, exist_ok=True)
    mrclam = args.realdata / "mrclam" / "MRCLAM_Dataset6"
    robotarium = args.realdata / "robotarium_gritsbotx"
    if args.report_only:
        write_report(args, reports)
        return
    summary: dict[str, dict] = {}
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        # -- the logs, converted
        # Named for what they hold: calibrate records the log's name in [calibration].
        create_fit = work / f"mrclam6_robot1_from20s_{FIT_CREATE_S}s.csv"
        siege_mj("import", "mrclam", str(mrclam), "--robot", "1", "--start-s", "20",
                 "--duration-s", FIT_CREATE_S, "--out", str(create_fit))  # fmt: skip
        tests = []
        for robot in (2, 3, 4, 5):
            tests.append(work / f"create_r{robot}.csv")
            siege_mj(
                "import", "mrclam", str(mrclam), "--robot", str(robot), "--out", str(tests[-1])
            )
        create_test = work / "create_test.csv"
        create_sources = combine(tests, create_test)
        runs = sorted(robotarium.glob("disturbanceLineData*.mat"))
        converted = {}
        for mat in [robotarium / "disturbanceCircleTrain1.mat", robotarium / "disturbanceCircleTrain2.mat", *runs]:  # fmt: skip
            converted[mat.stem] = work / f"{mat.stem}.csv"
            siege_mj("import", "robotarium", str(mat), "--out", str(converted[mat.stem]))
        names = [r.stem for r in runs]
        grits_fit = work / f"robotarium_circle1_first{FIT_GRITSBOT_S:g}s_line1.csv"
        grits_test = work / "gritsbot_test.csv"
        fit_runs = ["disturbanceCircleTrain1", *names[:1]]
        test_runs = ["disturbanceCircleTrain2", *names[1:]]
        grits_fit_sources = combine([converted[n] for n in fit_runs], grits_fit, FIT_GRITSBOT_S)
        grits_sources = combine([converted[n] for n in test_runs], grits_test)
        cases = {
            "create": (
                create_fit,
                create_test,
                [f"robot 1, {FIT_CREATE_S} s from t = 20 s"],
                create_sources,
            ),
            "gritsbot_x": (grits_fit, grits_test, grits_fit_sources, grits_sources),
        }

        # The two robots in parallel threads, each running its commands in turn: the cores are
        # shared, and a fit of one robot does not depend on the other's.
        def one_robot(vehicle: str) -> None:
            fit_log, test_log, fit_sources, test_sources = cases[vehicle]
            fitted = baselines / f"{vehicle}.toml"
            horizon = [] if args.horizon_s == "grown" else ["--horizon-s", args.horizon_s]
            _, fit_s = siege_mj(
                "calibrate", fit_log.name, "--vehicle", vehicle, "--params", PARAMS, *horizon,
                "--objective", "open-loop", "--reference", "twin",
                "--accept-poor-fit", "--out", str(fitted),
                "--plot", str(reports / f"{vehicle}_fit.png"),
                out=reports / f"{vehicle}_calibrate.txt", cwd=work,
            )  # fmt: skip
            # The twin fitted on its own, the same way: the kinematic_fitted model of predict.
            twin = baselines / f"{vehicle}_twin.toml"
            _, twin_s = siege_mj(
                "calibrate", fit_log.name, "--vehicle", vehicle, "--backend", "kinematic",
                "--params", PARAMS, *horizon, "--objective", "open-loop", "--reference", "twin",
                "--accept-poor-fit", "--out", str(twin),
                "--plot", str(reports / f"{vehicle}_twin_fit.png"),
                out=reports / f"{vehicle}_twin_calibrate.txt", cwd=work,
            )  # fmt: skip
            timings = {"calibrate_s": round(fit_s, 1), "calibrate_twin_s": round(twin_s, 1)}
            for split, log in (("test", test_log), ("train", fit_log)):
                suffix = "" if split == "test" else "_train"
                out = reports / f"predict_{vehicle}{suffix}.json"
                _, seconds = siege_mj(
                    "predict", log.name, "--vehicle", vehicle, "--params", str(fitted),
                    "--twin-params", str(twin), "--horizons", args.horizons,
                    "--stride-s", args.stride_s, "--json", str(out), cwd=work,
                )  # fmt: skip
                timings[f"predict_{split}_s"] = round(seconds, 1)
            summary[vehicle] = {
                "fit_on": fit_sources,
                "test_on": test_sources,
                "timings": timings,
            }

        with concurrent.futures.ThreadPoolExecutor(len(cases)) as pool:
            for done in [pool.submit(one_robot, vehicle) for vehicle in cases]:
                done.result()
        summary = {vehicle: summary[vehicle] for vehicle in cases}
    (reports / "runs.json").write_text(json.dumps(summary, indent=1) + "\n")
    write_report(args, reports)


def write_report(args: argparse.Namespace, reports: Path) -> None:
    """README.md and index.html of ``reports`` from its JSON, with the plots."""
    summary = json.loads((reports / "runs.json").read_text())
    cases = list(summary)
    horizons = [h.strip() for h in args.horizons.split(",")]
    text = [
        "# Real robots: fitted physics and prediction error (issue 28)\n",
        "Made by `python benchmarks/real_robots.py` (its docstring says what it runs). Every model "
        "starts at a logged pose and follows the logged commands; the error is measured against "
        "the logged pose after each horizon. Cells: position RMSE / heading RMSE.\n",
    ]
    for vehicle in cases:
        for split, suffix in (("held-out runs", ""), ("fitting runs", "_train")):
            result = json.loads((reports / f"predict_{vehicle}{suffix}.json").read_text())
            text.append(f"\n## {vehicle}: {split} (`predict_{vehicle}{suffix}.json`)\n\n")
            text.append(table(result, horizons))
        info = summary[vehicle]
        text.append(f"\n### {vehicle}: each held-out run, position RMSE after 5 s\n\n")
        text.append(per_run_table(reports, vehicle, info["test_on"], "5"))
        text.append(
            f"\nFitted on: {'; '.join(info['fit_on'])}. Held out: {'; '.join(info['test_on'])}. "
            f"Fits: MuJoCo `baselines/real/{vehicle}.toml` (report `{vehicle}_calibrate.txt`), "
            f"the twin's own (kinematic_fitted) `baselines/real/{vehicle}_twin.toml` (report "
            f"`{vehicle}_twin_calibrate.txt`); calibrate took {info['timings']['calibrate_s']} s "
            f"(the twin {info['timings']['calibrate_twin_s']} s), predict "
            f"{info['timings']['predict_test_s']} s (held out) and "
            f"{info['timings']['predict_train_s']} s (fitting runs).\n"
        )
    images = []
    for vehicle in cases:
        images.append(plot_errors(reports, vehicle, horizons))
        images.append(plot_trajectories(args, reports, vehicle))
    text.append("\n## Plots\n\n" + "".join(f"![{i.stem}]({i.name})\n" for i in images))
    markdown = "".join(text)
    (reports / "README.md").write_text(markdown)
    (reports / "index.html").write_text(to_html(markdown))
    print(f"wrote {reports / 'README.md'} and index.html")


def per_run_table(reports: Path, vehicle: str, sources: list[str], horizon: str) -> str:
    """Markdown: each held-out vehicle (run) of ``predict_VEHICLE.json``, every model's error."""
    result = json.loads((reports / f"predict_{vehicle}.json").read_text())
    lines = [
        "| run | " + " | ".join(MODELS) + " | segments |",
        "|---|" + "---:|" * (len(MODELS) + 1),
    ]
    for source in sources:
        name, run = source.split(": ", 1)
        errors = result["per_vehicle"].get(name)
        if errors is None:
            continue
        cells = [
            "-"
            if errors[m][horizon]["position_rmse_m"] is None
            else f"{1000 * errors[m][horizon]['position_rmse_m']:.1f} mm"
            for m in MODELS
        ]
        segments = errors[MODELS[0]][horizon]["segments"]
        lines.append(f"| {run} | " + " | ".join(cells) + f" | {segments} |")
    return "\n".join(lines) + "\n"


def to_html(markdown: str) -> str:
    """The report's Markdown (headings, paragraphs, tables, images) as a standalone page."""
    import html
    import re

    out, table = [], False
    for line in markdown.splitlines():
        if line.startswith("|"):
            cells = [html.escape(c.strip()) for c in line.strip("|").split("|")]
            if set("".join(cells)) <= set("-:"):
                continue
            tag = "th" if not table else "td"
            if not table:
                out.append("<table>")
                table = True
            out.append("<tr>" + "".join(f"<{tag}>{c}</{tag}>" for c in cells) + "</tr>")
            continue
        if table:
            out.append("</table>")
            table = False
        image = re.fullmatch(r"!\[(.*)\]\((.*)\)", line)
        if image:
            out.append(f'<p><img src="{image.group(2)}" alt="{image.group(1)}"></p>')
        elif line.startswith("#"):
            level = len(line) - len(line.lstrip("#"))
            out.append(f"<h{level}>{html.escape(line.lstrip('#').strip())}</h{level}>")
        elif line.strip():
            text = html.escape(line)
            out.append("<p>" + re.sub(r"`([^`]*)`", r"<code>\1</code>", text) + "</p>")
    if table:
        out.append("</table>")
    style = "body{font-family:sans-serif;max-width:70em;margin:auto}td,th{padding:2px 8px}"
    return (
        f"<!doctype html><html><head><meta charset='utf-8'><title>Real robots</title>"
        f"<style>{style}</style></head><body>\n" + "\n".join(out) + "\n</body></html>\n"
    )


def plot_errors(reports: Path, vehicle: str, horizons: list[str]) -> Path:
    """Position RMSE against horizon, each model, held-out runs."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from siege_mj.files import save_figure

    result = json.loads((reports / f"predict_{vehicle}.json").read_text())
    figure, ax = plt.subplots(figsize=(6, 4))
    x = [float(h) for h in horizons]
    for model in MODELS:
        y = [
            1000 * (result["models"][model][h]["position_rmse_m"] or float("nan")) for h in horizons
        ]
        ax.plot(x, y, marker="o", label=model)
    ax.set(xlabel="horizon, s", ylabel="position RMSE, mm", title=f"{vehicle}: held-out runs")
    ax.legend()
    figure.tight_layout()
    path = save_figure(figure, reports / f"{vehicle}_error.png")
    plt.close(figure)
    return path


def plot_trajectories(args: argparse.Namespace, reports: Path, vehicle: str) -> Path:
    """Measured and predicted 10 s paths from three anchors of one held-out run."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from siege_mj.config import load_params_file
    from siege_mj.files import save_figure
    from siege_mj.resources import vehicle_path
    from siege_mj.sim2real.importers import import_mrclam, import_robotarium
    from siege_mj.sim2real.predict import predict_kinematic, predict_mujoco, prediction_segments

    if vehicle == "create":
        log, _ = import_mrclam(args.realdata / "mrclam" / "MRCLAM_Dataset6", 2, 100.0, 200.0)
        run = "MRCLAM robot 2, t = 100-200 s"
    else:
        path = args.realdata / "robotarium_gritsbotx" / "disturbanceCircleTrain2.mat"
        log, _ = import_robotarium(path)
        run = "disturbanceCircleTrain2"
    nominal = load_params_file(vehicle_path(vehicle))
    fitted = load_params_file(ROOT / "baselines" / "real" / f"{vehicle}.toml")
    twin = load_params_file(ROOT / "baselines" / "real" / f"{vehicle}_twin.toml")
    found = prediction_segments(log, np.arange(0.25, 10.01, 0.25), stride_s=30.0)
    segments = found.segments[:3]
    figure, ax = plt.subplots(figsize=(6, 6))
    runs = {
        "kinematic_nominal": predict_kinematic(segments, nominal.physics, nominal.vehicle),
        "kinematic_fitted": predict_kinematic(segments, twin.physics, fitted.vehicle),
        "mujoco_nominal": predict_mujoco(segments, nominal.physics, nominal.vehicle),
        "mujoco_fitted": predict_mujoco(segments, fitted.physics, fitted.vehicle),
    }
    for i, segment in enumerate(segments):
        ax.plot(*segment.poses[:, :2].T, "k-", lw=2, label="measured" if i == 0 else None)
        for (model, predicted), colour in zip(runs.items(), "bcrm", strict=True):
            ax.plot(*predicted[i][:, :2].T, f"{colour}--", lw=1, label=model if i == 0 else None)
    ax.set(xlabel="x, m", ylabel="y, m", title=f"{vehicle}: {run}, 10 s from 3 anchors")
    ax.axis("equal")
    ax.legend(fontsize=8)
    figure.tight_layout()
    path = save_figure(figure, reports / f"{vehicle}_paths.png")
    plt.close(figure)
    return path


if __name__ == "__main__":
    main()
