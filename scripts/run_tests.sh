#!/usr/bin/env bash
# Set up the venv (scripts/setup_env.sh), then run the whole test suite:
#   .venv/bin/python -m pytest -q test [extra pytest arguments]
# pytest's exit status is this script's (5, "no tests collected", fails too).
#
# ROS environment of the run:
#   ROS_DOMAIN_ID                  a fresh one per run (1..101), so parallel runs and any
#                                  real robots on this machine do not see each other;
#   ROS_LOG_DIR                    a temporary folder unless set (rclpy needs it or HOME),
#                                  removed after a passing run, kept after a failing one;
#   ROS_AUTOMATIC_DISCOVERY_RANGE  LOCALHOST unless set: DDS discovery stays on this machine.
set -euo pipefail

repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
venv=$(realpath -m "${SPORTSCAL_VENV:-$repo/.venv}")

bash "$repo/scripts/setup_env.sh" || { echo "run_tests: error: setup_env.sh failed" >&2; exit 1; }

tmp=$(mktemp -d "${TMPDIR:-/tmp}/sportscal-tests.XXXXXX")
export ROS_LOG_DIR=${ROS_LOG_DIR:-$tmp/ros_log}
export HOME=${HOME:-$tmp}
export ROS_DOMAIN_ID=$(( 1 + ($$ + RANDOM) % 101 ))
export ROS_AUTOMATIC_DISCOVERY_RANGE=${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}
# Set by the ROS wheels' start-up hook of the venv python that may have started us; unset so
# that this venv's python sets its own library path.
unset _ROS_WHEELS_BOOTSTRAP_COMPLETE

cd "$repo"
echo "run_tests: ROS_DOMAIN_ID=$ROS_DOMAIN_ID ROS_LOG_DIR=$ROS_LOG_DIR"
rc=0
"$venv/bin/python" -m pytest -q test "$@" || rc=$?
if (( rc == 0 )); then
  rm -rf "$tmp"
else
  rmdir "$tmp" 2>/dev/null || true   # nothing was written there
  echo "run_tests: pytest exited with status $rc (ROS logs: $ROS_LOG_DIR)" >&2
fi
exit "$rc"
