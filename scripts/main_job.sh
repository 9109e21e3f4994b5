#!/usr/bin/env bash
# The main job: set up the venv (scripts/setup_env.sh), then run `sportscal demo`, which
# calibrates and renders the sample bundled in sportscal_core/data/. Extra arguments go to
# `sportscal demo`. Exits non-zero, with a message, if either step fails.
set -euo pipefail

repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
venv=$(realpath -m "${SPORTSCAL_VENV:-$repo/.venv}")

bash "$repo/scripts/setup_env.sh" || { echo "main_job: error: setup_env.sh failed" >&2; exit 1; }

cd "$repo"
echo "main_job: $venv/bin/sportscal demo $*"
rc=0
"$venv/bin/sportscal" demo "$@" || rc=$?
if (( rc != 0 )); then
  echo "main_job: error: 'sportscal demo' failed with exit status $rc" >&2
  exit "$rc"
fi
echo "main_job: done"
