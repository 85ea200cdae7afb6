"""``siege-mj view --web``: a :class:`siege_mj.reporting.live.Playback` in MuJoCo Studio's web viewer.

MuJoCo Studio (``mujoco.studio``, shipped with the ``mujoco`` package, its browser client in
``mujoco-studio-wasm``) runs the viewer on a thread of this process: it serves the page, the model
and a state stream on one port, and talks to the simulation loop through messages.
:func:`serve_web` owns that loop:

- Studio's own app (:class:`mujoco.studio.app.App`) gives the camera, the pause button, the speed
  control and their keys (Space, ``-``/``=``, Right for one step, Backspace to restart the
  episode). No Studio ``StepControl`` runs: :class:`SiegeControl` hands those controls to the
  playback, which plays the task's control steps at the chosen fraction of real time;
- :class:`SiegePanel`, a viewer plugin, draws the trails, band, endpoint and polygon as extra geoms
  and a panel with time, status, distances, neighbour angles, the policies' tallies and buttons:
  pause, one step, restart, new episode (N), next policy (P).

Studio's desktop window needs Python 3.12 (its Filament renderer imports
``collections.abc.Buffer``); the desktop view is MuJoCo's classic viewer instead
(:mod:`siege_mj.reporting.desktop`). Ctrl-C (SIGINT) ends the loop (:func:`ctrl_c_as_flag`);
leaving the ``with`` block stops the viewer thread and its server.
"""

from __future__ import annotations

import contextlib
import dataclasses
import socket
import threading
import time
from collections.abc import Callable, Iterator

from siege_mj.reporting.live import (
    LiveFrame,
    Panel,
    Playback,
    aim_camera,
    ctrl_c_as_flag,
    stroke_geoms,
)

try:
    from mujoco.studio import messages, plugin, sim, viewer_protocol
    from mujoco.studio.app import plugins as studio_app
    from mujoco.studio.dear_imgui import dear_imgui as imgui
except ImportError as err:  # mujoco without Studio (a build for another platform)
    raise ImportError(f"siege-mj view needs MuJoCo Studio (mujoco.studio): {err}") from err

GREEN = (0.35, 0.85, 0.45, 1.0)
READY_TIMEOUT_S = 30.0
SCANNED_PORTS = 20  # --port 0 takes the first free one of 8080.. (as Studio's own scan)
LOOPBACK = "127.0.0.1"  # the default: only this machine reaches the viewer


@dataclasses.dataclass(frozen=True)
class SiegeFrameEvent(messages.Event):
    """Sim → viewer: the step shown (panel, decorations, camera aim)."""

    frame: LiveFrame


@dataclasses.dataclass(frozen=True)
class SiegeCommandEvent(messages.Event):
    """Viewer → sim: a panel button or key (a :meth:`siege_mj.reporting.live.Playback.command`)."""

    command: str
    value: float = 0.0


