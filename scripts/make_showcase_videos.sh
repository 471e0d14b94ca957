#!/usr/bin/env bash
# Regenerate the showcase videos in videos/ (and the README still) explicitly.
#
# `geofence-mujoco run` never writes videos/ by itself: a scenario's video.path is relative
# to its run folder. This script is the one place that writes the tracked showcase files,
# through --video. About 3 minutes on 2 cores (164 s measured).
#
#   bash scripts/make_showcase_videos.sh                    # videos/ and runs/showcase/
#   SHOWCASE_VIDEOS=/tmp/v bash scripts/make_showcase_videos.sh --set duration=2   # smoke test
#
# Extra arguments go to every command. Stops at the first command that fails (exit 1 means
# a run left the fence: a showcase must not).
set -euo pipefail
cd "$(dirname "$0")/.."

TOOL="${GEOFENCE_MUJOCO:-.venv/bin/geofence-mujoco}"
PYTHON="${PYTHON:-.venv/bin/python}"
VIDEOS="${SHOWCASE_VIDEOS:-videos}"
RUNS="${SHOWCASE_RUNS:-runs/showcase}"
mkdir -p "$VIDEOS"

# --video replaces only a video this tool tagged as its own. The tracked showcase files made
# before videos were tagged are the repository's: remove one only while git holds it unchanged.
release_tracked() {
  if git ls-files --error-unmatch "$1" >/dev/null 2>&1 && git diff --quiet -- "$1"; then
    rm -f "$1"
  fi
}
for name in khepera_experiment khepera_saturation_stress khepera_general_cw compare_baseline; do
  release_tracked "$VIDEOS/$name.mp4"
done

for name in khepera_experiment khepera_saturation_stress khepera_general_cw; do
  "$TOOL" run "scenarios/$name.yaml" --out "$RUNS/$name" --video "$VIDEOS/$name.mp4" "$@"
done
"$TOOL" compare scenarios/compare_baseline.yaml --out "$RUNS/compare_baseline" \
  --video "$VIDEOS/compare_baseline.mp4" "$@"
if [ "$#" -eq 0 ]; then
  "$PYTHON" scripts/still.py "$VIDEOS/khepera_experiment.mp4" 30 "$VIDEOS/khepera_experiment_t30s.png"
fi
