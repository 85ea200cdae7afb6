"""Headless video of siege episodes (what ``siege-mj render`` writes: :func:`render_video`).

An episode is first *recorded* (:func:`record_episode`: poses, MuJoCo state, capture geometry per
control step, exactly the loop of :func:`siege_mj.evaluation.runner.run_episode`), then *drawn*
(:class:`SceneRenderer`) with MuJoCo's off-screen ``Renderer``:

- a top-down free camera placed on the group's centroid every frame, with a zoom that keeps every
  vehicle in view (smoothed over the whole episode, so the view does not jitter);
- trajectory trails, the pursuers' capture polygon (pursuers joined in bearing order around the
  target: grey while forming, amber when the angles hold, green when captured), the capture band
  ``d_min..d_max`` around the target and the target's endpoint, all drawn as line geoms added to
  ``renderer.scene`` after ``update_scene``;
- an overlay (PIL) with the time, each pursuer's distance to the target and neighbour angle
  (green inside the band / tolerance), the episode's status and vehicle labels.

Both backends render the same way: a MuJoCo episode replays its full ``qpos``; a kinematic one
places the vehicles of a fresh scene at the recorded poses (as :class:`siege_mj.sim.rendering.PoseRenderer`
does). :func:`render_grid` puts several policies side by side on the same episode (same seed);
episodes that end earlier hold their last frame. Videos are mp4 (H.264) through mediapy with the
ffmpeg binary of imageio-ffmpeg.

OpenGL: EGL is the default platform (``siege_mj/__init__.py``). When no context can be made, the
error names ``MUJOCO_GL``; on the command line, an EGL failure re-runs the command once with
``MUJOCO_GL=osmesa`` when the OSMesa library is installed.

Heavy modules (mujoco, PIL, mediapy, the task) are imported inside functions, so that
``siege-mj --help`` stays fast.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import os
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from siege_mj.files import prepare_output

if TYPE_CHECKING:
    from siege_mj.config import CaptureConfig, TaskConfig, VehicleSpec
    from siege_mj.evaluation.policies import Policy
    from siege_mj.task.task import SiegeTask

DEFAULT_SIZE = (480, 360)  # width, height
DEFAULT_FPS = 10
GRID_GAP_PX = 2
GL_FALLBACK_ENV = "SIEGE_MJ_GL_FALLBACK"  # set on the re-run with OSMesa, so it happens once

POLYGON_FORMING = (0.30, 0.30, 0.30, 0.85)
POLYGON_ENCIRCLED = (1.00, 0.70, 0.00, 1.0)
POLYGON_CAPTURED = (0.10, 0.75, 0.25, 1.0)
BAND_RGBA = (0.84, 0.15, 0.16, 0.55)
ENDPOINT_RGBA = (0.84, 0.15, 0.16, 0.9)


class VideoError(ValueError):
    """Bad video parameters (size, frame count, output path); the message says which."""


# H.264 in an MP4 container is what write_video asks ffmpeg for; another suffix made ffmpeg fail
# with a traceback (".txt") or pick another container.
VIDEO_SUFFIXES = (".mp4",)


# -- recording -------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class EpisodeRecording:
    """One played episode, control step by control step (index 0 = the start, after reset).

    ``poses`` are in ``vehicles`` order (pursuers, then the target). ``qpos`` is the MuJoCo state
    (MuJoCo backend only). Angles are degrees; ``order`` is the pursuers' bearing order around T.
    """

    policy: str
    backend: str
    seed: int
    vehicles: tuple[str, ...]
    times_s: np.ndarray  # (T+1,)
    poses: np.ndarray  # (T+1, n+1, 3)
    qpos: np.ndarray | None  # (T+1, nq)
    distances_m: np.ndarray  # (T+1, n)
    neighbour_angles_deg: np.ndarray  # (T+1, n)
    order: np.ndarray  # (T+1, n)
    encircled: np.ndarray  # (T+1,) bool
    captured_now: np.ndarray  # (T+1,) bool
    endpoint: np.ndarray  # (2,)
    capture: CaptureConfig
    record: dict[
        str, Any
    ]  # the Eval JSON's per-episode record (siege_mj.evaluation.statistics.episode_record)
    vehicle: VehicleSpec | None = None  # the task's vehicle (None: the default VehicleSpec)

    @property
    def n_pursuers(self) -> int:
        return len(self.vehicles) - 1

    @property
    def n_frames(self) -> int:
        return len(self.times_s)

    @property
    def outcome(self) -> str:
        return str(self.record["outcome"])

    def status(self, k: int) -> str:
        """What is happening at frame ``k``: the outcome on the last frame, else the formation."""
        return self.outcome if k >= self.n_frames - 1 else self.formation(k)

    def formation(self, k: int) -> str:
        """The pursuers' formation at frame ``k``."""
        if self.captured_now[k]:
            return "in capture region"
        return "encircled" if self.encircled[k] else "forming"


