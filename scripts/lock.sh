#!/usr/bin/env bash
# Recompile requirements/lock-py311.txt: every package of the project, its test and docs tools, with hashes,
# for Python 3.11, under the pins in requirements/pins.txt (the versions the committed numbers were made
# with). Run it after changing a dependency in pyproject.toml or a pin; then rerun the generated blocks
# (scripts/readme_blocks.py) and commit both.
set -euo pipefail
cd "$(dirname "$0")/.."
UV="${UV:-uv}"
if ! command -v "$UV" >/dev/null; then
  echo "lock: uv not found; installing it into .lock-venv" >&2
  python3 -m venv .lock-venv
  .lock-venv/bin/python -m pip install -q uv
  UV=.lock-venv/bin/uv
fi
"$UV" pip compile pyproject.toml --extra test --extra docs --universal --python-version 3.11 --generate-hashes \
  --constraint requirements/pins.txt --output-file requirements/lock-py311.txt --quiet
echo "lock: wrote requirements/lock-py311.txt ($(grep -c '^[a-z0-9]' requirements/lock-py311.txt) packages)"
