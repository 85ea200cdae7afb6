"""``siege-mj view``: the live session plays the episodes eval scores, the Studio controls act on
it, and the web viewer's server starts on a free port, serves the client, streams the task's own
state and stops on SIGINT without leaving a process behind (no browser needed)."""

from __future__ import annotations

import asyncio
import os
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
import urllib.request
from pathlib import Path

import mujoco
import numpy as np
import pytest

from siege_mj.config import TaskConfig
from siege_mj.evaluation.policies import resolve_policy
from siege_mj.evaluation.runner import run_episode
from siege_mj.reporting import live as live_module
from siege_mj.reporting.live import LiveSession, Playback
from siege_mj.sim.rendering import has_display
from siege_mj.sim.scene import VehicleIndex
from siege_mj.task.task import SiegeTask

studio = pytest.importorskip("siege_mj.reporting.studio")

TASK = TaskConfig(scenarios="random")


def session(backend: str = "kinematic", names: tuple[str, ...] = ("traditional",)) -> LiveSession:
    policies = [(name, resolve_policy(name, TASK)) for name in names]
    return LiveSession(TASK, backend, policies, seed=0)


def play(live: LiveSession) -> int:
    steps = 0
    while live.step():
        steps += 1
    return steps


@pytest.mark.parametrize("backend", ["kinematic", "mujoco"])
def test_live_episodes_are_the_episodes_eval_scores(backend: str) -> None:
    live = session(backend)
    reference = SiegeTask(TASK, backend)
    for seed in (0, 1):
        live.reset(seed)
        steps = play(live)
        metrics = run_episode(reference, resolve_policy("traditional", TASK), seed)
        panel = live.panel()
        assert panel.status == metrics["outcome"]
        assert panel.time_s == pytest.approx(steps * TASK.control_dt_s)
        np.testing.assert_array_equal(live.poses()[-1], reference.state().target_pose)


def test_display_shows_the_task_poses_on_both_backends() -> None:
    for backend in ("kinematic", "mujoco"):
        live = session(backend)
        for _ in range(5):
            live.step()
        if backend == "mujoco":  # the backend's own state, wheels included
            np.testing.assert_array_equal(live.data.qpos, live.task.backend.data.qpos)
        else:  # the vehicles of the same MJCF placed at the task's poses
            expected = live.data.qpos.copy()
            index = VehicleIndex.from_model(live.model, live.task.vehicles)
            index.set_poses_qpos(expected, live.poses())
            np.testing.assert_array_equal(live.data.qpos, expected)


def test_switching_policy_restarts_the_same_episode_and_tallies_apart() -> None:
    live = session(names=("traditional", "traditional_team"))
    live.reset(3)
    play(live)
    assert live.panel().tallies[0][1] == 1
    start = live.recording().poses[0].copy()
    live.select_policy(1)
    assert (live.seed, live.policy_name, live.done) == (3, "traditional_team", False)
    np.testing.assert_array_equal(live.recording().poses[0], start)
    play(live)
    live.new_episode()
    assert live.seed == 4
    assert [e for _, e in live.panel().tallies] == [1, 1]
    live.select_policy(2)  # modulo the number of policies
    assert live.policy_name == "traditional"


def test_control_plays_real_time_at_speed_pauses_and_single_steps() -> None:
    live = session()
    control = Playback(live, speed=2.0)
    t = control._last
    for _ in range(10):  # 1 s of wall time at 2x: 2 s of task time, 20 control steps
        t += 0.1
        control.advance(t)
    assert live.task.steps == 20
    control.command("pause", 1.0)
    assert control.advance(t + 5.0) == 0
    control.command("step")
    assert control.advance(t + 5.1) == 1
    assert live.task.steps == 21
    with pytest.raises(ValueError, match="unknown viewer command 'jump'"):
        control.command("jump")


def test_an_ended_episode_is_held_then_the_next_seed_starts() -> None:
    live = session()
    control = Playback(live, speed=100.0)
    t = control._last
    while not live.done:
        t += 0.1
        control.advance(t)
    control.advance(t + 0.1)
    assert live.done and live.seed == 0  # held
    control.advance(t + 0.2 + live_module.HOLD_S)
    assert live.seed == 1 and not live.done
    assert control.frame().view is not None  # the camera is re-aimed at the new start


