#!/usr/bin/env bash
# The main job: set up the venv (scripts/setup_env.sh), then run `sportscal-main-job`:
# the bundled soccer bag (bags/soccer_synthetic) played through the detector and calibrator
# ROS nodes (two processes), their outputs collected and scored against the bag's ground
# truth into results/main_job/ (frames.csv, summary.json, overlay_strip.jpg, and the review
# drawn from the recorded outputs: overlay.mp4, contact_sheet.jpg, ptz.png), with a summary.
# `--bag ANY_BAG` runs any bag with a camera topic (msg_docs/match_day.md).
#
# Database: $SPORTSCAL_DATABASE if set, else the calibrator's default one, built once into
# ~/.cache/sportscal (or $SPORTSCAL_CACHE) on the first run (minutes). Extra arguments go to
# `sportscal-main-job` (--help; e.g. --bench, --loop N). Exits non-zero, with a message, if
# a step fails.
set -euo pipefail

repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
venv=$(realpath -m "${SPORTSCAL_VENV:-$repo/.venv}")

bash "$repo/scripts/setup_env.sh" || { echo "main_job: error: setup_env.sh failed" >&2; exit 1; }

cd "$repo"
# Set by the ROS wheels' start-up hook of a venv python that may have started us; unset so
# that this venv's python sets its own library path.
unset _ROS_WHEELS_BOOTSTRAP_COMPLETE
echo "main_job: $venv/bin/sportscal-main-job $*"
rc=0
"$venv/bin/sportscal-main-job" "$@" || rc=$?
if (( rc != 0 )); then
  echo "main_job: error: 'sportscal-main-job' failed with exit status $rc" >&2
  exit "$rc"
fi
echo "main_job: done"
