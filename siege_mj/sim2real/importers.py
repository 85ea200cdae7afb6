"""Importers: real robots' logs in their own formats, converted to the project's log (logio.py).

Each importer reads one source format and returns a :class:`~siege_mj.sim2real.logio.TrajectoryLog`
whose rows carry the tracker's poses and the commands given, one row per vehicle and time stamp:
a pose and a command of the same stamp share a row, the others are pose-only or command-only rows.
:data:`IMPORTERS` lists them by the name ``siege-mj import`` takes; a new format is one function
and one entry there.

What every importer does to the raw streams:

- **Clock.** Times are counted from the source's time origin (:attr:`ImportSummary.origin_s`,
  e.g. a Unix time) and rounded to microseconds, so that the streams' common stamps compare equal.
- **Repeats.** Of several samples of one stream at one stamp the last is kept (a command logger
  that writes twice in one millisecond meant the later one); :attr:`ImportSummary.repeats` counts
  the dropped ones.
- **Dropouts.** A missing pose is a command-only row, never an interpolated pose; a tracker that
  repeats its last pose bit for bit (it did not update) gives no pose for that row.
- **Yaw** is wrapped to [-pi, pi): trackers write it wrapped, and a wrapped difference is what
  every consumer takes.

Malformed input raises :class:`SourceFormatError`, one line naming the file and, where they apply,
the line and column (or the MATLAB variable).
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Callable
from pathlib import Path

import numpy as np

from siege_mj.geometry import wrap_angle
from siege_mj.sim2real.logio import MAX_LOG_TIME_S, LogFormatError, TrajectoryLog, VehicleTrack

TIME_DECIMALS = (
    6  # stamps rounded to 1 us: the sources stamp to 1 ms, Unix times carry 0.2 us noise
)
ROBOTARIUM_STEP_S = 0.033  # the Robotarium's fixed control step (its simulator's time_step too)


class SourceFormatError(LogFormatError):
    """A malformed source file of an importer: names the file, line or variable, and column."""


@dataclasses.dataclass(frozen=True)
class ImportSummary:
    """What an import did, for its report line: counts per stream and what was dropped."""

    source: str
    origin_s: float  # source time at the log's t = 0
    poses: int
    commands: int
    repeats: int  # same-stamp samples of one stream dropped (the last kept)
    stale_poses: int  # poses equal to the previous one bit for bit (tracker did not update)
    longest_pose_gap_s: float

    def line(self) -> str:
        """One human-readable line."""
        return (
            f"{self.poses} poses and {self.commands} commands from {self.source} (t = 0 at source "
            f"time {self.origin_s:.3f} s); dropped {self.repeats} repeated stamp(s) and "
            f"{self.stale_poses} stale pose(s); longest pose gap {self.longest_pose_gap_s:.2f} s"
        )


@dataclasses.dataclass(frozen=True)
class Stream:
    """One stream of timed samples: ``t`` (k,) source seconds, ``values`` (k, d)."""

    t: np.ndarray
    values: np.ndarray


def read_columns(path: str | os.PathLike[str], columns: tuple[str, ...]) -> Stream:
    """A whitespace-separated text file of numbers, ``#`` comments, one sample per line.

    ``columns`` names the fields, time first. Raises :class:`SourceFormatError` naming the line
    and column of the first bad field, or the file if it holds no samples.
    """
    spath = os.fspath(path)
    rows: list[list[float]] = []
    with open(spath, encoding="utf-8", errors="strict") as f:
        try:
            for number, text in enumerate(f, start=1):
                stripped = text.split("#", 1)[0].strip()
                if not stripped:
                    continue
                fields = stripped.split()
                if len(fields) != len(columns):
                    raise SourceFormatError(
                        spath,
                        f"expected {len(columns)} fields ({', '.join(columns)}), got {len(fields)}",
                        line=number,
                    )
                row = []
                for field, column in zip(fields, columns, strict=True):
                    try:
                        value = float(field)
                    except ValueError:
                        value = math.nan
                    if not math.isfinite(value):
                        raise SourceFormatError(
                            spath, f"{field!r} is not a finite number", line=number, column=column
                        )
                    row.append(value)
                rows.append(row)
        except UnicodeDecodeError as e:
            raise SourceFormatError(spath, f"not a text file ({e.reason})") from None
    if not rows:
        raise SourceFormatError(spath, f"no samples (expected lines of {', '.join(columns)})")
    data = np.array(rows)
    return Stream(data[:, 0], data[:, 1:])


def _last_of_each_stamp(stream: Stream, path: str, column: str = "time") -> tuple[Stream, int]:
    """``stream`` with stamps rounded, the last sample of each stamp kept; raises if time goes back."""
    t = np.round(stream.t, TIME_DECIMALS)
    back = np.flatnonzero(np.diff(t) < 0)
    if back.size:
        i = int(back[0]) + 1
        raise SourceFormatError(
            path,
            f"sample {i + 1} (time {t[i]!r}) is before sample {i} ({t[i - 1]!r}): a stream's "
            "times must not decrease",
            column=column,
        )
    keep = np.append(np.diff(t) > 0, True)
    return Stream(t[keep], stream.values[keep]), int((~keep).sum())


def merge_streams(
    name: str,
    poses: Stream,
    commands: Stream,
    origin_s: float,
    start_s: float = 0.0,
    duration_s: float | None = None,
) -> VehicleTrack:
    """One vehicle's track from a pose stream (x, y, yaw) and a command stream (v, w).

    Times become ``t - origin_s - start_s``; samples before 0 or after ``duration_s`` are dropped,
    except that the command in effect at 0 is kept, at 0, so that the track starts commanded as the
    robot was. Stamps the streams share become one row.
    """
    tp = np.round(poses.t - origin_s - start_s, TIME_DECIMALS)
    tc = np.round(commands.t - origin_s - start_s, TIME_DECIMALS)
    end = math.inf if duration_s is None else duration_s + 1e-9
    in_p = (tp >= 0) & (tp <= end)
    in_c = (tc >= 0) & (tc <= end)
    before = np.flatnonzero(tc < 0)
    cmd_t, cmd_v = tc[in_c], commands.values[in_c]
    if before.size and not (cmd_t.size and cmd_t[0] == 0.0):
        cmd_t = np.concatenate([[0.0], cmd_t])
        cmd_v = np.concatenate([commands.values[before[-1]][None], cmd_v])
    pose_t, pose_v = tp[in_p], poses.values[in_p]
    t = np.union1d(pose_t, cmd_t)
    if t.size == 0:
        raise ValueError(f"{name}: no samples in the chosen window")
    if t[-1] > MAX_LOG_TIME_S:
        raise ValueError(
            f"{name}: the window spans {t[-1]:.0f} s, beyond a log's {MAX_LOG_TIME_S:g} s: pass "
            "--duration-s"
        )
    pose = np.full((t.size, 3), np.nan)
    cmd = np.full((t.size, 2), np.nan)
    pose[np.searchsorted(t, pose_t)] = np.column_stack([pose_v[:, :2], wrap_angle(pose_v[:, 2])])
    cmd[np.searchsorted(t, cmd_t)] = cmd_v
    return VehicleTrack(name, t, pose, cmd)


def _longest_gap(track: VehicleTrack) -> float:
    t = track.t[track.has_pose]
    return float(np.max(np.diff(t))) if t.size > 1 else 0.0


def import_mrclam(
    directory: str | os.PathLike[str],
    robot: int,
    start_s: float = 0.0,
    duration_s: float | None = None,
    name: str = "pursuer0",
) -> tuple[TrajectoryLog, ImportSummary]:
    """One robot of an MRCLAM dataset (UTIAS, Leung et al., IJRR 2011) as a log.

    ``directory`` holds ``Robot{robot}_Odometry.dat`` (time, commanded forward and angular
    velocity) and ``Robot{robot}_Groundtruth.dat`` (time, Vicon x, y, orientation), on one clock.
    ``t = 0`` is the earlier of the two streams' first stamps plus ``start_s``; ``duration_s``
    (default: to the end) cuts the window.
    """
    folder = Path(directory)
    if not folder.is_dir():
        raise FileNotFoundError(2, "not a directory (expected an MRCLAM dataset folder)", folder)
    odometry = folder / f"Robot{robot}_Odometry.dat"
    truth = folder / f"Robot{robot}_Groundtruth.dat"
    for path in (odometry, truth):
        if not path.is_file():
            found = sorted(p.name for p in folder.glob("Robot*_*.dat"))
            raise FileNotFoundError(
                2,
                f"no such file (robot {robot}; the folder holds {', '.join(found) or 'no Robot*_*.dat'})",
                path,
            )
    commands, repeats_c = _last_of_each_stamp(
        read_columns(odometry, ("time", "forward_velocity", "angular_velocity")), str(odometry)
    )
    poses, repeats_p = _last_of_each_stamp(
        read_columns(truth, ("time", "x", "y", "orientation")), str(truth)
    )
    origin = float(min(commands.t[0], poses.t[0]))
    track = merge_streams(name, poses, commands, origin, start_s, duration_s)
    summary = ImportSummary(
        f"{truth.name} and {odometry.name}",
        origin + start_s,
        int(track.has_pose.sum()),
        int(track.has_cmd.sum()),
        repeats_c + repeats_p,
        0,
        _longest_gap(track),
    )
    return TrajectoryLog.from_tracks([track]), summary


def _mat_variable(data: dict, name: str, path: str, rows: int) -> np.ndarray:
    if name not in data:
        found = sorted(k for k in data if not k.startswith("__"))
        raise SourceFormatError(
            path, f"no variable {name!r} (the file holds {', '.join(found) or 'none'})"
        )
    value = np.asarray(data[name])
    if value.ndim == 2:  # [3 x T]: one robot, saved without the robot axis
        value = value[:, None, :]
    if value.ndim != 3 or value.shape[0] != rows or value.dtype.kind not in "iuf":
        raise SourceFormatError(
            path,
            f"variable {name!r} is {value.dtype} {list(value.shape)}: expected numbers "
            f"[{rows} x robots x steps]",
        )
    bad = np.argwhere(~np.isfinite(value))
    if bad.size:
        row, robot, step = (int(i) for i in bad[0])
        raise SourceFormatError(
            path, f"variable {name!r} ({row + 1}, {robot + 1}, {step + 1}) is not finite"
        )
    return value.astype(np.float64)


def import_robotarium(
    path: str | os.PathLike[str],
    robots: list[int] | None = None,
    step_s: float = ROBOTARIUM_STEP_S,
) -> tuple[TrajectoryLog, ImportSummary]:
    """Robots of a Robotarium MATLAB recording (``pose_data`` [3 x N x T] x, y, theta and
    ``input_data`` [2 x N x T] commanded v, w, as the Robotarium's MATLAB API examples save them).

    Step k is at ``t = k * step_s``: the scripts run at the Robotarium's fixed step, and their saved
    ``time`` is not the step's. The loop sets step k's command, then reads the pose, then steps, so
    row k holds the pose before command k acts. Robots are 1-based ``robots`` (default: all) and
    become ``pursuer0``, ``pursuer1``, ... in that order. A pose equal to the previous one bit for
    bit is the tracker not updating: that row has no pose.
    """
    import scipy.io  # dm-control's dependency; imported here, so other commands do not load it

    spath = os.fspath(path)
    if not (math.isfinite(step_s) and 0.0 < step_s <= 1.0):
        raise ValueError(f"--step-s must be in (0, 1] s, got {step_s!r}")
    try:
        data = scipy.io.loadmat(spath)
    except (ValueError, NotImplementedError, TypeError, scipy.io.matlab.MatReadError) as e:
        raise SourceFormatError(spath, f"not a MATLAB v5 .mat file scipy can read ({e})") from None
    pose = _mat_variable(data, "pose_data", spath, 3)
    command = _mat_variable(data, "input_data", spath, 2)
    if pose.shape[1:] != command.shape[1:]:
        raise SourceFormatError(
            spath,
            f"pose_data is [3 x {pose.shape[1]} x {pose.shape[2]}] but input_data is "
            f"[2 x {command.shape[1]} x {command.shape[2]}]: expected the same robots and steps",
        )
    n_robots, steps = pose.shape[1:]
    chosen = list(range(1, n_robots + 1)) if robots is None else robots
    for k in chosen:
        if not 1 <= k <= n_robots:
            raise ValueError(f"--robot {k}: {Path(spath).name} holds robots 1..{n_robots}")
    t = np.arange(steps) * step_s
    tracks, stale = [], 0
    for i, k in enumerate(chosen):
        xyt = pose[:, k - 1].T.copy()
        same = np.r_[False, (np.diff(xyt, axis=0) == 0).all(axis=1)]
        stale += int(same.sum())
        xyt[same] = np.nan
        xyt[~same, 2] = wrap_angle(xyt[~same, 2])
        tracks.append(VehicleTrack(f"pursuer{i}", t, xyt, command[:, k - 1].T))
    gap = max(_longest_gap(track) for track in tracks)
    summary = ImportSummary(
        f"{Path(spath).name} robot(s) {','.join(map(str, chosen))}",
        0.0,
        sum(int(tr.has_pose.sum()) for tr in tracks),
        sum(int(tr.has_cmd.sum()) for tr in tracks),
        0,
        stale,
        gap,
    )
    return TrajectoryLog.from_tracks(tracks), summary


IMPORTERS: dict[str, Callable[..., tuple[TrajectoryLog, ImportSummary]]] = {
    "mrclam": import_mrclam,
    "robotarium": import_robotarium,
}
"""Source format name -> importer; ``siege-mj import FORMAT`` runs one."""