def test_decorations_fit_the_web_viewers_geom_budget() -> None:
    live = session()
    play(live)
    geoms = live_module.stroke_geoms(live.strokes(live_module.MAX_SEGMENTS))
    assert 150 < len(geoms) <= live_module.MAX_SEGMENTS
    assert {g.type for g in geoms} == {mujoco.mjtGeom.mjGEOM_CAPSULE}


def test_desktop_viewer_only_with_a_display(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert not has_display() or not sys.platform.startswith("linux")
    monkeypatch.setenv("DISPLAY", ":0")
    assert has_display()


def _get(url: str) -> tuple[int, bytes]:
    with urllib.request.urlopen(url, timeout=20) as response:
        return response.status, response.read()


async def _binary_holding(url: str, wanted: bytes, limit_s: float = 20.0) -> bytes:
    """The first binary message of the stream at ``url`` that holds ``wanted``, or the last one
    received when ``limit_s`` runs out (a loaded machine may stream a frame or two from before
    the server took the session's state)."""
    import websockets

    last = b""
    deadline = asyncio.get_running_loop().time() + limit_s
    async with websockets.connect(url, max_size=None, open_timeout=20) as ws:
        while asyncio.get_running_loop().time() < deadline:
            try:
                message = await asyncio.wait_for(ws.recv(), timeout=20)
            except TimeoutError:
                break
            if isinstance(message, bytes):
                last = message
                if wanted in message:
                    break
    return last


def free_port() -> int:
    """A port the OS has free now (from the ephemeral range, away from Studio's 8080..)."""
    import socket

    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


def serving(
    live: LiveSession, port: int, stop: threading.Event, wait: bool = True
) -> tuple[threading.Thread, list]:
    """``serve_web`` of ``live`` (paused) on a thread; the list receives its port when ready
    (``wait``: return once it is, or after 30 s)."""
    ports: list[int] = []
    thread = threading.Thread(
        target=studio.serve_web,
        args=(Playback(live, paused=True),),
        kwargs={"port": port, "on_ready": ports.append, "should_stop": stop.is_set},
        daemon=True,
    )
    thread.start()
    deadline = time.monotonic() + 30
    while wait and not ports and thread.is_alive() and time.monotonic() < deadline:
        time.sleep(0.05)
    return thread, ports


def test_web_server_serves_the_client_and_streams_the_task_state() -> None:
    live = session()
    for _ in range(7):
        live.step()
    stop = threading.Event()
    thread, ports = serving(live, free_port(), stop)
    try:
        assert ports and isinstance(ports[0], int)
        base = f"http://localhost:{ports[0]}"
        status, page = _get(base + "/")
        assert status == 200 and b"<html" in page.lower()
        status, model = _get(base + "/model")
        assert status == 200 and len(model) > 1000
        # The state stream carries the display state, which is the task's own poses.
        qpos = live.data.qpos.tobytes()
        payload = asyncio.run(_binary_holding(f"ws://localhost:{ports[0]}/state", qpos))
        assert qpos in payload
        assert live.task.steps == 7  # paused: nothing played meanwhile
        if Path("/proc/net/tcp").exists():  # it listens on the loopback interface only
            assert _listening(ports[0]) == ["0100007F"]
    finally:
        stop.set()
        thread.join(timeout=30)
    assert not thread.is_alive()


def _listening(port: int) -> list[str]:
    """The local addresses (as /proc/net/tcp* writes them) of the sockets listening on ``port``."""
    found = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        if not Path(table).exists():
            continue
        for line in Path(table).read_text().splitlines()[1:]:
            fields = line.split()
            address, local_port = fields[1].split(":")
            if int(local_port, 16) == port and fields[3] == "0A":  # 0A: LISTEN
                found.append(address)
    return found


def _children(pid: int) -> list[int]:
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                found.append(int(entry.name))
    return found


def start_view(env: dict[str, str], *argv: str) -> subprocess.Popen[str]:
    """``siege-mj ARGV --port P`` (P a free port) in a subprocess, its output piped."""
    command = [sys.executable, "-m", "siege_mj.cli", *argv, "--port", str(free_port())]
    return subprocess.Popen(
        command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env
    )


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="reads /proc")
def test_cli_view_stops_cleanly_on_sigint() -> None:
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    env.pop("DISPLAY", None)
    proc = start_view(env, "view", "traditional", "--backend", "kinematic")
    try:
        lines = []
        assert proc.stdout is not None
        for line in proc.stdout:
            lines.append(line)
            match = re.search(r"siege-mj view: traditional on http://localhost:(\d+)/", line)
            if match:
                break
        assert match, "".join(lines)
        status, _ = _get(f"http://localhost:{match.group(1)}/")
        assert status == 200
        children = _children(proc.pid)
        proc.send_signal(signal.SIGINT)
        rest, _ = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, rest
    assert "siege-mj view: stopped" in rest
    assert all(not Path(f"/proc/{pid}").exists() for pid in children)