class SiegePanel(plugin.ViewerPlugin):
    """Viewer side: draws the decorations and the panel, turns buttons and keys into commands."""

    def __init__(self) -> None:
        self.frame: LiveFrame | None = None
        self.port: int | None = None  # the web viewer's, once ``ready`` is set
        self.ready = threading.Event()

    @messages.handler
    def _on_init(self, _: plugin.ViewerInitEvent) -> None:
        self.port = getattr(self.viewer, "port", None)
        self.ready.set()

    @messages.handler
    def _on_frame(self, event: SiegeFrameEvent) -> None:
        self.frame = event.frame
        self.viewer.extra_geoms[:] = stroke_geoms(event.frame.strokes)
        if event.frame.view is not None:
            aim_camera(self.viewer.camera, self.viewer.model, event.frame.view)

    def _send(self, command: str, value: float = 0.0) -> None:
        self.viewer.send_to_sim(SiegeCommandEvent(command, value))

    @messages.handler(priority=messages.Priority.USER - 1)  # after Studio's own windows
    def _on_build_gui(self, _: messages.BuildGuiEvent) -> None:
        if self.frame is None:
            return
        frame, panel = self.frame, self.frame.panel
        if not imgui.GetIO().WantCaptureKeyboard:
            if imgui.IsKeyPressed(imgui.Key.N, False):
                self._send("new_episode")
            elif imgui.IsKeyPressed(imgui.Key.P, False):
                self._send("policy", panel.policy_index + 1)
            elif frame.paused and imgui.IsKeyPressed(imgui.Key.RightArrow, False):
                # Studio's own Right steps through its history plugin, which does not run here.
                self._send("step")
        # Top right, clear of Studio's options column and of the group in the middle.
        size = imgui.GetIO().DisplaySize
        imgui.SetNextWindowPos(
            imgui.Vec2(size.x - 12, 36), int(imgui.Cond.FirstUseEver), imgui.Vec2(1.0, 0.0)
        )
        expanded, _ = imgui.Begin("siege-mj", None, int(imgui.WindowFlags.AlwaysAutoResize))
        if expanded:
            self._panel_gui(frame, panel)
        imgui.End()

    def _panel_gui(self, frame: LiveFrame, panel: Panel) -> None:
        changed, index = imgui.Combo("policy (P)", panel.policy_index, list(panel.policies))
        if changed:
            self._send("policy", index)
        imgui.Text(f"seed {panel.seed}  [{panel.backend}]   t {panel.time_s:5.1f} s")
        status = f"{panel.status}{'  (paused)' if frame.paused else ''}"
        if panel.status in ("captured", "in capture region"):
            imgui.TextColored(imgui.Vec4(*GREEN), status)
        else:
            imgui.Text(status)
        imgui.Separator()
        for row in panel.rows:
            imgui.Text(f"{row.label}  d")
            imgui.SameLine()
            self._value(f"{row.distance_m:5.3f} m", row.distance_ok)
            imgui.SameLine()
            imgui.Text(f" angle to {row.neighbour}")
            imgui.SameLine()
            self._value(f"{row.angle_deg:5.1f}°", row.angle_ok)
        imgui.TextUnformatted(panel.band)
        imgui.Separator()
        for name, (captures, episodes) in zip(panel.policies, panel.tallies, strict=True):
            imgui.Text(f"{name}: {captures}/{episodes} captured")
        imgui.Separator()
        if imgui.Button("Resume" if frame.paused else "Pause"):
            self._send("pause", 0.0 if frame.paused else 1.0)
        imgui.SameLine()
        if imgui.Button("Step"):
            self._send("step")
        imgui.SameLine()
        if imgui.Button("Restart"):
            self._send("restart")
        imgui.SameLine()
        if imgui.Button("New episode (N)"):
            self._send("new_episode")
        changed, speed = imgui.SliderFloat("speed", frame.speed, 0.1, 10.0, "%.1fx real time")
        if changed:
            self._send("speed", speed)

    @staticmethod
    def _value(text: str, ok: bool) -> None:
        if ok:
            imgui.TextColored(imgui.Vec4(*GREEN), text)
        else:
            imgui.Text(text)


class SiegeControl(plugin.SimPlugin):
    """Sim side: Studio's pause, speed, single-step and reset controls and the panel's commands,
    applied to a :class:`siege_mj.reporting.live.Playback`."""

    def __init__(self, playback: Playback) -> None:
        self.playback = playback

    @messages.handler
    def _on_step_control(self, event: messages.StepControlSnapshot) -> bool:
        self.playback.command("pause", float(event.pause_state != sim.PauseState.UNPAUSED))
        self.playback.command("speed", max(float(event.speed), 1.0) / 100.0)
        return True

    @messages.handler
    def _on_pause(self, event: messages.RequestPauseEvent) -> bool:
        self.playback.command("pause", float(event.pause_state != sim.PauseState.UNPAUSED))
        return True

    @messages.handler
    def _on_single_step(self, _: messages.SingleStepEvent) -> bool:
        self.playback.command("step")
        return True

    @messages.handler
    def _on_reset(self, _: messages.ResetEvent) -> bool:
        self.playback.command("restart")
        return True

    @messages.handler
    def _on_command(self, event: SiegeCommandEvent) -> None:
        self.playback.command(event.command, event.value)

    def step_control(self) -> messages.StepControlSnapshot:
        """What Studio's pause button and speed control should show."""
        paused = self.playback.paused
        state = sim.PauseState.NORMAL_PAUSED if paused else sim.PauseState.UNPAUSED
        return messages.StepControlSnapshot(pause_state=state, speed=100.0 * self.playback.speed)


