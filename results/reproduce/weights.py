"""sha256 over every tensor of the policy (actor, critics, targets) in SB3 zips; the same digest
for the same weights whatever else the zips hold. Prints one line per zip, then whether all agree.

    python results/reproduce/weights.py RUN_A/final_model.zip RUN_B/final_model.zip ...
"""

from __future__ import annotations

import hashlib
import io
import sys
import zipfile

import torch


def digest(path: str) -> str:
    with zipfile.ZipFile(path) as archive:
        state = torch.load(io.BytesIO(archive.read("policy.pth")), weights_only=True)
    h = hashlib.sha256()
    for key in sorted(state):
        h.update(key.encode())
        h.update(state[key].contiguous().numpy().tobytes())
    return h.hexdigest()


if __name__ == "__main__":
    found = {path: digest(path) for path in sys.argv[1:]}
    for path, value in found.items():
        print(f"{value[:16]}  {path}")
    print("all the same" if len(set(found.values())) == 1 else "they differ")