def test_cli_refuses_a_team_size_the_starts_do_not_have() -> None:
    from siege_mj.cli import main

    assert main(["view", "traditional", "--scenarios", "paper", "--n", "5"]) == 2
    assert main(["view", "traditional", "--task", "Random3", "--n", "4"]) == 2


def test_desktop_keys_and_overlay() -> None:
    from siege_mj.reporting import desktop

    live = session(names=("traditional", "traditional_team"))
    playback = Playback(live)
    assert desktop.key_command(desktop.KEY_SPACE, playback) == ("pause", 1.0)
    assert desktop.key_command(desktop.KEY_P, playback) == ("policy", 1.0)
    assert desktop.key_command(desktop.KEY_EQUAL, playback) == ("speed", 2.0)
    assert desktop.key_command(ord("Q"), playback) is None
    left, right = desktop.overlay_text(playback.frame())
    assert len(left.splitlines()) == len(right.splitlines())
    assert "traditional_team" in left and "P3" in left
    assert right.isascii()  # the classic viewer's font has no ± or °


@pytest.mark.skipif(
    shutil.which("Xvfb") is None, reason="needs Xvfb (scripts/setup.sh installs it)"
)
def test_cli_desktop_viewer_opens_on_a_display_and_stops_on_sigint() -> None:
    display = f":{90 + os.getpid() % 100}"
    xvfb = subprocess.Popen(
        ["Xvfb", display, "-screen", "0", "1024x768x24", "-nolisten", "tcp"],
        stderr=subprocess.DEVNULL,
    )
    try:
        deadline = time.monotonic() + 20
        while not Path(f"/tmp/.X11-unix/X{display[1:]}").exists():
            assert time.monotonic() < deadline, "Xvfb did not start"
            time.sleep(0.1)
        env = {**os.environ, "DISPLAY": display, "PYTHONUNBUFFERED": "1"}
        proc = start_view(env, "view", "traditional", "--backend", "kinematic")
        assert proc.stdout is not None
        first = proc.stdout.readline()
        assert "on the MuJoCo viewer window" in first, first
        time.sleep(2.0)  # a few frames
        proc.send_signal(signal.SIGINT)
        rest, _ = proc.communicate(timeout=30)
        assert proc.returncode == 0, rest
        assert "siege-mj view: stopped" in rest
    finally:
        xvfb.terminate()
        xvfb.wait(timeout=10)


def test_cli_help_states_the_defaults(capsys: pytest.CaptureFixture[str]) -> None:
    from siege_mj.cli import main

    with pytest.raises(SystemExit):
        main(["view", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert f"(default {live_module.HOLD_S:g};" in text
    assert "Ctrl-C stops it" in text and "--web" in text


def test_cli_names_an_address_it_cannot_listen_on(capsys: pytest.CaptureFixture[str]) -> None:
    import socket

    from siege_mj.cli import main

    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = str(taken.getsockname()[1])
        assert main(["view", "traditional", "--backend", "kinematic", "--port", port]) == 2
        assert f"Port {port} is already in use" in capsys.readouterr().err
    assert main(["view", "traditional", "--host", "10.255.255.1", "--backend", "kinematic"]) == 2
    assert "--host 10.255.255.1: this machine cannot listen there" in capsys.readouterr().err


def test_two_viewers_started_at_once_on_port_0_get_a_port_each() -> None:
    stop = threading.Event()
    sessions = [session(), session()]
    started = [serving(live, 0, stop, wait=False) for live in sessions]  # both bind together
    try:
        deadline = time.monotonic() + 30
        while not all(found for _, found in started) and time.monotonic() < deadline:
            time.sleep(0.05)
        ports = [found[0] for _, found in started if found]
        assert len(ports) == 2 and ports[0] != ports[1]
        for port in ports:
            assert _get(f"http://localhost:{port}/")[0] == 200
    finally:
        stop.set()
        for thread, _ in started:
            thread.join(timeout=30)
