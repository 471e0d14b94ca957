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
LOCK=requirements/lock-py311.txt
py_minor=$("$PYTHON" -c 'import sys; print(f"{sys.version_info[0]}.{sys.version_info[1]}")')
echo "setup: [1/3] virtual environment .venv ($PYTHON, Python $py_minor)"
"$PYTHON" -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip
if [ "$py_minor" = "3.11" ] && [ "${GEOFENCE_UNLOCKED:-0}" != "1" ]; then
  # The lock holds the exact versions (with hashes) the README's and the reports' numbers were made with.
  echo "setup: [2/3] the locked dependencies ($LOCK, $(grep -c '^[a-z0-9]' "$LOCK") packages; a few minutes on a fresh machine)"
  .venv/bin/python -m pip install --progress-bar off --require-hashes -r "$LOCK" \
    | grep --line-buffered -E '^(Collecting|Successfully installed)' | sed -u 's/^/setup:   /' || true
  deps="--no-deps"
else
  echo "setup: [2/3] no lock for Python $py_minor (or GEOFENCE_UNLOCKED=1): newest versions pyproject.toml allows;" \
    "generated numbers may differ in the last digits" >&2
  deps=""
fi
echo "setup: [3/3] the project (editable) and its console script"
# shellcheck disable=SC2086
.venv/bin/python -m pip install -q $deps -e ".[test]"
.venv/bin/python -m pip check >/dev/null || { echo "setup: pip check failed" >&2; .venv/bin/python -m pip check; exit 1; }
.venv/bin/python -c 'import mujoco, numpy; print(f"setup: done (.venv/bin/geofence-mujoco; mujoco {mujoco.__version__}, numpy {numpy.__version__})")'
