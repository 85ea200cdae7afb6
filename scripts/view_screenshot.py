"""Check ``siege-mj view --web`` in a real browser: start it, open the page in headless Chromium,
wait for the scene, save a screenshot, stop the viewer with SIGINT.

    MUJOCO_GL=egl .venv/bin/python scripts/view_screenshot.py --out reports/view/view_traditional.png

Chromium is Debian's ``chromium`` (``apt-get install chromium``), driven through its DevTools
protocol with the ``websockets`` package that MuJoCo Studio already needs; WebGL runs on
SwiftShader, so no GPU is needed. Exits non-zero when the viewer does not start, the page stays
blank, or the viewer does not stop cleanly.
"""

from __future__ import annotations

import argparse
import asyncio
import base64
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
# Terminal escapes in the viewer's banner (OSC 8 hyperlinks), dropped from the echoed output.
ESCAPES = re.compile(r"\x1b\]8;;[^\x1b]*\x1b\\|\x1b\[[0-9;]*[A-Za-z]")
SETTLE_S = 10  # seconds for the panel to catch up with the step shown


def start_viewer(policy: str, extra: list[str], home: str) -> tuple[subprocess.Popen[str], str]:
    """``siege-mj view POLICY --web`` and the URL it prints; ``home``: its HOME (Studio keeps
    window positions in ~/.mujoco.ini, and the shot uses the defaults)."""
    command = [
        sys.executable,
        "-m",
        "siege_mj.cli",
        "view",
        policy,
        "--web",
        "--hold",
        "3600",
        *extra,
    ]
    print("$", " ".join(command[2:]), flush=True)
    env = {**os.environ, "HOME": home}
    proc = subprocess.Popen(
        command, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env
    )
    assert proc.stdout is not None
    for line in proc.stdout:
        print("  |", ESCAPES.sub("", line.rstrip()), flush=True)
        match = re.search(r"siege-mj view: .* on (http://localhost:\d+/)", line)
        if match:
            return proc, match.group(1)
    raise SystemExit(f"siege-mj view exited ({proc.wait()}) before printing its URL")


async def screenshot(debug_url: str, url: str, out: Path, wait_s: float, size: tuple[int, int]):
    """Navigate the first tab to ``url``, wait, and save a PNG; retried while the page is blank."""
    import websockets

    async with websockets.connect(debug_url, max_size=None) as ws:
        counter = 0

        async def call(method: str, **params: object) -> dict:
            nonlocal counter
            counter += 1
            await ws.send(json.dumps({"id": counter, "method": method, "params": params}))
            while True:
                message = json.loads(await ws.recv())
                if message.get("id") == counter:
                    return message.get("result", {})

        width, height = size
        await call("Page.enable")
        await call(
            "Emulation.setDeviceMetricsOverride",
            width=width,
            height=height,
            deviceScaleFactor=1,
            mobile=False,
        )
        await call("Page.navigate", url=url)
        deadline = time.monotonic() + 4 * wait_s
        await asyncio.sleep(wait_s)  # the page loads and starts the client
        # The viewer plays seed 0 from its start and holds its end (--hold): the shot shows the
        # same moment on every run however slowly the browser draws.
        for k in range(SETTLE_S):  # mouse moves make the headless client ask for UI frames
            await asyncio.sleep(1.0)
            x = width // 2 + 40 * (k % 2)
            await call("Input.dispatchMouseEvent", type="mouseMoved", x=x, y=height - 60)
        while True:
            data = base64.b64decode((await call("Page.captureScreenshot", format="png"))["data"])
            colours = _distinct_colours(data)
            if colours > 200 or time.monotonic() > deadline:
                break
            await asyncio.sleep(2.0)
        out.write_bytes(data)
        return colours


def _distinct_colours(png: bytes) -> int:
    import io

    from PIL import Image

    pixels = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).reshape(-1, 3)
    return len(np.unique(pixels[::7], axis=0))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--policy", default="traditional", help="POLICY for siege-mj view")
    parser.add_argument("--out", type=Path, default=ROOT / "reports/view/view_traditional.png")
    parser.add_argument("--wait-s", type=float, default=15.0, help="seconds before the capture")
    parser.add_argument("--size", default="1280x800", metavar="WxH")
    parser.add_argument("--chromium", default=shutil.which("chromium") or "chromium")
    parser.add_argument("view_args", nargs="*", help="more siege-mj view options (after --)")
    args = parser.parse_args()
    width, height = (int(v) for v in args.size.split("x"))
    home = tempfile.mkdtemp(prefix="siege-view-home-")
    viewer, url = start_viewer(args.policy, args.view_args, home)
    profile = tempfile.mkdtemp(prefix="siege-view-chromium-")
    browser = subprocess.Popen(
        [
            args.chromium,
            "--headless=new",
            "--no-sandbox",
            "--use-angle=swiftshader",
            "--enable-unsafe-swiftshader",
            f"--window-size={width},{height}",
            "--remote-debugging-port=0",
            f"--user-data-dir={profile}",
            "about:blank",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        port_file = Path(profile) / "DevToolsActivePort"
        deadline = time.monotonic() + 30
        while not port_file.exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        debug_port = int(port_file.read_text().split()[0])
        tabs = json.load(urllib.request.urlopen(f"http://127.0.0.1:{debug_port}/json", timeout=10))
        page = next(t for t in tabs if t["type"] == "page")["webSocketDebuggerUrl"]
        args.out.parent.mkdir(parents=True, exist_ok=True)
        colours = asyncio.run(screenshot(page, url, args.out, args.wait_s, (width, height)))
        print(f"wrote {args.out} ({width}x{height}, {colours} distinct colours sampled)")
    finally:
        browser.terminate()
        browser.wait(timeout=30)
        shutil.rmtree(profile, ignore_errors=True)
        viewer.send_signal(signal.SIGINT)
        rest, _ = viewer.communicate(timeout=60)
        for line in rest.splitlines():
            print("  |", ESCAPES.sub("", line), flush=True)
        shutil.rmtree(home, ignore_errors=True)
    print(f"siege-mj view exited with status {viewer.returncode} after SIGINT")
    if colours <= 200:
        print("the page stayed blank", file=sys.stderr)
        return 1
    return 0 if viewer.returncode == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
