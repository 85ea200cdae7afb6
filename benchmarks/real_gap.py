"""The shipped policies under the fitted GRITSbot-X physics, beside nominal (issue 28 item 7).

For each policy, ``siege-mj gap POLICY --frictions 1 --latencies 0`` on the same seeded episodes
under three settings:

- ``nominal``: the paper's UGV and the project's nominal physics;
- ``fitted physics``: the ``[physics]`` of ``baselines/real/gritsbot_x.toml`` (mass, speed and
  turn-rate scales as fitted) on the paper's UGV, its geometry and envelope unchanged;
- ``GRITSbot-X``: the whole file, ``[vehicle]`` too (the GRITSbot-X's geometry and its 0.2 m/s
  envelope, for every vehicle of the task);
- ``GRITSbot-X, evader scaled``: the same, with the evader's cruise and flee speeds scaled by the
  GRITSbot-X's top speed over the paper UGV's (0.2 / 0.5): the envelope caps the evader too, so
  at the task's own speeds the target is as fast as its pursuers. ``siege-mj gap`` has no option
  for the evader's speeds, so these runs call :func:`siege_mj.sim2real.gap.robustness` like the
  larger teams.

``team_ppo`` also at n = 4, 5 and 6 pursuers (``--team-sizes``): ``siege-mj gap`` has no
team-size option (its ``--task RandomN`` fixes the physics too), so these runs call the function
behind it, :func:`siege_mj.sim2real.gap.robustness`, with the same arguments and the task's
``n_pursuers`` set.

Writes ``reports/real/gap/SETTING_POLICY[_nN]/`` (gap.md, gap.json, gap.png) and
``reports/real/gap.md``, the success table.

    python benchmarks/real_gap.py [--episodes 50] [--team-sizes 4,5,6]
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
SCALED = "GRITSbot-X, evader scaled"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--episodes", default="50")
    parser.add_argument("--team-sizes", default="4,5,6", help="team_ppo's larger teams")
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
            SCALED: ["--params", str(fitted)],
        }
        for policy in POLICIES:
            for setting, extra in settings.items():
                folder = out / f"{folder_name(setting)}_{policy}"
                if setting == SCALED:
                    print(f"$ robustness {policy}, {setting}", flush=True)
                    result = by_function(policy, 3, extra, folder, args, scaled=True)
                    rows.append((policy, 3, setting, result))
                    continue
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
                rows.append((policy, 3, setting, result))
        for n in [int(x) for x in args.team_sizes.split(",") if x.strip()]:
            for setting, extra in settings.items():
                folder = out / f"{folder_name(setting)}_team_ppo_n{n}"
                print(f"$ robustness team_ppo, n_pursuers = {n}, {setting}", flush=True)
                result = by_function("team_ppo", n, extra, folder, args, setting == SCALED)
                rows.append(("team_ppo", n, setting, result))
    lines = [
        "# The shipped policies under the fitted GRITSbot-X physics (issue 28 item 7)\n\n",
        f"`python benchmarks/real_gap.py --episodes {args.episodes}`: success on the same seeded "
        "episodes (MuJoCo, friction 1, no latency; and the kinematic twin). 'fitted physics' is "
        "the [physics] of baselines/real/gritsbot_x.toml on the paper's UGV; 'GRITSbot-X' adds "
        "its [vehicle] (geometry and 0.2 m/s envelope); 'evader scaled' also scales the evader's "
        "speeds by 0.2 / 0.5 (cruise 0.06 m/s, flee 0.12 m/s).\n\n",
        "| policy | pursuers | setting | MuJoCo success | kinematic twin success |\n"
        "|---|---:|---|---:|---:|\n",
    ]
    for policy, n, setting, result in rows:
        by_backend = {row["backend"]: row for row in result["rows"]}
        cells = [f"{100 * by_backend[b]['success_rate']:.0f} %" for b in ("mujoco", "kinematic")]
        lines.append(f"| {policy} | {n} | {setting} | {cells[0]} | {cells[1]} |\n")
    (ROOT / "reports" / "real" / "gap.md").write_text("".join(lines))
    print("".join(lines))


def folder_name(setting: str) -> str:
    """A setting's folder: 'GRITSbot-X, evader scaled' -> GRITSbot_X_evader_scaled."""
    return setting.replace(",", "").replace(" ", "_").replace("-", "_")


def by_function(
    policy: str,
    n: int,
    extra: list[str],
    folder: Path,
    args: argparse.Namespace,
    scaled: bool = False,
) -> dict:
    """``siege-mj gap POLICY --frictions 1 --latencies 0 [--params FILE]`` at ``n`` pursuers:
    the CLI's own task (params applied as ``--params`` does) with ``n_pursuers = n``, and for
    the scaled setting the evader's speeds scaled to the vehicle's envelope."""
    import dataclasses

    from siege_mj.config import TaskConfig, VehicleSpec
    from siege_mj.sim2real.gap import robustness, write_gap_report

    task = TaskConfig()
    if extra:
        task = load_params_file(extra[1]).apply(task)
    task = dataclasses.replace(task, n_pursuers=n)
    if scaled:
        ratio = task.vehicle.max_speed_mps / VehicleSpec().max_speed_mps
        evader = dataclasses.replace(
            task.evader,
            cruise_speed_mps=task.evader.cruise_speed_mps * ratio,
            evade_speed_mps=task.evader.evade_speed_mps * ratio,
        )
        task = dataclasses.replace(task, evader=evader)
    gap_rows = robustness(policy, task, [1.0], [0.0], int(args.episodes), 0, progress=False)
    write_gap_report(folder, policy, gap_rows)
    return json.loads((folder / "gap.json").read_text())


if __name__ == "__main__":
    main()