class EpisodeRecorder:
    """Collects an :class:`EpisodeRecording` of ``task``'s current episode, one :meth:`snapshot`
    per control step (after the reset and after every step)."""

    def __init__(self, task: SiegeTask, policy_name: str = "policy", seed: int = 0) -> None:
        self.task, self.policy_name, self.seed = task, policy_name, int(seed)
        self._data = getattr(task.backend, "data", None)
        self.times: list[float] = []
        self.poses: list[np.ndarray] = []
        self.qpos: list[np.ndarray] = []
        self.geometries: list[Any] = []

    def snapshot(self) -> None:
        from siege_mj.task import capture

        s = self.task.state()
        self.times.append(s.time_s)
        self.poses.append(np.vstack([s.pursuer_poses, s.target_pose[None]]))
        if self._data is not None:
            self.qpos.append(self._data.qpos.copy())
        self.geometries.append(capture.geometry(s.target_pose[:2], s.pursuer_poses[:, :2]))

    def recording(self, record: dict[str, Any]) -> EpisodeRecording:
        """The steps snapshotted so far; ``record`` is the Eval JSON's per-episode record (at
        least its ``outcome``)."""
        task, geometries = self.task, self.geometries
        cap = task.config.capture
        assert task.scenario is not None
        return EpisodeRecording(
            policy=self.policy_name,
            backend=task.backend_name,
            seed=self.seed,
            vehicles=tuple(task.vehicles),
            times_s=np.array(self.times),
            poses=np.array(self.poses),
            qpos=np.array(self.qpos) if self.qpos else None,
            distances_m=np.array([g.distances for g in geometries]),
            neighbour_angles_deg=np.degrees([g.neighbour_angles for g in geometries]),
            order=np.array([np.argsort(g.bearings, kind="stable") for g in geometries]),
            encircled=np.array([g.encircled(cap.angle_tol_deg) for g in geometries]),
            captured_now=np.array(
                [g.captured(cap.d_min_m, cap.d_max_m, cap.angle_tol_deg) for g in geometries]
            ),
            endpoint=np.array(task.scenario.endpoint, dtype=float),
            capture=cap,
            record=record,
            vehicle=task.vehicle_spec,
        )


def record_episode(
    task: SiegeTask, policy: Policy, seed: int, policy_name: str = "policy"
) -> EpisodeRecording:
    """Play episode ``seed`` like :func:`siege_mj.evaluation.runner.run_episode`, recording every step."""
    from siege_mj.evaluation.runner import run_episode
    from siege_mj.evaluation.statistics import episode_record

    recorder = EpisodeRecorder(task, policy_name, seed)
    metrics = run_episode(task, policy, seed, on_step=recorder.snapshot)
    return recorder.recording(episode_record(metrics))


PolicySpec = str | tuple[str, Any]  # a name for resolve_policy, or (name, Policy)


def record_policies(
    policies: Sequence[PolicySpec],
    seed: int,
    task_config: TaskConfig | None = None,
    backend: str = "mujoco",
    trust: bool = False,
) -> list[EpisodeRecording]:
    """Record episode ``seed`` of every policy on one task (identical start and physics).

    ``trust``: let :func:`resolve_policy` load the SB3 zips named in ``policies``.
    """
    from siege_mj.config import TaskConfig
    from siege_mj.evaluation.policies import resolve_policy
    from siege_mj.reporting.report import policy_label
    from siege_mj.task.task import SiegeTask

    task_config = task_config or TaskConfig(scenarios="paper")
    resolved = []
    for spec in policies:  # resolve all first: an unknown name fails before any episode runs
        name, policy = spec if isinstance(spec, tuple) else (spec, None)
        if policy is None:
            policy = resolve_policy(name, task_config, trust=trust)
            name = policy_label(name)
        resolved.append((name, policy))
    task = SiegeTask(task_config, backend)
    return [record_episode(task, policy, seed, name) for name, policy in resolved]


# -- decorations -----------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Stroke:
    """A polyline drawn over the scene: (k, 3) points at one height, a colour and a width in
    pixels of a 360-pixel-high frame (the video scales it; the live viewer turns it to metres)."""

    points: np.ndarray
    rgba: tuple[float, ...]
    width_px: float
    closed: bool = False


