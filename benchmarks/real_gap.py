"""The shipped policies under the fitted GRITSbot-X physics, beside nominal (issue 28 item 7).

For each policy, ``siege-mj gap POLICY --frictions 1 --latencies 0`` on the same seeded episodes
under three settings:

- ``nominal``: the paper's UGV and the project's nominal physics;
- ``fitted physics``: the ``[physics]`` of ``baselines/real/gritsbot_x.toml`` (mass, speed and
  turn-rate scales as fitted) on the paper's UGV, its geometry and envelope unchanged;
- ``GRITSbot-X``: the whole file, ``[vehicle]`` too (the GRITSbot-X's geometry and its 0.2 m/s
  envelope, for every vehicle of the task).

Writes ``reports/real/gap/SETTING_POLICY/`` (gap.md, gap.json, gap.png) and
``reports/real/gap.md``, the success table.

    python benchmarks/real_gap.py [--episodes 50]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

from siege_mj.config import load_params_file, physics_to_toml

ROOT = Path(__file__).resolve().parents[1]
POLICIES = ("traditional", "attn_sac", "team_ppo")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--episodes", default="50")
    args = parser.parse_args()
    fitted = ROOT / "baselines" / "real" / "gritsbot_x.toml"
    out = ROOT / "reports" / "real" / "gap"
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        physics_only = Path(tmp) / "gritsbot_x_physics.toml"
        physics_only.write_text(physics_to_toml(load_params_file(fitted).physics))
        settings = {
            "nominal": [],
            "fitted physics": ["--params", str(physics_only)],
            "GRITSbot-X": ["--params", str(fitted)],
        }
        for policy in POLICIES:
            for setting, extra in settings.items():
                folder = out / f"{setting.replace(' ', '_').replace('-', '_')}_{policy}"
                argv = [
                    "gap", policy, "--frictions", "1", "--latencies", "0",
                    "--episodes", args.episodes, "--no-progress", *extra, "--out", str(folder),
                ]  # fmt: skip
                print("$ siege-mj " + " ".join(argv), flush=True)
                done = subprocess.run(
                    [sys.executable, "-m", "siege_mj.cli", *argv], cwd=ROOT, check=False
                )
                if done.returncode:
                    sys.exit(f"siege-mj gap {policy} failed ({done.returncode})")
                result = json.loads((folder / "gap.json").read_text())
                rows.append((policy, setting, result))
    lines = [
        "# The shipped policies under the fitted GRITSbot-X physics (issue 28 item 7)\n\n",
        f"`python benchmarks/real_gap.py --episodes {args.episodes}`: success on the same seeded "
        "episodes (MuJoCo, friction 1, no latency; and the kinematic twin). 'fitted physics' is "
        "the [physics] of baselines/real/gritsbot_x.toml on the paper's UGV; 'GRITSbot-X' adds "
        "its [vehicle] (geometry and 0.2 m/s envelope).\n\n",
        "| policy | setting | MuJoCo success | kinematic twin success |\n|---|---|---:|---:|\n",
    ]
    for policy, setting, result in rows:
        by_backend = {row["backend"]: row for row in result["rows"]}
        cells = [f"{100 * by_backend[b]['success_rate']:.0f} %" for b in ("mujoco", "kinematic")]
        lines.append(f"| {policy} | {setting} | {cells[0]} | {cells[1]} |\n")
    (ROOT / "reports" / "real" / "gap.md").write_text("".join(lines))
    print("".join(lines))


if __name__ == "__main__":
    main()
