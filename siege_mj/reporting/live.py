"""A task played live, step by step, for ``siege-mj view`` (:mod:`siege_mj.reporting.studio` shows it).

:class:`LiveSession` owns one task and the policies to switch between, plays the episode one
control step at a time (the loop of :func:`siege_mj.evaluation.runner.run_episode`, so an episode
seen live is the episode ``siege-mj eval`` scores), and keeps what a viewer draws:

- a display model, the task's own MJCF (:func:`siege_mj.sim.scene.build_model`), whose state is
  the MuJoCo backend's ``qpos`` or, on the kinematic backend, the vehicles placed at the poses;
- the episode so far as an :class:`siege_mj.reporting.video.EpisodeRecording`, from which the
  trails, capture band, endpoint and polygon come (:func:`siege_mj.reporting.video.decorations`,
  as in the videos);
- a :class:`Panel`: time, status, each pursuer's distance and neighbour angle, and the tally of
  each policy's episodes.

:class:`Playback` plays a session at a fraction of real time with pause, single steps, restarts
and policy switches (the viewers' controls), and hands a viewer a :class:`LiveFrame` of what to
draw. Nothing here imports a viewer: both are tested without one.
"""

from __future__ import annotations

import contextlib
import dataclasses
import itertools
import math
import signal
import threading
import time
from collections.abc import Iterator, Sequence
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np

from siege_mj.reporting.video import (
    EpisodeRecorder,
    EpisodeRecording,
    Stroke,
    decorations,
    vehicle_label,
)

if TYPE_CHECKING:
    from siege_mj.config import TaskConfig
    from siege_mj.evaluation.policies import Policy

# At most this many decoration segments per frame: the web viewer streams at most 1024 extra
# geoms (mujoco.studio's state_payload.MAX_EXTRA_GEOMS), the classic viewer's user_scn holds
# 10,000.
MAX_SEGMENTS = 1024
# A stroke of width w (pixels of a 360-pixel frame, see video.Stroke) becomes a capsule of radius
# w x this: a 2-pixel trail is 8 mm wide beside 120 mm vehicles.
STROKE_RADIUS_M_PER_PX = 0.002
HOLD_S = 1.5  # by default an ended episode stays on screen this long before the next seed
MAX_CATCH_UP_S = 0.25  # after a stall, at most this much task time is played at once
CAMERA_ELEVATION_DEG = -75.0
COMMANDS = ("pause", "step", "restart", "new_episode", "policy", "speed")


@dataclasses.dataclass(frozen=True)
class PursuerRow:
    """One pursuer's line of the panel; ``*_ok`` is inside the band / the angle tolerance."""

    label: str
    distance_m: float
    distance_ok: bool
    neighbour: str
    angle_deg: float
    angle_ok: bool


@dataclasses.dataclass(frozen=True)
class Panel:
    """What the viewer's panel shows of the current step."""

    policies: tuple[str, ...]
    policy_index: int
    seed: int
    time_s: float
    status: str
    rows: tuple[PursuerRow, ...]
    tallies: tuple[tuple[int, int], ...]  # (captures, episodes) per policy, this session
    band: str
    backend: str
    done: bool