def decorations(
    recording: EpisodeRecording, k: int, colours: Sequence[Sequence[float]], trail_step: int = 1
) -> list[Stroke]:
    """What frame ``k`` draws over the vehicles: every vehicle's trail so far (every
    ``trail_step``-th pose, and the current one), the capture band around the target, the target's
    endpoint, and the capture polygon (pursuers in bearing order around T) coloured by state."""

    def at(z: float, points: np.ndarray) -> np.ndarray:
        return np.c_[points, np.full(len(points), z)]

    strokes = []
    for i, colour in enumerate(colours):
        path = recording.poses[: k + 1 : trail_step, i, :2]
        if k % trail_step:
            path = np.vstack([path, recording.poses[k, i, :2]])
        if len(path) >= 2:
            strokes.append(Stroke(at(0.003, path), (*colour, 0.9), 2.0))
    target = recording.poses[k, -1, :2]
    phi = np.linspace(0.0, 2 * np.pi, 49)[:-1]
    ring = np.c_[np.cos(phi), np.sin(phi)]
    for radius in (recording.capture.d_min_m, recording.capture.d_max_m):
        strokes.append(Stroke(at(0.004, target + radius * ring), BAND_RGBA, 1.0, closed=True))
    end = recording.endpoint
    strokes.append(Stroke(at(0.004, end + 0.1 * ring), ENDPOINT_RGBA, 2.0, closed=True))
    for dx, dy in ((1, 1), (1, -1)):
        d = 0.06 * np.array([dx, dy])
        strokes.append(Stroke(at(0.004, np.array([end - d, end + d])), ENDPOINT_RGBA, 2.0))
    if recording.captured_now[k]:
        rgba = POLYGON_CAPTURED
    elif recording.encircled[k]:
        rgba = POLYGON_ENCIRCLED
    else:
        rgba = POLYGON_FORMING
    corners = recording.poses[k, recording.order[k], :2]
    strokes.append(Stroke(at(0.006, corners), rgba, 3.0, closed=True))
    return strokes


# -- camera ----------------------------------------------------------------------------------


def _running(values: np.ndarray, half_window: int, reduce: Any) -> np.ndarray:
    padded = np.pad(values, (half_window, half_window), mode="edge")
    windows = np.lib.stride_tricks.sliding_window_view(padded, 2 * half_window + 1)
    return reduce(windows, axis=-1)


