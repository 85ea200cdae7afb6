"""CPU cost of the calibration's simulations at 1 and 2 threads, alone and beside a busy core.

Why ``make test``'s workers cap the simulation threads (docs/decisions.md, "Default thread
count"): with as many threads as cores in each of two processes, the same fit costs more CPU.

    python benchmarks/calibration_threads.py > results/calibration/threads.txt
"""

from __future__ import annotations

import multiprocessing
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

import test_calibrate as tc

from siege_mj.sim2real.calibrate import calibrate


def spin(seconds: float) -> None:
    end = time.perf_counter() + seconds
    while time.perf_counter() < end:
        pass


def main() -> None:
    log = tc.logged(tc.excite_commands(), tc.with_friction(0.3), seed=2)
    print("the slipping test log's friction fit (tests/test_calibrate.py), seconds")
    print(f"{'threads':>7} {'beside':<10} {'wall':>6} {'cpu':>6}")
    for busy in (False, True):
        for nthread in (1, 2):
            other = multiprocessing.Process(target=spin, args=(120.0,)) if busy else None
            if other is not None:
                other.start()
            wall, cpu = time.perf_counter(), time.process_time()
            calibrate(log, ["wheel_friction"], nthread=nthread)
            wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
            if other is not None:
                other.terminate()
                other.join()
            print(f"{nthread:>7} {'busy core' if busy else 'nothing':<10} {wall:6.1f} {cpu:6.1f}")


if __name__ == "__main__":
    main()