class LiveSession:
    """One task played step by step with one of ``policies`` (``(name, Policy)`` pairs).

    :meth:`reset` starts episode ``seed`` (the same start and evader as ``siege-mj eval --seed``),
    :meth:`step` plays one control step; switching policy restarts the same episode, so the
    policies are seen on identical starts.
    """

    def __init__(
        self,
        task_config: TaskConfig,
        backend: str,
        policies: Sequence[tuple[str, Policy]],
        seed: int = 0,
    ) -> None:
        from siege_mj.sim.scene import VehicleIndex, build_model, vehicle_colour
        from siege_mj.task.task import SiegeTask

        if not policies:
            raise ValueError("LiveSession needs at least one policy")
        self.task = SiegeTask(task_config, backend)
        self.policies = list(policies)
        self.policy_index = 0
        self.tallies = [[0, 0] for _ in self.policies]
        vehicles = tuple(self.task.vehicles)
        self.colours = [vehicle_colour(v) for v in vehicles]
        backend_model = getattr(self.task.backend, "model", None)
        # The MuJoCo backend shows its own model (wheels turning); the kinematic one the same MJCF.
        self.model = (
            backend_model
            if backend_model is not None
            else build_model(vehicles, vehicle=self.task.vehicle_spec)
        )
        self.data = mujoco.MjData(self.model)
        self._index = VehicleIndex.from_model(self.model, vehicles)
        self.seed = int(seed)
        self.reset(seed)

    # -- playing --
    @property
    def policy_name(self) -> str:
        return self.policies[self.policy_index][0]

    @property
    def done(self) -> bool:
        return self._record is not None

    def reset(self, seed: int | None = None) -> None:
        """Start episode ``seed`` (default: the current one again) with the current policy."""
        self.seed = self.seed if seed is None else int(seed)
        policy = self.policies[self.policy_index][1]
        policy.reset()
        self._observation, _ = self.task.reset(self.seed)
        self._recorder = EpisodeRecorder(self.task, self.policy_name, self.seed)
        self._recorder.snapshot()
        self._record: dict[str, Any] | None = None
        self._write_display()

    def new_episode(self) -> None:
        """The next seed's episode."""
        self.reset(self.seed + 1)

    def select_policy(self, index: int) -> None:
        """Switch to policy ``index`` (modulo their number) and restart the current episode."""
        self.policy_index = int(index) % len(self.policies)
        self.reset()

    def step(self) -> bool:
        """One control step; False (and nothing done) once the episode has ended."""
        from siege_mj.evaluation.runner import policy_commands
        from siege_mj.evaluation.statistics import episode_record

        if self.done:
            return False
        policy = self.policies[self.policy_index][1]
        result = self.task.step(policy_commands(self.task, policy, self._observation))
        self._observation = result.observation
        self._recorder.snapshot()
        if result.terminated or result.truncated:
            self._record = episode_record(result.info["episode"])
            tally = self.tallies[self.policy_index]
            tally[0] += self._record["outcome"] == "captured"
            tally[1] += 1
        self._write_display()
        return True

    def _write_display(self) -> None:
        data = getattr(self.task.backend, "data", None)
        if data is not None and data.qpos.shape == self.data.qpos.shape:
            self.data.qpos[:] = data.qpos
        else:
            self._index.set_poses(self.data, self.poses())
        mujoco.mj_forward(self.model, self.data)

    # -- what a viewer shows --
    def poses(self) -> np.ndarray:
        """(n + 1, 3) poses of the current step, pursuers then the target (the task's own)."""
        return self._recorder.poses[-1]

    def recording(self) -> EpisodeRecording:
        """The episode so far (its record's outcome is ``running`` until it ends)."""
        return self._recorder.recording(self._record or {"outcome": "running"})

    def strokes(self, max_segments: int, recording: EpisodeRecording | None = None) -> list[Stroke]:
        """Trails, band, endpoint and polygon of the current step, the trails thinned so that
        all of them together have at most about ``max_segments`` segments."""
        recording = recording or self.recording()
        k = recording.n_frames - 1
        fixed = 2 * 48 + 48 + 2 + recording.n_pursuers  # band, endpoint ring and cross, polygon
        per_trail = max(8, (max_segments - fixed) // len(self.colours))
        return decorations(recording, k, self.colours, trail_step=max(1, math.ceil(k / per_trail)))

    def view(self, recording: EpisodeRecording | None = None) -> tuple[float, float, float]:
        """(x, y, half extent) of a square around the start poses and the endpoint (a camera
        that shows the whole episode's ground from the start)."""
        recording = recording or self.recording()
        points = np.vstack([recording.poses[0, :, :2], recording.endpoint[None]])
        lo, hi = points.min(axis=0), points.max(axis=0)
        cx, cy = (lo + hi) / 2
        return float(cx), float(cy), float(max(0.6 * np.max(hi - lo), 1.0))

    def panel(self, recording: EpisodeRecording | None = None) -> Panel:
        """The panel of the current step."""
        recording = recording or self.recording()
        k = recording.n_frames - 1
        cap = recording.capture
        n = recording.n_pursuers
        ideal = 360.0 / n
        order = list(recording.order[k])
        rows = []
        for i in range(n):
            d = float(recording.distances_m[k, i])
            angle = float(recording.neighbour_angles_deg[k, i])
            j = order[(order.index(i) + 1) % n]
            rows.append(
                PursuerRow(
                    label=vehicle_label(recording.vehicles[i]),
                    distance_m=d,
                    distance_ok=cap.d_min_m < d < cap.d_max_m,
                    neighbour=vehicle_label(recording.vehicles[j]),
                    angle_deg=angle,
                    angle_ok=abs(angle - ideal) <= cap.angle_tol_deg,
                )
            )
        status = recording.outcome if self.done else recording.formation(k)
        return Panel(
            policies=tuple(name for name, _ in self.policies),
            policy_index=self.policy_index,
            seed=self.seed,
            time_s=float(recording.times_s[k]),
            status=status,
            rows=tuple(rows),
            tallies=tuple((c, e) for c, e in self.tallies),
            band=(
                f"band {cap.d_min_m:.3f}-{cap.d_max_m:.3f} m, "
                f"angles {ideal:.0f} ± {cap.angle_tol_deg:.0f}°"
            ),
            backend=self.task.backend_name,
            done=self.done,
        )


@dataclasses.dataclass(frozen=True)
class LiveFrame:
    """What a viewer draws of the step shown; ``view`` (x, y, half extent) re-aims the camera
    (set when an episode starts)."""

    panel: Panel
    strokes: tuple[Stroke, ...]
    paused: bool
    speed: float
    view: tuple[float, float, float] | None = None


class Playback:
    """Plays a :class:`LiveSession` at ``speed`` x real time, holding each ended episode
    ``hold_s`` seconds: :meth:`advance` plays the control steps that are due, :meth:`command`
    applies the viewers' controls, and :attr:`changed` says that :meth:`frame` has something new
    to show."""

    def __init__(
        self, session: LiveSession, speed: float = 1.0, paused: bool = False, hold_s: float = HOLD_S
    ) -> None:
        self.session = session
        self.speed = float(speed)
        self.paused = bool(paused)
        self.hold_s = float(hold_s)
        self.pending_steps = 0
        self.changed = True
        self._aim = True  # the camera is aimed when an episode starts
        self._budget_s = 0.0
        self._last = time.monotonic()
        self._ended_at: float | None = None

    def command(self, name: str, value: float = 0.0) -> None:
        """``pause`` (``value`` 1 pauses, 0 resumes), ``step`` (one control step), ``restart``
        (this episode again), ``new_episode`` (the next seed), ``policy`` (``value`` its index),
        ``speed`` (``value`` the factor of real time, 0.01-100)."""
        session = self.session
        if name == "pause":
            self.paused = bool(value)
        elif name == "step":
            self.pending_steps += 1
        elif name == "restart":
            session.reset()
        elif name == "new_episode":
            session.new_episode()
        elif name == "policy":
            session.select_policy(int(value))
        elif name == "speed":
            self.speed = min(max(float(value), 0.01), 100.0)
        else:
            raise ValueError(f"unknown viewer command {name!r}: expected one of {COMMANDS}")
        if name in ("restart", "new_episode", "policy"):
            self._aim, self._ended_at = True, None
        self.changed = True

    def advance(self, now: float) -> int:
        """Play the control steps due at wall time ``now`` (real time x speed; only single steps
        when paused); an ended episode is held ``hold_s``, then the next seed starts. Returns
        the number of steps played."""
        session = self.session
        elapsed, self._last = now - self._last, now
        if self.paused:
            self._budget_s = 0.0
        else:
            self._budget_s = min(self._budget_s + elapsed * self.speed, MAX_CATCH_UP_S * self.speed)
        dt = session.task.config.control_dt_s
        steps = 0
        # 1e-9: a budget summed from wall-clock increments falls short of dt by rounding
        while not session.done and (self.pending_steps or self._budget_s >= dt - 1e-9):
            if self.pending_steps:
                self.pending_steps -= 1
            else:
                self._budget_s -= dt
            session.step()
            steps += 1
        if session.done:
            self.pending_steps = 0
            if not self.paused and self._ended_at is None:
                self._ended_at = now
            elif not self.paused and now - self._ended_at >= self.hold_s:
                self.command("new_episode")
        self.changed |= steps > 0
        return steps

    def frame(self) -> LiveFrame:
        """The current step's :class:`LiveFrame` (clears :attr:`changed`)."""
        session = self.session
        recording = session.recording()  # one per frame: it is rebuilt from the whole episode
        view = session.view(recording) if self._aim else None
        self._aim = self.changed = False
        return LiveFrame(
            panel=session.panel(recording),
            strokes=tuple(session.strokes(MAX_SEGMENTS, recording)),
            paused=self.paused,
            speed=self.speed,
            view=view,
        )


def stroke_geoms(
    strokes: Sequence[Stroke], geoms: Sequence[mujoco.MjvGeom] | None = None
) -> list[mujoco.MjvGeom]:
    """One capsule per segment of every stroke, at most :data:`MAX_SEGMENTS`, written into
    ``geoms`` (e.g. a viewer's ``user_scn.geoms``) or into new ``MjvGeom`` objects."""
    out: list[mujoco.MjvGeom] = []
    limit = MAX_SEGMENTS if geoms is None else min(MAX_SEGMENTS, len(geoms))
    for stroke in strokes:
        points = np.vstack([stroke.points, stroke.points[:1]]) if stroke.closed else stroke.points
        rgba = np.asarray(stroke.rgba, dtype=np.float32)
        radius = stroke.width_px * STROKE_RADIUS_M_PER_PX
        for a, b in itertools.pairwise(points):
            if len(out) >= limit:
                return out
            geom = mujoco.MjvGeom() if geoms is None else geoms[len(out)]
            mujoco.mjv_initGeom(
                geom,
                mujoco.mjtGeom.mjGEOM_CAPSULE,
                np.zeros(3),
                np.zeros(3),
                np.eye(3).ravel(),
                rgba,
            )
            mujoco.mjv_connector(geom, mujoco.mjtGeom.mjGEOM_CAPSULE, radius, a, b)
            out.append(geom)
    return out


def aim_camera(
    camera: mujoco.MjvCamera, model: mujoco.MjModel, view: tuple[float, float, float]
) -> None:
    """Point a free camera at ``view`` (x, y, half extent), looking down at the ground."""
    x, y, half = view
    camera.type = mujoco.mjtCamera.mjCAMERA_FREE
    camera.lookat[:] = (x, y, 0.0)
    camera.distance = half / math.tan(math.radians(0.5 * float(model.vis.global_.fovy)))
    camera.azimuth, camera.elevation = 90.0, CAMERA_ELEVATION_DEG


@contextlib.contextmanager
def ctrl_c_as_flag() -> Iterator[threading.Event]:
    """Within the block, Ctrl-C (SIGINT) sets the event it yields instead of raising: a
    KeyboardInterrupt in the middle of a viewer's own calls left it half torn down (MuJoCo's
    viewer: GLXBadDrawable; Studio's web viewer: a shutdown that never finished). The block's loop
    watches the event; KeyboardInterrupt is raised once the block has closed its viewer. Outside
    the main thread (where signals cannot be caught) the event is only set by the caller."""
    interrupted = threading.Event()
    main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGINT, lambda *_: interrupted.set()) if main else None
    try:
        yield interrupted
    finally:
        if main:
            signal.signal(signal.SIGINT, previous)
    if interrupted.is_set():
        raise KeyboardInterrupt
