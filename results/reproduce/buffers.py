"""Compare the first N rows of two runs' replay buffers (SB3 ``replay_buffer.pkl`` of a checkpoint):
for each field, how many values differ and by how much.

    python results/reproduce/buffers.py A/replay_buffer.pkl B/replay_buffer.pkl N
"""

from __future__ import annotations

import pickle
import sys

import numpy as np

if __name__ == "__main__":
    with open(sys.argv[1], "rb") as fa, open(sys.argv[2], "rb") as fb:
        a, b = pickle.load(fa), pickle.load(fb)  # our own runs' files
    rows = int(sys.argv[3])
    for field in ("observations", "next_observations", "actions", "rewards", "dones"):
        x = getattr(a, field)[:rows].reshape(rows, -1)
        y = getattr(b, field)[:rows].reshape(rows, -1)
        where = np.flatnonzero((x != y).any(axis=1))
        first = (
            f", rows {where[:6].tolist()}, largest {np.abs(x - y).max():.3g}" if len(where) else ""
        )
        print(f"{field}: {len(where)} of {rows} rows differ{first}")
