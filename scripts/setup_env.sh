#!/usr/bin/env bash
# Create or update sportscal's virtualenv. Idempotent: when everything is in place it only
# checks (about a second) and installs nothing.
#
#   bash scripts/setup_env.sh
#
#   SPORTSCAL_VENV    the venv folder (default: <repo>/.venv)
#   SPORTSCAL_PYTHON  interpreter for a new venv (default: python3.11; must be Python 3.11,
#                     the version the pinned torch and ROS wheels are installed for)
#
# Steps: 1. create the venv if missing; 2. pip install -r requirements.txt unless every pin
# is already installed; 3. pip install -e <repo> (editable, no deps) unless the venv already
# has this checkout installed with the same setup.py/setup.cfg/package.xml/top-level packages.
# The editable install gives <venv>/bin/sportscal (console script, runs the working tree).
# It installs no ROS data files (ament index, share/, lib/sportscal_ros/): for `ros2 run`
# install with `pip install .` instead (README.md, Development).
set -euo pipefail

repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
venv=$(realpath -m "${SPORTSCAL_VENV:-$repo/.venv}")
python=${SPORTSCAL_PYTHON:-python3.11}

log() { echo "setup_env: $*"; }
die() { echo "setup_env: error: $*" >&2; exit 1; }
is_py311='import sys; sys.exit(0 if sys.version_info[:2] == (3, 11) else 1)'

# ---- 1. the venv
if [[ ! -x $venv/bin/python ]]; then
  command -v "$python" >/dev/null 2>&1 \
    || die "'$python' not found; set SPORTSCAL_PYTHON to a Python 3.11 interpreter"
  "$python" -c "$is_py311" \
    || die "'$python' is $("$python" -V 2>&1), Python 3.11 is needed; set SPORTSCAL_PYTHON"
  "$python" -m venv "$venv" || die "could not create a venv at $venv"
  log "created venv $venv ($("$venv/bin/python" -V 2>&1))"
else
  log "using venv $venv"
fi
vpy=$venv/bin/python
"$vpy" -c "$is_py311" \
  || die "$venv is not a Python 3.11 venv; remove it or point SPORTSCAL_VENV elsewhere"

# One setup at a time per venv (helpers and CI may start several test runs at once).
exec 9>"$venv/.sportscal-setup.lock"
flock 9

pip=("$vpy" -m pip --disable-pip-version-check --no-input)
# Quiet pip, minus one warning this machine's pip config (local file:// indexes that lack most
# packages) prints once per package; errors and other warnings still show.
pip_install() {
  # pip's stderr goes through the filter, its stdout straight to ours (fd 3); with pipefail
  # the pipeline fails exactly when pip does.
  { "${pip[@]}" install --quiet --progress-bar off "$@" 2>&1 1>&3 3>&- \
      | { grep -v "^WARNING: Location 'file://.*' is ignored: it is neither a file nor a directory\.$" || true; } >&2
  } 3>&1
}

# ---- 2. requirements: skip pip when every `name==version` pin is already installed.
missing=$("$vpy" - "$repo/requirements.txt" <<'PY'
import re, sys
from importlib import metadata
pin = re.compile(r'^([A-Za-z0-9][A-Za-z0-9._-]*)(\[[^\]]*\])?\s*==\s*([^\s;]+)$')
for raw in open(sys.argv[1], encoding='utf-8'):
    line = raw.split('#', 1)[0].strip()
    if not line:
        continue
    m = pin.match(line)
    if not m:                       # not a plain pin: let pip decide
        print(line); continue
    name, _, want = m.groups()
    try:
        have = metadata.version(name)
    except metadata.PackageNotFoundError:
        print(line); continue
    if have.split('+')[0] != want.split('+')[0]:
        print(f'{line} (have {have})')
PY
) || die "could not read $repo/requirements.txt"
if [[ -z $missing ]]; then
  log "requirements.txt: all pins already installed"
else
  log "installing requirements.txt (a fresh venv takes a minute or two); missing or different:"
  sed 's/^/    /' <<<"$missing"
  pip_install -r "$repo/requirements.txt" \
    || die "pip install -r requirements.txt failed (see pip's messages above)"
  log "requirements.txt: installed"
fi

# ---- 3. the package itself, editable
stamp_file=$venv/.sportscal-editable-install
stamp=$(cd "$repo" && { echo "$repo"; cat setup.py setup.cfg package.xml; ls -d */__init__.py 2>/dev/null || true; } \
        | sha256sum | cut -d' ' -f1)
if [[ -f $stamp_file && $(<"$stamp_file") == "$stamp" && -x $venv/bin/sportscal ]] \
   && "$vpy" -c 'import importlib.metadata as m; m.distribution("sportscal_ros")' 2>/dev/null; then
  log "sportscal_ros: editable install of $repo up to date"
else
  log "installing sportscal_ros from $repo (editable, no deps)"
  rm -f "$stamp_file"
  pip_install --no-deps --no-build-isolation -e "$repo" \
    || die "pip install -e $repo failed (see pip's messages above)"
  echo "$stamp" >"$stamp_file"
  log "sportscal_ros: installed"
fi
[[ -x $venv/bin/sportscal ]] || die "$venv/bin/sportscal is missing after the install"
log "ready: $venv/bin/sportscal"
