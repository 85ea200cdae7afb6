"""Reading and writing trajectory / command logs (docs/design.md section 2, "Log format").

A log is a CSV file with a header and one row per vehicle per time stamp, in SI units::

    t,vehicle,x,y,yaw,cmd_v,cmd_w
    0.0,pursuer0,0.1,0.2,0.0,0.3,0.0
    0.0,target,0.51,0.48,1.57,0.0,0.0

``t`` in s, ``x``/``y`` in m, ``yaw`` in rad, ``cmd_v`` in m/s, ``cmd_w`` in rad/s. A command file
has the same format. Columns may come in any order; rows of different vehicles may interleave and
need not share time stamps. Every malformed input raises :class:`LogFormatError` naming the file,
the 1-based line (header = line 1) and the column, never a silent NaN (NaN stands only for a
whole missing pose or command, below).

Sparse rows, as robots log poses and commands in separate streams: a row may leave all three pose
cells empty (a command was given, no pose measured) or both command cells empty (a pose was
measured, no new command); whitespace counts as empty. Some but not all cells of a group empty, or
all five empty, is an error. Here commands come at 2 Hz and poses at 4 Hz, with one command-only
row (t=1.0)::

    t,vehicle,x,y,yaw,cmd_v,cmd_w
    0.0,pursuer0,0.0,0.0,0.0,0.3,0.0
    0.25,pursuer0,0.07,0.0,0.0,,
    0.5,pursuer0,0.15,0.0,0.0,0.2,0.1
    0.75,pursuer0,0.2,0.0,0.02,,
    1.0,pursuer0,,,,0.0,0.0

Trackers and command loggers write separate streams, often with stamps in common: rows of one
vehicle at one time are merged into one when one gives the pose and the other the command (at
most one pose and one command per vehicle and time; two poses at one time are an error)::

    0.5,pursuer0,0.15,0.0,0.0,,
    0.5,pursuer0,,,,0.2,0.1

In a :class:`VehicleTrack` a missing group is a row of NaN (``has_pose`` / ``has_cmd`` say which
rows carry one). A command holds until the vehicle's next command: :attr:`VehicleTrack.held_cmd`
is the command in effect at every row, and rows before the vehicle's first command hold
``(0, 0)``, as the vehicle stands still until commanded. :func:`write_log` writes NaN cells
empty, so sparse logs round-trip.
"""

from __future__ import annotations

import csv
import math
import os
import re
import secrets
from collections.abc import Iterable
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from siege_mj.config import COORDINATE_LIMIT_M
from siege_mj.files import prepare_output
from siege_mj.sim.scene import TARGET, validate_vehicle_name

COLUMNS: tuple[str, ...] = ("t", "vehicle", "x", "y", "yaw", "cmd_v", "cmd_w")
"""The canonical header, in the order :func:`write_log` writes it."""

_POSE_COLUMNS = ("x", "y", "yaw")
_CMD_COLUMNS = ("cmd_v", "cmd_w")


class LogFormatError(ValueError):
    """A malformed log file; the message names the file and, where they apply, line and column."""

    def __init__(
        self,
        path: str | os.PathLike[str],
        message: str,
        *,
        line: int | None = None,
        column: str | None = None,
    ) -> None:
        self.path = os.fspath(path)
        self.line = line
        self.column = column
        where = self.path
        if line is not None:
            where += f" line {line}"
        if column is not None:
            where += f", column {column!r}" if line is not None else f" column {column!r}"
        super().__init__(f"{where}: {message}")


