#!/usr/bin/env bash
# Floor check (not part of .ci/run): install the LOWEST versions pyproject.toml allows for every
# direct dependency (uv's --resolution lowest-direct) into .floor-venv and run the test suite, so
# the floors in pyproject.toml are tested, not guessed. The generated-number tests (README blocks,
# the locked environment) are deselected: other versions move numbers by design (drift_check.sh).
set -uo pipefail
cd "$(dirname "$0")/.."
PYTHON="${PYTHON:-python3}"
echo "floor: [1/3] uv, and the lowest-direct resolution of pyproject.toml"
"$PYTHON" -m venv .floor-venv || exit 2
.floor-venv/bin/python -m pip install -q --upgrade pip uv || exit 2
.floor-venv/bin/uv pip compile pyproject.toml --extra test --python-version 3.11 --resolution lowest-direct \
  --quiet --output-file .floor-venv/floor.txt || exit 2
grep -E '^(mujoco|dm-control|numpy|gymnasium|matplotlib|pyarrow|av)==' .floor-venv/floor.txt | sed 's/^/floor:   /'
echo "floor: [2/3] installing them"
.floor-venv/bin/python -m pip install -q -r .floor-venv/floor.txt || exit 2
.floor-venv/bin/python -m pip install -q --no-deps -e . || exit 2
echo "floor: [3/3] the test suite at the floors"
.floor-venv/bin/python -m pytest -q -p no:cacheprovider \
  --deselect tests/test_readme.py::test_readme_generated_blocks_are_current \
  --deselect tests/test_reproducible.py::test_this_environment_is_the_locked_one "$@" | tail -n 25
exit "${PIPESTATUS[0]}"