def camera_track(
    recording: EpisodeRecording,
    aspect: float,
    margin_m: float = 0.3,
    min_half_height_m: float = 0.55,
    smooth_steps: int = 8,
    top_reserved: float = 0.0,
) -> np.ndarray:
    """(frames, 3) [centre x, centre y, half view height] keeping every vehicle in view.

    ``top_reserved`` is the fraction of the image height kept free at the top (under the
    overlay panel): the vehicles are framed in the part below it.

    The centre is the vehicles' centroid, smoothed over ±``smooth_steps``; the half height is the
    largest extent around that centre plus ``margin_m``, widened by a running maximum and then
    averaged over the same window (a moving average of a running maximum of at least the same
    width never drops below the raw need, so no vehicle leaves the view).
    """
    xy = recording.poses[:, :, :2]
    centre = xy.mean(axis=1)
    w = max(0, min(smooth_steps, (len(centre) - 1) // 2))
    if w:
        centre = np.stack([_running(centre[:, i], w, np.mean) for i in range(2)], axis=1)
    offset = np.abs(xy - centre[:, None, :])
    need = np.maximum(offset[..., 1], offset[..., 0] / aspect).max(axis=1) + margin_m
    need = np.maximum(need, min_half_height_m)
    if w:
        need = _running(_running(need, w, np.max), w, np.mean)
    if not 0.0 <= top_reserved < 0.8:
        raise ValueError(f"top_reserved must be in [0, 0.8), got {top_reserved}")
    half = need / (1.0 - top_reserved)
    return np.c_[centre[:, 0], centre[:, 1] + top_reserved * half, half]


# -- drawing ---------------------------------------------------------------------------------


def gl_platform() -> str:
    """The OpenGL platform MuJoCo chose when it was imported (``MUJOCO_GL`` at that time)."""
    try:
        from mujoco.rendering.classic import gl_context

        chosen = getattr(gl_context, "_MUJOCO_GL", None)
    except ImportError:
        chosen = None
    if chosen is None:
        chosen = os.environ.get("MUJOCO_GL", "")
    return chosen or "<unset: glfw>"


def open_renderer(model: Any, height: int, width: int) -> Any:
    """:func:`siege_mj.sim.rendering.make_renderer`, explaining a platform chosen by import order."""
    from siege_mj.sim.rendering import RenderingUnavailableError, make_renderer

    try:
        return make_renderer(model, height, width)
    except RenderingUnavailableError as err:
        chosen, now = gl_platform(), os.environ.get("MUJOCO_GL", "<unset>")
        if chosen.lower() != now.lower():
            raise RenderingUnavailableError(
                f"{err} Note: MuJoCo picked its OpenGL platform when it was first imported, when "
                f"MUJOCO_GL was {chosen!r} (it is {now!r} now): set MUJOCO_GL in the environment, "
                "or import siege_mj before mujoco."
            ) from err
        raise


def _font_file() -> str | None:
    """DejaVu Sans Mono from matplotlib's data (it has θ and °), if matplotlib is installed."""
    import importlib.util

    spec = importlib.util.find_spec("matplotlib")
    if spec is None or not spec.submodule_search_locations:
        return None
    path = (
        Path(next(iter(spec.submodule_search_locations))) / "mpl-data/fonts/ttf/DejaVuSansMono.ttf"
    )
    return str(path) if path.is_file() else None


def _load_font(size: int) -> tuple[Any, bool]:
    """(font, has_greek): DejaVu Sans Mono, else PIL's default font (ASCII only)."""
    from PIL import ImageFont

    path = _font_file()
    if path is not None:
        try:
            return ImageFont.truetype(path, size), True
        except OSError:
            pass
    try:
        return ImageFont.load_default(size=size), False
    except (TypeError, OSError, ImportError):  # no FreeType: PIL's small bitmap font
        return ImageFont.load_default(), False


def _rgb255(colour: Sequence[float]) -> tuple[int, int, int]:
    return tuple(round(255 * c) for c in colour[:3])  # type: ignore[return-value]


def vehicle_label(name: str) -> str:
    """Short label: ``P1``.. for pursuer0.., ``T`` for the target (the paper's numbering)."""
    return "T" if name == "target" else f"P{int(name.removeprefix('pursuer')) + 1}"


class SceneRenderer:
    """Draws frames of :class:`EpisodeRecording` objects (any backend) at one size.

    One MuJoCo model and GL context, reused across recordings with the same vehicles.
    """

    def __init__(
        self,
        vehicles: Sequence[str],
        width: int = DEFAULT_SIZE[0],
        height: int = DEFAULT_SIZE[1],
        vehicle_spec: VehicleSpec | None = None,
    ) -> None:
        import mujoco

        from siege_mj.sim.scene import VehicleIndex, build_model, vehicle_colour

        check_size(width, height)
        self.vehicles = tuple(vehicles)
        self.width, self.height = int(width), int(height)
        model = build_model(self.vehicles, vehicle=vehicle_spec)
        vis = model.vis.global_
        self.model = model
        self.data = mujoco.MjData(model)
        self.index = VehicleIndex.from_model(model, self.vehicles)
        self.renderer = open_renderer(model, self.height, self.width)
        # Shadow maps cost half the frame time on llvmpipe and speckle the floor; top-down needs none.
        self.renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self.camera.azimuth, self.camera.elevation = 90.0, -90.0  # x to the right, y up
        self.fovy_deg = float(vis.fovy)
        self.colours = [vehicle_colour(v) for v in self.vehicles]
        self.font, self.unicode_text = _load_font(max(10, round(self.height / 27)))
        self.small_font, _ = _load_font(max(9, round(self.height / 33)))
        self._mujoco = mujoco

    def close(self) -> None:
        self.renderer.close()

    def __enter__(self) -> SceneRenderer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- state and camera --
    def _set_state(self, recording: EpisodeRecording, k: int) -> None:
        mj = self._mujoco
        if recording.qpos is not None and recording.qpos.shape[1] == self.model.nq:
            self.data.qpos[:] = recording.qpos[k]
        else:  # kinematic: place the free joints at the poses (wheels do not turn)
            self.index.set_poses(self.data, recording.poses[k])
        mj.mj_forward(self.model, self.data)

    def _line_height(self) -> int:
        return round(getattr(self.font, "size", 10) * 1.25)

    def _pad(self) -> int:
        return max(3, round(self.height / 90))

    def panel_fraction(self, n_pursuers: int) -> float:
        """Fraction of the height the data panel covers (2 + n text rows)."""
        return min(0.6, ((n_pursuers + 2) * self._line_height() + 3 * self._pad()) / self.height)

    def _focal_px(self) -> float:
        return 0.5 * self.height / math.tan(math.radians(0.5 * self.fovy_deg))

    def project(
        self, view: Sequence[float], x: float, y: float, z: float = 0.0
    ) -> tuple[float, float]:
        """Pixel (column, row) of world point (x, y, z) for the view [cx, cy, half height]."""
        cx, cy, half_h = view
        distance = half_h / math.tan(math.radians(0.5 * self.fovy_deg))
        scale = self._focal_px() / max(distance - z, 1e-6)
        return 0.5 * self.width + (x - cx) * scale, 0.5 * self.height - (y - cy) * scale

    # -- scene decorations --
    def _line(
        self, a: Sequence[float], b: Sequence[float], rgba: Sequence[float], width: float
    ) -> None:
        mj, scene = self._mujoco, self.renderer.scene
        if scene.ngeom >= scene.maxgeom:
            return
        geom = scene.geoms[scene.ngeom]
        mj.mjv_initGeom(
            geom,
            mj.mjtGeom.mjGEOM_LINE,
            np.zeros(3),
            np.zeros(3),
            np.eye(3).ravel(),
            np.asarray(rgba, dtype=np.float32),
        )
        mj.mjv_connector(
            geom, mj.mjtGeom.mjGEOM_LINE, width, np.asarray(a, float), np.asarray(b, float)
        )
        scene.ngeom += 1

    def _polyline(
        self,
        points: np.ndarray,
        z: float,
        rgba: Sequence[float],
        width: float,
        closed: bool = False,
    ) -> None:
        pts = np.c_[points, np.full(len(points), z)]
        if closed:
            pts = np.vstack([pts, pts[:1]])
        for a, b in itertools.pairwise(pts):
            self._line(a, b, rgba, width)

    def _decorate(self, recording: EpisodeRecording, k: int, trail_step: int) -> None:
        scale = self.height / 360.0
        for stroke in decorations(recording, k, self.colours, trail_step):
            self._polyline(
                stroke.points[:, :2],
                stroke.points[0, 2],
                stroke.rgba,
                stroke.width_px * scale,
                stroke.closed,
            )

    # -- overlay --
    def _overlay(
        self,
        image: np.ndarray,
        recording: EpisodeRecording,
        k: int,
        view: Sequence[float],
        title: str,
    ) -> np.ndarray:
        from PIL import Image, ImageDraw

        base = Image.fromarray(image).convert("RGBA")
        layer = Image.new("RGBA", base.size, (0, 0, 0, 0))
        draw = ImageDraw.Draw(layer)
        font, small = self.font, self.small_font
        # Vehicle labels beside the vehicles.
        for i, name in enumerate(self.vehicles):
            x, y = recording.poses[k, i, :2]
            col, row = self.project(view, x, y, 0.09)
            draw.text(
                (col + 0.022 * self.height, row - 0.05 * self.height),
                vehicle_label(name),
                font=small,
                fill=(255, 255, 255, 255),
                stroke_width=2,
                stroke_fill=(0, 0, 0, 255),
            )
        # The data panel, top left: one row of segments (text, colour) per line.
        cap = recording.capture
        n = recording.n_pursuers
        ideal = 360.0 / n
        white, good = (255, 255, 255, 255), (70, 215, 100, 255)
        theta, deg = ("θ", "°") if self.unicode_text else ("a", "")
        rows: list[list[tuple[str, tuple[int, int, int, int]]]] = [
            [(title, white)],
            [(f"t {recording.times_s[k]:5.1f} s  {recording.status(k)}", white)],
        ]
        swatches = []
        order = list(recording.order[k])
        for i in range(n):
            d = recording.distances_m[k, i]
            angle = recording.neighbour_angles_deg[k, i]
            j = order[(order.index(i) + 1) % n]
            d_ok = cap.d_min_m < d < cap.d_max_m
            a_ok = abs(angle - ideal) <= cap.angle_tol_deg
            rows.append(
                [
                    (f"  {vehicle_label(self.vehicles[i])} d ", white),
                    (f"{d:5.3f}", good if d_ok else white),
                    (f" m  {theta}{i + 1}T{j + 1} ", white),
                    (f"{angle:5.1f}{deg}", good if a_ok else white),
                ]
            )
            swatches.append((len(rows) - 1, (*_rgb255(self.colours[i]), 255)))
        pad, line_h = self._pad(), self._line_height()
        widths = [sum(draw.textlength(t, font=font) for t, _ in row) for row in rows]
        draw.rectangle(
            (0, 0, max(widths) + 2 * pad, line_h * len(rows) + 2 * pad), fill=(20, 20, 20, 170)
        )
        for r, row in enumerate(rows):
            x = float(pad)
            for text, colour in row:
                draw.text((x, pad + r * line_h), text, font=font, fill=colour)
                x += draw.textlength(text, font=font)
        for r, colour in swatches:
            y = pad + r * line_h + 0.2 * line_h
            draw.rectangle((pad, y, pad + 0.55 * line_h, y + 0.55 * line_h), fill=colour)
        # The band and tolerance the colours refer to, bottom left.
        legend = (
            f"band {cap.d_min_m:.3f}-{cap.d_max_m:.3f} m, "
            f"{theta} {ideal:.0f}±{cap.angle_tol_deg:.0f}{deg}  [{recording.backend}]"
        )
        if not self.unicode_text:
            legend = legend.replace("±", "+-")
        pad_s = pad // 2
        small_h = round(getattr(small, "size", 9) * 1.3)
        legend_w = draw.textlength(legend, font=small) + 2 * pad
        draw.rectangle(
            (0, self.height - small_h - pad_s, legend_w, self.height), fill=(20, 20, 20, 150)
        )
        draw.text((pad, self.height - small_h), legend, font=small, fill=(235, 235, 235, 255))
        return np.asarray(Image.alpha_composite(base, layer).convert("RGB"))

    def frame(
        self,
        recording: EpisodeRecording,
        k: int,
        view: Sequence[float],
        title: str | None = None,
        trail_step: int = 1,
    ) -> np.ndarray:
        """RGB frame (height, width, 3) of frame ``k`` of ``recording`` seen from ``view``."""
        self._set_state(recording, k)
        cx, cy, half_h = view
        self.camera.lookat[:] = (cx, cy, 0.0)
        self.camera.distance = half_h / math.tan(math.radians(0.5 * self.fovy_deg))
        self.renderer.update_scene(self.data, camera=self.camera)
        self._decorate(recording, k, trail_step)
        image = self.renderer.render()
        title = title if title is not None else f"{recording.policy}  seed {recording.seed}"
        return self._overlay(image, recording, k, view, title)

    def frames(
        self,
        recording: EpisodeRecording,
        max_frames: int | None = None,
        title: str | None = None,
    ) -> np.ndarray:
        """Every frame of ``recording`` (at most ``max_frames``), (F, height, width, 3) uint8."""
        if tuple(recording.vehicles) != self.vehicles:
            raise VideoError(
                f"the renderer draws {self.vehicles}, the recording has {recording.vehicles}"
            )
        track = camera_track(
            recording,
            self.width / self.height,
            top_reserved=self.panel_fraction(recording.n_pursuers),
        )
        count = recording.n_frames if max_frames is None else min(max_frames, recording.n_frames)
        if count < 1:
            raise VideoError(f"max_frames must be >= 1, got {max_frames}")
        trail_step = 1 if recording.n_frames <= 200 else 2
        out = np.empty((count, self.height, self.width, 3), dtype=np.uint8)
        for k in range(count):
            out[k] = self.frame(recording, k, track[k], title, trail_step)
        return out


# -- grids and files -------------------------------------------------------------------------


def check_size(width: int, height: int) -> None:
    """Raise VideoError unless the size is even (H.264) and between 64 and 4096 pixels."""
    for name, value in (("width", width), ("height", height)):
        if not 64 <= value <= 4096 or value % 2:
            raise VideoError(
                f"video {name} must be an even number of pixels in 64..4096, got {value}"
            )


def parse_size(text: str, option: str = "--size") -> tuple[int, int]:
    """``"480x360"`` -> (480, 360), with a clear error naming ``option``."""
    parts = text.lower().split("x")
    try:
        width, height = (int(p) for p in parts)
    except ValueError:
        raise VideoError(
            f"{option} must look like WIDTHxHEIGHT (e.g. 480x360), got {text!r}"
        ) from None
    try:
        check_size(width, height)
    except VideoError as err:
        raise VideoError(f"{option}: {err}") from None
    return width, height


def grid_shape(count: int) -> tuple[int, int]:
    """(rows, columns) of a grid of ``count`` tiles: one row up to 3, then 2 or 3 columns."""
    if count < 1:
        raise VideoError("a grid needs at least one tile")
    columns = count if count <= 3 else (2 if count == 4 else 3)
    return math.ceil(count / columns), columns


def tile_frames(tiles: Sequence[np.ndarray], gap: int = GRID_GAP_PX) -> np.ndarray:
    """Frame stacks (F_i, h, w, 3) side by side in a grid; shorter ones hold their last frame."""
    if not tiles:
        raise VideoError("a grid needs at least one tile")
    _, h, w, _ = tiles[0].shape
    if any(t.shape[1:] != (h, w, 3) for t in tiles):
        raise VideoError("every tile of a grid must have the same size")
    rows, columns = grid_shape(len(tiles))
    count = max(len(t) for t in tiles)
    out = np.full(
        (count, rows * h + (rows - 1) * gap, columns * w + (columns - 1) * gap, 3), 40, np.uint8
    )
    for j, tile in enumerate(tiles):
        r, c = divmod(j, columns)
        y, x = r * (h + gap), c * (w + gap)
        out[: len(tile), y : y + h, x : x + w] = tile
        out[len(tile) :, y : y + h, x : x + w] = tile[-1]
    return out


def render_recordings(
    recordings: Sequence[EpisodeRecording],
    tile_size: tuple[int, int] = DEFAULT_SIZE,
    max_frames: int | None = None,
) -> np.ndarray:
    """Frames of one recording, or a grid of several (they must have the same vehicles)."""
    if not recordings:
        raise VideoError("nothing to render")
    width, height = tile_size
    first = recordings[0]
    with SceneRenderer(first.vehicles, width, height, first.vehicle) as renderer:
        tiles = [renderer.frames(r, max_frames, title=_tile_title(r)) for r in recordings]
    return tiles[0] if len(tiles) == 1 else tile_frames(tiles)


def _tile_title(recording: EpisodeRecording) -> str:
    return f"{recording.policy}  (seed {recording.seed})"


def render_grid(
    policies: Sequence[PolicySpec],
    seed: int = 0,
    task_config: TaskConfig | None = None,
    backend: str = "mujoco",
    tile_size: tuple[int, int] = (320, 240),
    max_frames: int | None = None,
    trust: bool = False,
) -> tuple[np.ndarray, list[EpisodeRecording]]:
    """Every policy on episode ``seed`` side by side: (frames, recordings).

    ``task_config`` defaults to the paper scenario; all policies face the identical start and
    physics. Episodes that end earlier hold their last frame. ``trust``: as for
    :func:`record_policies`.
    """
    recordings = record_policies(policies, seed, task_config, backend, trust=trust)
    return render_recordings(recordings, tile_size, max_frames), recordings


def hold_last(frames: np.ndarray, seconds: float, fps: float) -> np.ndarray:
    """``frames`` with the last frame repeated for ``seconds`` (so the ending can be seen)."""
    extra = max(0, round(seconds * fps))
    if not extra:
        return frames
    return np.concatenate([frames, np.repeat(frames[-1:], extra, axis=0)])


def write_video(path: str | Path, frames: np.ndarray, fps: float = DEFAULT_FPS) -> Path:
    """Write (F, H, W, 3) uint8 frames as an H.264 mp4 (atomically: temporary file + rename)."""
    import imageio_ffmpeg
    import mediapy

    path = Path(path)
    frames = np.asarray(frames)
    if frames.ndim != 4 or frames.shape[-1] != 3 or len(frames) == 0:
        raise VideoError(f"expected frames of shape (F, H, W, 3) with F >= 1, got {frames.shape}")
    if not (math.isfinite(fps) and fps > 0):
        raise VideoError(f"fps must be a finite number > 0, got {fps}")
    if path.suffix and path.suffix.lower() not in VIDEO_SUFFIXES:
        raise VideoError(f"{path}: a video file must end in {' or '.join(VIDEO_SUFFIXES)}")
    mediapy.set_ffmpeg(imageio_ffmpeg.get_ffmpeg_exe())
    prepare_output(path)
    fd, tmp = tempfile.mkstemp(
        prefix=f".{path.stem}.", suffix=path.suffix or ".mp4", dir=path.parent
    )
    os.close(fd)
    try:
        mediapy.write_video(tmp, frames, fps=fps, crf=28)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def read_video(path: str | Path) -> tuple[np.ndarray, float]:
    """Decode an mp4 into ((F, H, W, 3) uint8 frames, fps) with imageio-ffmpeg's ffmpeg.

    Not ``mediapy.read_video``: mediapy 1.2.7 passes ``-vsync``, which ffmpeg 9 (the binary of
    imageio-ffmpeg 0.8) no longer accepts.
    """
    import imageio_ffmpeg

    path = Path(path)
    if not path.is_file():
        raise VideoError(f"{path}: no such video file")
    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    width, height = meta["size"]
    frames = [np.frombuffer(chunk, np.uint8).reshape(height, width, 3) for chunk in reader]
    if not frames:
        raise VideoError(f"{path}: no frames decoded")
    return np.stack(frames), float(meta["fps"])


def write_png(path: str | Path, image: np.ndarray) -> Path:
    """Save one RGB frame as PNG."""
    from PIL import Image

    path = prepare_output(path)
    Image.fromarray(np.asarray(image, dtype=np.uint8)).save(path, optimize=True)
    return path


# -- OpenGL fallback -------------------------------------------------------------------------


def osmesa_available() -> bool:
    import ctypes.util

    return ctypes.util.find_library("OSMesa") is not None


def reexec_with_osmesa(err: Exception) -> None:
    """On the command line, re-run this command once with ``MUJOCO_GL=osmesa`` after EGL failed.

    Only when the platform in use is EGL, this process was started as ``siege-mj`` (so its argv
    can be replayed), it is not already the re-run, and libOSMesa is installed. Otherwise returns
    and the caller reports ``err``.
    """
    if gl_platform().lower() != "egl" or os.environ.get(GL_FALLBACK_ENV):
        return
    if Path(sys.argv[0]).name not in ("siege-mj", "siege-mj.exe") or not osmesa_available():
        return
    print(
        f"siege-mj: EGL rendering failed ({err}); retrying with MUJOCO_GL=osmesa",
        file=sys.stderr,
    )
    env = {**os.environ, "MUJOCO_GL": "osmesa", "PYOPENGL_PLATFORM": "osmesa", GL_FALLBACK_ENV: "1"}
    sys.stdout.flush()
    sys.stderr.flush()
    # The interpreter's own argv replays the command without this layer naming the CLI's module.
    os.execve(sys.executable, [sys.executable, *sys.orig_argv[1:]], env)


def run_rendering_command(command: str, fn: Any, *args: Any) -> Any:
    """Call ``fn(*args)``; a missing OpenGL context tries OSMesa, else exits 2 naming MUJOCO_GL."""
    from siege_mj.sim.rendering import RenderingUnavailableError

    try:
        return fn(*args)
    except RenderingUnavailableError as err:
        reexec_with_osmesa(err)
        print(f"siege-mj {command}: error: {err}", file=sys.stderr)
        raise SystemExit(2) from None


# -- rendering a video file -----------------------------------------------------------------


def _safe_name(text: str) -> str:
    from siege_mj.reporting.report import policy_label

    return "".join(c if c.isalnum() or c in "-_" else "_" for c in policy_label(text)) or "policy"


def render_video(
    policies: Sequence[str],
    seed: int,
    task: TaskConfig,
    backend: str = "mujoco",
    out: str | Path | None = None,
    size: tuple[int, int] = DEFAULT_SIZE,
    tile_size: tuple[int, int] | None = None,
    max_frames: int | None = None,
    fps: float = DEFAULT_FPS,
    hold_s: float = 1.5,
    still: str | Path | None = None,
    trust: bool = False,
) -> Path:
    """Record episode ``seed`` of every policy, draw it and write the mp4; prints what it wrote.

    ``size`` is the frame size (of each tile for several policies, unless ``tile_size``); ``out``
    defaults to ``POLICY_seedS.mp4`` (policies joined by ``+``); ``still`` also saves the last
    frame as PNG; the last frame is held for ``hold_s`` seconds. ``trust``: let SB3 zips among
    ``policies`` load (:func:`siege_mj.evaluation.policies.require_trust`).
    """
    import time

    from siege_mj.task.scenarios import ScenarioSource

    started = time.perf_counter()
    if not policies:
        raise VideoError("POLICY is empty")
    check_size(*size)  # bad sizes fail before the episodes are played
    if tile_size:
        check_size(*tile_size)
    ScenarioSource(task)  # a malformed scenario file fails before a policy is loaded
    recordings = record_policies(policies, seed, task, backend, trust=trust)
    if len(recordings) > 1 and tile_size:
        size = tile_size
    frames = render_recordings(recordings, size, max_frames)
    out = Path(out) if out else Path(f"{'+'.join(_safe_name(n) for n in policies)}_seed{seed}.mp4")
    write_video(out, hold_last(frames, hold_s, fps), fps)
    if still:
        write_png(still, frames[-1])
    for r in recordings:
        print(f"{r.policy}: {r.outcome} at t = {r.times_s[-1]:.1f} s")
    kib = out.stat().st_size / 1024
    print(
        f"wrote {out} ({len(frames)} frames, {frames.shape[2]}x{frames.shape[1]}, {fps:g} fps, "
        f"{kib:.0f} KiB) in {time.perf_counter() - started:.1f} s"
    )
    return out
