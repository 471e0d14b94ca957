#!/usr/bin/env bash
# One-shot set-up on a fresh Debian/Ubuntu machine: Mesa EGL (headless rendering on the CPU),
# then a virtual environment in .venv with the project and its test tools.
set -euo pipefail
cd "$(dirname "$0")/.."

if ! ldconfig -p 2>/dev/null | grep -q "libEGL_mesa.so.0"; then
  if [ "$(id -u)" = "0" ] && command -v apt-get >/dev/null; then
    echo "setup: installing Mesa EGL (libegl1, libegl-mesa0, libgl1-mesa-dri)"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
      libegl1 libegl-mesa0 libgl1 libgl1-mesa-dri libgles2 >/dev/null
  else
    echo "setup: Mesa EGL not found; install libegl1 libegl-mesa0 libgl1-mesa-dri for videos" >&2
  fi
fi

PYTHON="${PYTHON:-python3}"
"$PYTHON" -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip
.venv/bin/python -m pip install -q -e ".[test]"
echo "setup: done (.venv/bin/geofence-mujoco)"
