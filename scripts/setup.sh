#!/usr/bin/env bash
# One-time set-up of a fresh machine: Debian's EGL for headless rendering, a virtual environment
# in .venv, a CPU build of PyTorch, and siege-mj with its extras. Safe to run again.
set -euo pipefail
cd "$(dirname "$0")/.."
VENV="${VENV:-.venv}"
PYTHON="${PYTHON:-python3}"
# The CPU build of torch 2.13.0 lies on this project's machines; elsewhere pip may fetch a CUDA build
# (several GB). Override with e.g. TORCH_SPEC="torch==2.9.1".
TORCH_SPEC="${TORCH_SPEC:-torch==2.13.0}"

if ! ldconfig -p 2>/dev/null | grep -q 'libEGL.so.1'; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    apt-get update -qq && apt-get install -y -qq libegl1 libgl1-mesa-dri libosmesa6 >/dev/null
  else
    echo "warning: libEGL.so.1 not found; rendering needs Mesa's EGL (Debian: libegl1 libgl1-mesa-dri)" >&2
  fi
fi

# Xvfb: tests/test_view.py opens the desktop viewer on a virtual display.
if ! command -v Xvfb >/dev/null && [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
  apt-get update -qq && apt-get install -y -qq xvfb >/dev/null
fi

if [ ! -x "$VENV/bin/python" ]; then
  "$PYTHON" -m venv "$VENV"
fi
"$VENV/bin/python" -m pip install -q --upgrade pip
"$VENV/bin/python" -m pip install -q "$TORCH_SPEC"
"$VENV/bin/python" -m pip install -q -e ".[rl,render,sweep,dev,warp]"
# Compile the task's numba kernels once (cached in siege_mj/task/__pycache__), so that the first
# demo or test run does not pay the ~40 s for it.
"$VENV/bin/python" -m siege_mj.cli eval traditional --episodes 1 --no-progress >/dev/null
# The same for MuJoCo Warp's kernels (cached under ~/.cache/warp; minutes on Warp's CPU device).
"$VENV/bin/python" -c "from siege_mj.sim.warp_backend import warm_up; warm_up()" 2>/dev/null
touch "$VENV/.installed"
