#!/usr/bin/env bash
# One-shot set-up on a fresh Debian/Ubuntu machine: Mesa EGL (headless rendering on the CPU),
# Xvfb and the X11/GLX libraries GLFW needs (the interactive viewer, `view`, and its test),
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

# GLFW (pip package glfw, used by mujoco.viewer) loads these X11 and GLX libraries at run time.
VIEWER_LIBS="libX11.so.6 libXrandr.so.2 libXinerama.so.1 libXcursor.so.1 libXi.so.6 libXxf86vm.so.1 libGLX_mesa.so.0"
missing_viewer_lib=""
for lib in $VIEWER_LIBS; do
  ldconfig -p 2>/dev/null | grep -q "$lib" || missing_viewer_lib="$lib"
done
if ! command -v xvfb-run >/dev/null || [ -n "$missing_viewer_lib" ]; then
  if [ "$(id -u)" = "0" ] && command -v apt-get >/dev/null; then
    echo "setup: installing Xvfb and the X11/GLX libraries of the viewer"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
      xvfb xauth libx11-6 libxrandr2 libxinerama1 libxcursor1 libxi6 libxxf86vm1 libgl1 libglx-mesa0 \
      >/dev/null
  else
    echo "setup: xvfb-run or X11/GLX libraries missing; install xvfb for 'view' tests" >&2
  fi
fi

PYTHON="${PYTHON:-python3}"
"$PYTHON" -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip
.venv/bin/python -m pip install -q -e ".[test]"
echo "setup: done (.venv/bin/geofence-mujoco)"
