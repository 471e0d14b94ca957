#!/usr/bin/env bash
# Drift check (not part of .ci/run; it is allowed to fail): install the newest versions that
# pyproject.toml's ranges allow into .drift-venv, print what they are, and list every generated
# README number that moves under them, with its size. With --tests it then runs the test suite too.
# Exit 0: nothing moved (and the tests passed); 1: something moved or failed.
set -uo pipefail
cd "$(dirname "$0")/.."
PYTHON="${PYTHON:-python3}"
echo "drift: [1/3] .drift-venv with the newest allowed versions (no lock)"
"$PYTHON" -m venv .drift-venv || exit 2
.drift-venv/bin/python -m pip install -q --upgrade pip || exit 2
.drift-venv/bin/python -m pip install -q --upgrade --upgrade-strategy eager -e ".[test]" || exit 2
echo "drift: [2/3] versions: locked vs newest"
.drift-venv/bin/python - <<'PY'
import re
from pathlib import Path
from geofence_mujoco.provenance import NUMERIC_PACKAGES, versions
lock = dict(re.findall(r"^([a-z0-9-]+)==(\S+)", Path("requirements/lock-py311.txt").read_text(), re.M))
for name, new in versions().items():
    old = lock.get(name, "-")
    print(f"drift:   {name:12s} lock {old:10s} newest {new}" + ("" if old in ("-", new) else "   <- differs"))
PY
echo "drift: [3/3] generated README numbers under the newest versions"
.drift-venv/bin/python scripts/readme_blocks.py --diff | sed 's/^/drift:   /'
status=${PIPESTATUS[0]}
if [ "${1:-}" = "--tests" ]; then
  .drift-venv/bin/python -m pytest -q -p no:cacheprovider | tail -n 15
  [ "${PIPESTATUS[0]}" = "0" ] || status=1
fi
exit "$status"
