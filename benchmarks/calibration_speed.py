"""How long ``calibrate`` takes on a 10-minute real log (issue 28 item 5: <= 120 s, goal 60 s).

Imports MRCLAM dataset 6, robot 1 (the iRobot Create), ``--duration-s`` (600) from t = 20 s out of
``--realdata`` (default ``../shared/realdata``; never copied into the repository), and fits
``speed_scale``, ``yaw_rate_scale`` and ``actuation_latency_s`` with the settings of
``benchmarks/real_robots.py`` (``--vehicle create --objective open-loop --reference twin
--horizon-s 5``; each stage fits at most ``SEGMENT_BUDGET_S`` of the log's segments). Prints the machine's load before and after (``os.getloadavg``: the 2 cores are
shared, so the time is noisy), the wall and CPU time of ``calibrate`` alone (the import is not
counted), the segment rollouts, and calibrate's report; with ``--profile``, the functions with
the largest cumulative time.

    python benchmarks/calibration_speed.py [--realdata DIR] [--duration-s 600] [--profile]
"""

from __future__ import annotations

import argparse
import cProfile
import io
import os
import pstats
import sys
import time
from pathlib import Path

from siege_mj.config import load_params_file
from siege_mj.resources import vehicle_path
from siege_mj.sim2real.calibrate import calibrate
from siege_mj.sim2real.importers import import_mrclam

ROOT = Path(__file__).resolve().parents[1]
PARAMS = ["speed_scale", "yaw_rate_scale", "actuation_latency_s"]
GOAL_S, LIMIT_S = 60.0, 120.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--realdata", type=Path, default=ROOT.parent / "shared" / "realdata")
    parser.add_argument("--duration-s", type=float, default=600.0)
    parser.add_argument("--profile", action="store_true")
    args = parser.parse_args()
    folder = args.realdata / "mrclam" / "MRCLAM_Dataset6"
    if not folder.is_dir():
        sys.exit(f"no MRCLAM logs at {folder} (see ../shared/realdata/README.md)")
    log, _ = import_mrclam(folder, 1, 20.0, args.duration_s)
    track = log.track(log.vehicles[0])
    print(
        f"log: MRCLAM dataset 6 robot 1, {track.t[-1] - track.t[0]:.0f} s from t = 20 s, "
        f"{int(track.has_pose.sum())} poses, {int(track.has_cmd.sum())} commands"
    )
    robot = load_params_file(vehicle_path("create"))
    print(f"load average before: {os.getloadavg()[0]:.2f} (1 min) on {os.cpu_count()} cores")
    profiler = cProfile.Profile() if args.profile else None
    wall, cpu = time.perf_counter(), time.process_time()
    if profiler:
        profiler.enable()
    result = calibrate(
        log,
        PARAMS,
        initial=robot.physics,
        vehicle=robot.vehicle,
        horizon_s=5.0,
        objective="open_loop",
        reference="twin",
    )
    if profiler:
        profiler.disable()
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    print(f"load average after: {os.getloadavg()[0]:.2f} (1 min)")
    print(result.summary(), end="")
    verdict = "goal met" if wall <= GOAL_S else "limit met" if wall <= LIMIT_S else "NOT met"
    print(
        f"calibrate: {wall:.1f} s wall, {cpu:.1f} s CPU, {result.evaluations} segment rollouts "
        f"(limit {LIMIT_S:g} s, goal {GOAL_S:g} s: {verdict})"
    )
    if profiler:
        text = io.StringIO()
        pstats.Stats(profiler, stream=text).sort_stats("cumulative").print_stats(25)
        print(text.getvalue())


if __name__ == "__main__":
    main()
