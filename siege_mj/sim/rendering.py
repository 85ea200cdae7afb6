"""Off-screen rendering of the siege scene with MuJoCo's ``Renderer``.

EGL is the default platform (set in ``siege_mj/__init__.py`` unless ``MUJOCO_GL`` is already set);
OSMesa is tried as a fallback when EGL cannot make a context.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence

import mujoco
import numpy as np

from siege_mj.config import VehicleSpec
from siege_mj.sim.scene import VehicleIndex, build_model, fit_offscreen_buffer


def has_display() -> bool:
    """Whether a window can open: on Linux, an X11 or Wayland display is set (elsewhere, yes)."""
    if not sys.platform.startswith("linux"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


class RenderingUnavailableError(RuntimeError):
    """No off-screen OpenGL context could be created."""


def make_renderer(model: mujoco.MjModel, height: int, width: int) -> mujoco.Renderer:
    """A ``mujoco.Renderer``, with a clear error naming MUJOCO_GL when no context can be made.

    Grows ``model``'s off-screen buffer to the size first (see :func:`fit_offscreen_buffer`).
    """
    fit_offscreen_buffer(model, width, height)
    try:
        return mujoco.Renderer(model, height=height, width=width)
    except (
        Exception
    ) as err:  # MuJoCo raises FatalError or a GL-platform error, depending on platform
        platform = os.environ.get("MUJOCO_GL", "<unset>")
        raise RenderingUnavailableError(
            f"cannot create an off-screen OpenGL context with MUJOCO_GL={platform} ({err}). "
            "Install Mesa's EGL (Debian: libegl1 libgl1-mesa-dri) for MUJOCO_GL=egl, or OSMesa "
            "(libosmesa6) and set MUJOCO_GL=osmesa before Python starts."
        ) from err


class PoseRenderer:
    """Draws vehicles at given (x, y, yaw) poses in a model of its own (for the kinematic backend)."""

    def __init__(
        self,
        vehicles: Sequence[str],
        height: int = 480,
        width: int = 640,
        vehicle_spec: VehicleSpec | None = None,
    ) -> None:
        self.model = build_model(vehicles, vehicle=vehicle_spec)
        self.data = mujoco.MjData(self.model)
        self.index = VehicleIndex.from_model(self.model, vehicles)
        self.renderer = make_renderer(self.model, height, width)

    def render(self, poses: np.ndarray, camera: str = "top") -> np.ndarray:
        """RGB image (h, w, 3) of the vehicles at ``poses`` (m, 3)."""
        self.index.set_poses(self.data, poses)
        mujoco.mj_forward(self.model, self.data)
        self.renderer.update_scene(self.data, camera=camera)
        return self.renderer.render()

    def close(self) -> None:
        self.renderer.close()


class TaskFrameRenderer:
    """Frames of a task's top-down camera: the live MuJoCo state, or kinematic poses drawn."""

    def __init__(self, task: object, height: int = 480, width: int = 640) -> None:
        self.task = task
        self.height, self.width = height, width
        self._renderer: mujoco.Renderer | PoseRenderer | None = None

    def render(self) -> np.ndarray:
        backend = self.task.backend  # type: ignore[attr-defined]
        if hasattr(backend, "model"):
            if self._renderer is None:
                self._renderer = make_renderer(backend.model, self.height, self.width)
            self._renderer.update_scene(backend.data, camera="top")  # type: ignore[union-attr]
            return self._renderer.render()  # type: ignore[union-attr]
        # The kinematic backend has no MuJoCo state: draw its poses in a model of their own.
        if self._renderer is None:
            self._renderer = PoseRenderer(
                self.task.vehicles,  # type: ignore[attr-defined]
                self.height,
                self.width,
                self.task.vehicle_spec,  # type: ignore[attr-defined]
            )
        return self._renderer.render(backend.poses())  # type: ignore[union-attr]

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


class HumanWindow:
    """``render_mode="human"``: each frame of a task's top-down camera shown in a matplotlib
    window, paced at ``fps``. Without a display it warns once and shows nothing."""

    def __init__(self, task: object, fps: float) -> None:
        self.fps = float(fps)
        self._renderer = TaskFrameRenderer(task) if has_display() else None
        self._image: object = None
        self._warned = False

    def show(self) -> None:
        """Draw the current frame (the caller's ``render()`` returns None)."""
        if self._renderer is None:
            if not self._warned:
                import warnings

                warnings.warn(
                    "render_mode='human' needs a display (DISPLAY or WAYLAND_DISPLAY is unset): "
                    "nothing is shown; use render_mode='rgb_array' to get frames",
                    stacklevel=3,
                )
                self._warned = True
            return
        import matplotlib.pyplot as plt

        frame = self._renderer.render()
        if self._image is None:
            self._image = plt.imshow(frame)
            plt.axis("off")
        else:
            self._image.set_data(frame)  # type: ignore[attr-defined]
        plt.pause(1.0 / self.fps)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
