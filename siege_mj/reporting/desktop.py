"""``siege-mj view`` on a desktop: a :class:`siege_mj.reporting.live.Playback` in MuJoCo's classic
viewer (``mujoco.viewer.launch_passive``, a GLFW window).

The loop owns the simulation: under the viewer's lock it plays the control steps that are due,
writes the decorations into ``user_scn`` (the same capsules as the web view) and the panel into the
viewer's text overlay, then syncs. Keys, read by the viewer's key callback on its own thread and
applied by the loop: Space pauses, Right plays one step, ``-``/``=`` halve or double the speed,
Backspace restarts the episode, N starts the next seed, P switches policy.
"""

from __future__ import annotations

import queue
import threading
import time
from collections.abc import Callable

import mujoco
import mujoco.viewer

from siege_mj.reporting.live import LiveFrame, Playback, aim_camera, ctrl_c_as_flag, stroke_geoms

# GLFW key codes (the classic viewer hands them to key_callback).
KEY_SPACE, KEY_MINUS, KEY_EQUAL, KEY_N, KEY_P = 32, 45, 61, 78, 80
KEY_RIGHT, KEY_BACKSPACE = 262, 259
VIEWER_EXIT_TIMEOUT_S = 10.0


def key_command(key: int, playback: Playback) -> tuple[str, float] | None:
    """The playback command a key stands for, or None."""
    session = playback.session
    commands: dict[int, tuple[str, float]] = {
        KEY_SPACE: ("pause", float(not playback.paused)),
        KEY_RIGHT: ("step", 0.0),
        KEY_MINUS: ("speed", playback.speed / 2),
        KEY_EQUAL: ("speed", playback.speed * 2),
        KEY_BACKSPACE: ("restart", 0.0),
        KEY_N: ("new_episode", 0.0),
        KEY_P: ("policy", float(session.policy_index + 1)),
    }
    return commands.get(key)


def overlay_text(frame: LiveFrame) -> tuple[str, str]:
    """The panel as the two columns of the viewer's text overlay."""
    panel = frame.panel
    left = ["policy (P)", "seed", "time", "status"]
    right = [
        f"{panel.policies[panel.policy_index]}",
        f"{panel.seed}  [{panel.backend}]",
        f"{panel.time_s:.1f} s  at {frame.speed:g}x",
        f"{panel.status}{'  (paused)' if frame.paused else ''}",
    ]
    for row in panel.rows:
        left.append(row.label)
        d_mark = "*" if row.distance_ok else " "
        a_mark = "*" if row.angle_ok else " "
        right.append(
            f"d {row.distance_m:.3f} m{d_mark}  angle to {row.neighbour} {row.angle_deg:5.1f}{a_mark}"
        )
    left.append("")
    # The viewer's font has no ± or °.
    right.append(f"{panel.band.replace('±', '+-').replace('°', ' deg')} (* inside)")
    for name, (captures, episodes) in zip(panel.policies, panel.tallies, strict=True):
        left.append(name)
        right.append(f"{captures}/{episodes} captured")
    return "\n".join(left), "\n".join(right)


def serve_desktop(
    playback: Playback,
    *,
    on_ready: Callable[[], None] | None = None,
    should_stop: Callable[[], bool] | None = None,
    period_s: float = 0.01,
) -> None:
    """Show ``playback`` in the classic viewer until its window closes, Ctrl-C or
    ``should_stop()``."""
    session = playback.session
    keys: queue.Queue[int] = queue.Queue()
    before = set(threading.enumerate())
    with ctrl_c_as_flag() as interrupted:
        try:
            with mujoco.viewer.launch_passive(
                session.model, session.data, key_callback=keys.put, show_right_ui=False
            ) as viewer:
                if on_ready is not None:
                    on_ready()
                while viewer.is_running() and not interrupted.is_set():
                    if should_stop is not None and should_stop():
                        break
                    _show_step(viewer, playback, keys)
                    time.sleep(period_s)
        finally:
            # close() only asks the viewer's (daemon) thread to exit; wait for it, or the
            # interpreter's exit tears GLFW down under its feet (a segfault in simulate.destroy).
            for thread in set(threading.enumerate()) - before:
                thread.join(timeout=VIEWER_EXIT_TIMEOUT_S)


def _show_step(viewer: mujoco.viewer.Handle, playback: Playback, keys: queue.Queue[int]) -> None:
    """Apply the keys pressed, play what is due, and hand the viewer the new frame."""
    frame = None
    with viewer.lock():
        while not keys.empty():
            command = key_command(keys.get(), playback)
            if command is not None:
                playback.command(*command)
        playback.advance(time.monotonic())
        if playback.changed:
            frame = playback.frame()
            scene = viewer.user_scn
            scene.ngeom = len(stroke_geoms(frame.strokes, scene.geoms))
            if frame.view is not None:
                aim_camera(viewer.cam, playback.session.model, frame.view)
    if frame is not None:  # set_texts takes the viewer's lock itself
        left, right = overlay_text(frame)
        viewer.set_texts(
            (mujoco.mjtFontScale.mjFONTSCALE_150, mujoco.mjtGridPos.mjGRID_TOPLEFT, left, right)
        )
    viewer.sync()