def _readonly(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


def _first_bad_row(bad: np.ndarray) -> int | None:
    """Index of the first True in ``bad`` (k,), None if there is none."""
    rows = np.flatnonzero(bad)
    return int(rows[0]) if rows.size else None


def _check_group(name: str, label: str, a: np.ndarray) -> np.ndarray:
    """``has`` (k,) of a pose or cmd array whose rows must be all finite or all NaN (no inf)."""
    row = _first_bad_row(np.isinf(a).any(axis=1))
    if row is not None:
        raise ValueError(f"track {name!r}: {label} row {row} contains inf")
    nan = np.isnan(a)
    missing = nan.all(axis=1)
    row = _first_bad_row(nan.any(axis=1) & ~missing)
    if row is not None:
        raise ValueError(
            f"track {name!r}: {label} row {row} is partly NaN (a row is all finite, or all NaN "
            "where the log has none)"
        )
    if missing.any():
        a[missing] = np.nan  # one NaN bit pattern, so that a write/read round trip is bit for bit
    return ~missing


@dataclass(frozen=True, eq=False)  # eq=False: element-wise array == has no single truth value
class VehicleTrack:
    """One vehicle's samples: ``t`` (k,), ``pose`` [x, y, yaw] (k, 3), ``cmd`` [v, w] (k, 2).

    The arrays are float64 copies and read-only, so a track can be shared without defensive copies.
    ``t`` must be finite, non-negative and strictly increasing (what :func:`read_log` accepts), so
    that whatever can be built can also be written and read back. A row of ``pose`` or ``cmd`` is
    all finite, or all NaN where the log has no pose or no command (a sparse row, module
    docstring); no row lacks both.
    """

    name: str
    t: np.ndarray
    pose: np.ndarray
    cmd: np.ndarray

    def __post_init__(self) -> None:
        validate_vehicle_name(self.name)
        t = np.array(self.t, dtype=np.float64)
        pose = np.array(self.pose, dtype=np.float64)
        cmd = np.array(self.cmd, dtype=np.float64)
        k = t.shape[0] if t.ndim == 1 else -1
        if k < 1 or pose.shape != (k, 3) or cmd.shape != (k, 2):
            raise ValueError(
                f"track {self.name!r}: expected t (k,), pose (k, 3), cmd (k, 2) with k >= 1, "
                f"got {t.shape}, {pose.shape}, {cmd.shape}"
            )
        row = _first_bad_row(~np.isfinite(t))
        if row is not None:
            raise ValueError(f"track {self.name!r}: t row {row} is NaN or inf")
        has_pose = _check_group(self.name, "pose", pose)
        has_cmd = _check_group(self.name, "cmd", cmd)
        row = _first_bad_row(~has_pose & ~has_cmd)
        if row is not None:
            raise ValueError(f"track {self.name!r}: row {row} has neither a pose nor a command")
        if t[0] < 0.0 or (k > 1 and not (np.diff(t) > 0.0).all()):
            raise ValueError(f"track {self.name!r}: t must be >= 0 and strictly increasing")
        object.__setattr__(self, "t", _readonly(t))
        object.__setattr__(self, "pose", _readonly(pose))
        object.__setattr__(self, "cmd", _readonly(cmd))

    def __len__(self) -> int:
        return int(self.t.shape[0])

    # cached_property writes the instance __dict__ directly, so it works on a frozen dataclass,
    # while assigning to the attribute still raises FrozenInstanceError.
    @cached_property
    def has_pose(self) -> np.ndarray:
        """(k,) bool, read-only: whether each row carries a pose."""
        return _readonly(~np.isnan(self.pose[:, 0]))

    @cached_property
    def has_cmd(self) -> np.ndarray:
        """(k,) bool, read-only: whether each row carries a command."""
        return _readonly(~np.isnan(self.cmd[:, 0]))

    @cached_property
    def held_cmd(self) -> np.ndarray:
        """(k, 2), read-only: the command in effect at each row, the latest given at or before it.

        Rows before the vehicle's first command hold (0, 0): it stands still until commanded. A
        track with a command on every row returns ``cmd`` itself.
        """
        has = self.has_cmd
        if has.all():
            return self.cmd
        last = np.maximum.accumulate(np.where(has, np.arange(len(has)), -1))
        held = np.where((last >= 0)[:, None], self.cmd[np.maximum(last, 0)], 0.0)
        return _readonly(held)


@dataclass(frozen=True, eq=False)
class TrajectoryLog:
    """The tracks of one log, keyed by vehicle name, in order of first appearance in the file."""

    tracks: dict[str, VehicleTrack]

    def __post_init__(self) -> None:
        tracks = dict(self.tracks)  # own copy: the caller's dict must not change a frozen log
        for key, track in tracks.items():
            if key != track.name:
                raise ValueError(f"track stored under {key!r} is named {track.name!r}")
        object.__setattr__(self, "tracks", tracks)

    @classmethod
    def from_tracks(cls, tracks: Iterable[VehicleTrack]) -> TrajectoryLog:
        """Log of ``tracks`` in the given order; duplicate names are a ValueError."""
        by_name: dict[str, VehicleTrack] = {}
        for track in tracks:
            if track.name in by_name:
                raise ValueError(f"duplicate track for vehicle {track.name!r}")
            by_name[track.name] = track
        return cls(by_name)

    @property
    def vehicles(self) -> tuple[str, ...]:
        """Vehicle names in order of first appearance."""
        return tuple(self.tracks)

    def track(self, name: str) -> VehicleTrack:
        """The track of vehicle ``name``; KeyError listing the known names otherwise."""
        try:
            return self.tracks[name]
        except KeyError:
            raise KeyError(
                f"no vehicle {name!r} in the log; known vehicles: {', '.join(self.tracks)}"
            ) from None


class _Rows:
    """Accumulates one vehicle's rows while reading, with the line of each for error messages."""

    __slots__ = ("cmd", "first_line", "last_line", "pose", "t")

    def __init__(self, line: int) -> None:
        self.first_line = line
        self.last_line = line
        self.t: list[float] = []
        self.pose: list[tuple[float, ...]] = []  # NaN rows where the row has none
        self.cmd: list[tuple[float, ...]] = []


# A decimal number as spreadsheets and loggers write it. float() also takes "1_0" (as 10),
# "nan", "infinity" and non-ASCII digits, none of which a log means.
_NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?", re.ASCII)
MAX_LOG_TIME_S = 3600.0
"""The latest time a log may hold: one hour, far beyond a session; t = 1e5 replayed for minutes."""


def _parse_float(path: str, text: str, line: int, column: str) -> float:
    stripped = text.strip()
    if not _NUMBER.fullmatch(stripped):
        problem = "is not finite" if _is_special(stripped) else "is not a number"
        raise LogFormatError(path, f"{text!r} {problem}", line=line, column=column)
    value = float(stripped)
    if not math.isfinite(value):  # "1e999"
        raise LogFormatError(path, f"{text!r} is not finite", line=line, column=column)
    if column == "yaw":  # any finite angle is one heading (it is wrapped)
        return value
    limit = MAX_LOG_TIME_S if column == "t" else COORDINATE_LIMIT_M
    if not abs(value) <= limit:
        unit = "s (one hour)" if column == "t" else "(m, m/s or rad/s)"
        raise LogFormatError(
            path, f"{text!r} is beyond +-{limit:g} {unit}", line=line, column=column
        )
    return value


_NO_POSE = (math.nan,) * 3
_NO_CMD = (math.nan,) * 2


def _parse_group(
    path: str,
    fields: list[str],
    col: dict[str, int],
    line: int,
    columns: tuple[str, ...],
    what: str,
) -> tuple[float, ...] | None:
    """The values of a row's pose or command cells, or None where all of them are empty."""
    texts = [fields[col[c]] for c in columns]
    empty = [not text.strip() for text in texts]
    if all(empty):
        return None
    if any(empty):
        first = columns[empty.index(True)]
        given = columns[empty.index(False)]
        raise LogFormatError(
            path,
            f"empty while {given!r} is given: {what} cells ({', '.join(columns)}) must be all "
            "given or all empty",
            line=line,
            column=first,
        )
    return tuple(_parse_float(path, text, line, c) for text, c in zip(texts, columns, strict=True))


def _is_special(text: str) -> bool:
    try:
        return not math.isfinite(float(text))
    except ValueError:
        return False


def _read_header(path: str, reader: csv.Reader) -> dict[str, int]:
    """Column name -> field index, after checking the header names exactly the canonical set."""
    expected = ",".join(COLUMNS)
    header = next(reader, None)
    if header is None:
        raise LogFormatError(path, f"empty file: expected the header {expected!r}")
    names = [f.strip() for f in header]  # tolerate "t, vehicle, ..." as typed by hand
    if not set(names) & set(COLUMNS):
        # A blank or data first line: say "no header" rather than list seven missing columns.
        raise LogFormatError(
            path, f"no header: expected {expected!r}, got {','.join(header)!r}", line=1
        )
    dupes = sorted({n for n in names if names.count(n) > 1})
    if dupes:
        raise LogFormatError(path, f"duplicate columns {dupes}", line=1)
    missing = [c for c in COLUMNS if c not in names]
    extra = [n for n in names if n not in COLUMNS]
    problems = []
    if missing:
        problems.append(f"missing required columns {missing}")
    if extra:
        # Unknown columns are errors so that a typo ("cmd_W") is not silently ignored.
        problems.append(f"unknown extra columns {extra}")
    if problems:
        raise LogFormatError(
            path, "; ".join(problems) + f" (expected exactly {list(COLUMNS)})", line=1
        )
    return {n: i for i, n in enumerate(names)}


def read_log(path: str | os.PathLike[str], *, min_rows_per_vehicle: int = 2) -> TrajectoryLog:
    """Read and validate a log file (format in the module docstring).

    ``min_rows_per_vehicle`` is the fewest rows a vehicle may have, pose-only and command-only
    rows included; 2 by default because one sample defines no motion. Raises :class:`LogFormatError` for any malformed content, and
    ``OSError`` if the file cannot be opened.
    """
    if min_rows_per_vehicle < 1:
        raise ValueError(f"min_rows_per_vehicle must be >= 1, got {min_rows_per_vehicle}")
    spath = os.fspath(path)
    rows: dict[str, _Rows] = {}
    blank_line: int | None = None  # first blank line seen; an error only if data follows it
    # utf-8-sig: spreadsheet exports often start with a BOM, which would corrupt the first name.
    with open(spath, newline="", encoding="utf-8-sig") as f:
        reader = csv.reader(f)
        try:
            col = _read_header(spath, reader)
            n_fields = len(col)
            next_line = reader.line_num + 1
            for fields in reader:
                # The row's first physical line (a quoted field may span several), as an editor
                # numbers it; csv's own line_num is the row's last line.
                line, next_line = next_line, reader.line_num + 1
                if len(fields) <= 1 and not "".join(fields).strip():
                    # Only a truly empty line; ",,,,,," is a row of empty (non-numeric) values.
                    blank_line = blank_line or line
                    continue
                if blank_line is not None:
                    raise LogFormatError(
                        spath,
                        "blank line inside the data (only trailing blank lines are allowed)",
                        line=blank_line,
                    )
                if len(fields) != n_fields:
                    raise LogFormatError(
                        spath, f"expected {n_fields} fields, got {len(fields)}", line=line
                    )
                name = fields[col["vehicle"]].strip()
                try:
                    validate_vehicle_name(name)
                except ValueError as e:
                    raise LogFormatError(spath, str(e), line=line, column="vehicle") from None
                t = _parse_float(spath, fields[col["t"]], line, "t")
                pose = _parse_group(spath, fields, col, line, _POSE_COLUMNS, "pose")
                cmd = _parse_group(spath, fields, col, line, _CMD_COLUMNS, "command")
                if pose is None and cmd is None:
                    raise LogFormatError(spath, "row has neither a pose nor a command", line=line)
                if t < 0.0:
                    raise LogFormatError(
                        spath, f"negative time {t!r} (times must be >= 0)", line=line, column="t"
                    )
                acc = rows.get(name)
                if acc is None:
                    acc = rows[name] = _Rows(line)
                elif t == acc.t[-1] and _merge_same_time(acc, pose, cmd):
                    acc.last_line = line
                    continue
                elif t <= acc.t[-1]:
                    what = "duplicates" if t == acc.t[-1] else "is before"
                    raise LogFormatError(
                        spath,
                        f"t={t!r} of vehicle {name!r} {what} its previous t={acc.t[-1]!r} "
                        f"(line {acc.last_line}); each vehicle's times must strictly increase"
                        + (
                            " (rows of one time may only split the pose and the command between "
                            "them, not both give the same one)"
                            if t == acc.t[-1]
                            else ""
                        ),
                        line=line,
                        column="t",
                    )
                acc.last_line = line
                acc.t.append(t)
                acc.pose.append(pose or _NO_POSE)
                acc.cmd.append(cmd or _NO_CMD)
        except UnicodeDecodeError as e:
            raise LogFormatError(spath, f"not UTF-8 text ({e.reason})") from None
        except csv.Error as e:
            raise LogFormatError(spath, f"malformed CSV: {e}", line=reader.line_num) from None
    if not rows:
        raise LogFormatError(spath, "no data rows after the header")
    for name, acc in rows.items():
        if len(acc.t) < min_rows_per_vehicle:
            raise LogFormatError(
                spath,
                f"vehicle {name!r} has {len(acc.t)} row(s): too short to form a trajectory "
                f"(need at least {min_rows_per_vehicle})",
                line=acc.first_line,
                column="vehicle",
            )
    return TrajectoryLog({n: VehicleTrack(n, a.t, a.pose, a.cmd) for n, a in rows.items()})


def _merge_same_time(
    acc: _Rows, pose: tuple[float, ...] | None, cmd: tuple[float, ...] | None
) -> bool:
    """Fold a row into the vehicle's previous one of the same time if it fills only that row's
    empty group (a pose row and a command row of one instant); False if both give one group."""
    has_pose = not math.isnan(acc.pose[-1][0])
    has_cmd = not math.isnan(acc.cmd[-1][0])
    if (pose is not None and has_pose) or (cmd is not None and has_cmd):
        return False
    if pose is not None:
        acc.pose[-1] = pose
    if cmd is not None:
        acc.cmd[-1] = cmd
    return True


def _vehicle_order(name: str) -> int:
    """Sort key: pursuers by index (pursuer2 before pursuer10), the target last."""
    return 1 << 62 if name == TARGET else int(name.removeprefix("pursuer"))


def write_log(
    path: str | os.PathLike[str], log_or_tracks: TrajectoryLog | Iterable[VehicleTrack]
) -> None:
    """Write tracks as a log file in the canonical column order, atomically.

    Rows are sorted by time, then pursuers by index, then the target. Floats are written with
    ``repr`` (shortest exact round-trip) and NaN cells (no pose, no command) empty, so
    ``read_log(write_log(x))`` reproduces the arrays bit for bit, sparse rows included. The parent directory is created; the file appears complete or not at all.
    """
    log = (
        log_or_tracks
        if isinstance(log_or_tracks, TrajectoryLog)
        else TrajectoryLog.from_tracks(log_or_tracks)
    )
    tracks = list(log.tracks.values())
    if not tracks:
        raise ValueError("no tracks to write: a log needs at least one vehicle")
    names = [tr.name for tr in tracks]
    which = np.concatenate([np.full(len(tr), i) for i, tr in enumerate(tracks)])
    t = np.concatenate([tr.t for tr in tracks])
    order = np.array([_vehicle_order(n) for n in names])[which]
    data = np.concatenate([np.column_stack([tr.pose, tr.cmd]) for tr in tracks])
    perm = np.lexsort((order, t))  # last key is primary: time, then vehicle order

    dest = prepare_output(path)
    # Temp file in the same directory so os.replace is an atomic rename on one filesystem;
    # os.open with mode 0o666 lets the umask decide permissions as for an ordinary new file.
    tmp = dest.with_name(f".{dest.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp")
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
    try:
        with os.fdopen(fd, "w", newline="", encoding="utf-8") as f:
            writer = csv.writer(f, lineterminator="\n")
            writer.writerow(COLUMNS)
            t_list, which_list, data_list = (
                t[perm].tolist(),
                which[perm].tolist(),
                data[perm].tolist(),
            )
            for ti, wi, values in zip(t_list, which_list, data_list, strict=True):
                # tolist() gives Python floats, whose repr is the shortest exact representation;
                # NaN (v != v) marks a missing pose or command, written as an empty cell.
                writer.writerow((repr(ti), names[wi], *("" if v != v else repr(v) for v in values)))
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, dest)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