@contextlib.contextmanager
def _bound_to(host: str) -> Iterator[None]:
    """Make Studio's web viewer listen on ``host`` and name it in its banner: it binds every
    interface ("::"; a TODO in ``mujoco.studio.web_viewer`` says loopback should be the default)
    and has no option for it."""
    from mujoco.studio import web_viewer
    from mujoco.studio.web import web_server

    bind, banner = web_server.bind_public_socket, web_viewer._print_url_banner

    def bind_and_listen(_host: str, port: int = 0) -> socket.socket:
        # Studio only binds (with SO_REUSEADDR), so two viewers starting at once could bind the
        # same port and one of them never serve it; listening at once claims the port.
        first = getattr(web_server, "_DEFAULT_HTTP_PORT", 8080)
        for candidate in [port] if port else range(first, first + SCANNED_PORTS):
            try:
                sock = bind(host, candidate)
            except RuntimeError:
                continue
            try:
                sock.listen()
                return sock
            except OSError:
                sock.close()
        return bind(host, port)  # Studio's own error: the port, or every scanned one, is taken

    web_server.bind_public_socket = bind_and_listen
    web_viewer._print_url_banner = lambda _host, port: banner(host, port)
    try:
        yield
    finally:
        web_server.bind_public_socket, web_viewer._print_url_banner = bind, banner


def _check_host(host: str) -> None:
    """A ValueError unless this machine can listen on ``host``."""
    try:
        family = socket.getaddrinfo(host, None)[0][0]
        with socket.socket(family, socket.SOCK_STREAM) as probe:
            probe.bind((host, 0))
    except OSError as err:
        raise ValueError(f"--host {host}: this machine cannot listen there ({err})") from None


def serve_web(
    playback: Playback,
    *,
    port: int = 0,
    host: str = LOOPBACK,
    on_ready: Callable[[int], None] | None = None,
    should_stop: Callable[[], bool] | None = None,
    period_s: float = 0.01,
) -> None:
    """Serve ``playback`` in MuJoCo Studio's web viewer on ``host``:``port`` (port 0: the first
    free one from 8080; host ``0.0.0.0`` or ``::`` for every interface) until Ctrl-C or
    ``should_stop()``; ``on_ready(port)`` once the server listens."""
    from mujoco.studio import launch_passive

    session = playback.session
    config = viewer_protocol.ViewerConfig(title="siege-mj view", gfx="web", http_port=int(port))
    panel = SiegePanel()
    control = SiegeControl(playback)
    app = studio_app.App(studio_app.Config(show_inspector=False))
    _check_host(host)
    with ctrl_c_as_flag() as interrupted:
        try:
            with _bound_to(host):
                handle = launch_passive.launch(config, plugins=[app, panel, control])
                # The viewer thread binds the port; is_running() re-raises what stopped it.
                deadline = time.monotonic() + READY_TIMEOUT_S
                while not panel.ready.wait(0.05) and time.monotonic() < deadline:
                    if not handle.is_running():
                        break
        except RuntimeError as err:  # Studio's bind errors ("Port 8080 is in use")
            raise ValueError(f"the web viewer cannot listen on {host}: {err}") from None
        with handle:
            if panel.port is None:
                raise RuntimeError("MuJoCo Studio's web viewer did not start")
            handle.set_model(session.model, data=session.data)
            handle.send_to_viewer(control.step_control())
            if on_ready is not None:
                on_ready(panel.port)
            while handle.is_running() and not interrupted.is_set():
                if should_stop is not None and should_stop():
                    break
                handle.sync()  # Studio's controls and the panel's commands reach SiegeControl
                if playback.changed:
                    handle.send_to_viewer(control.step_control())
                playback.advance(time.monotonic())
                if playback.changed:
                    handle.send_to_viewer(SiegeFrameEvent(playback.frame()))
                time.sleep(period_s)
