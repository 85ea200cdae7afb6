"""Writes assets/examples/commands.csv (installed as siege_mj.assets), the command file `make demo` replays.

Four vehicles, 10 s at 10 Hz: pursuer0 drives straight at 0.3 m/s, pursuer1 turns in place at
1 rad/s, pursuer2 drives a 0.5 m circle (0.5 m/s, 1 rad/s) and the target runs a mixed sequence.

    python examples/make_example_commands.py
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from siege_mj.sim2real.logio import VehicleTrack, write_log

OUT = Path(__file__).resolve().parents[1] / "assets" / "examples" / "commands.csv"


def mixed_commands(steps: int) -> np.ndarray:
    """Accelerate, arc left, spin, arc right, stop: a sequence that excites every mode."""
    t = np.arange(steps) * 0.1
    v = np.select([t < 2, t < 4, t < 5, t < 8], [0.4, 0.3, 0.0, 0.5], 0.0)
    w = np.select([t < 2, t < 4, t < 5, t < 8], [0.0, 0.8, -1.0, -0.6], 0.0)
    return np.c_[v, w]


def main() -> None:
    steps = 100
    t = np.arange(steps) * 0.1
    starts = {
        "pursuer0": (0.0, 0.0, 0.0),
        "pursuer1": (0.0, 1.0, 0.0),
        "pursuer2": (1.5, 0.0, 0.0),
        "target": (1.5, 1.5, 1.57),
    }
    commands = {
        "pursuer0": np.tile([0.3, 0.0], (steps, 1)),
        "pursuer1": np.tile([0.0, 1.0], (steps, 1)),
        "pursuer2": np.tile([0.5, 1.0], (steps, 1)),
        "target": mixed_commands(steps),
    }
    tracks = []
    for name, start in starts.items():
        pose = np.tile(start, (steps, 1))  # only the first pose matters in a command file
        tracks.append(VehicleTrack(name=name, t=t, pose=pose, cmd=commands[name]))
    write_log(OUT, tracks)
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
