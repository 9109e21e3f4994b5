"""What the main job runs: sport, marking detector, databases, parameter file, camera topic.

Precedence: ``--sport`` > the parameter file's ``sport`` > soccer; ``--detector`` > the
``detector`` of a parameter file given with ``--params-file`` > the sport's default detector
(:func:`sportscal_core.detect.default_detector`); ``--database`` / ``$SPORTSCAL_DATABASE`` > the calibrator's default
database of the sport (built once into the cache here, before the nodes start, so that the
node does not spend minutes building it while the bag plays).
"""
from __future__ import annotations

import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import yaml

from sportscal_core.detect import default_detector

REPO = Path(__file__).resolve().parents[2]
DEFAULT_PARAMS = REPO / "config" / "sportscal.yaml"


def log(text: str) -> None:
    print(f"main_job: {text}", flush=True)


def node_params(params_file: Path) -> dict:
    """The values of a sportscal parameter YAML (wildcard and node sections merged)."""
    data = yaml.safe_load(params_file.read_text()) or {}
    out: dict = {}
    for key in ("/**", "/**/detector", "/**/calibrator", "detector", "calibrator",
                "/camera/detector", "/camera/calibrator"):
        section = data.get(key) or {}
        out.update(section.get("ros__parameters") or {})
    return out


@dataclass(frozen=True)
class JobSetup:
    """The resolved set-up of one run."""

    params_file: Path
    sport: str
    detector: str
    database: str
    feature: str | None
    """Feature override passed to the calibrator (None: the database's own)."""
    fallback_database: str | None

    def calibrator_args(self) -> list[str]:
        args = ["-p", f"sport:={self.sport}", "-p", f"database:={self.database}"]
        if self.feature:
            args += ["-p", f"feature:={self.feature}"]
        if self.fallback_database:
            args += ["-p", f"fallback_database:={self.fallback_database}"]
        return args


def resolve(params_file: str | None, sport: str | None, detector: str | None,
            database: str | None, feature: str | None) -> JobSetup:
    """The set-up of a run from the command line (see the module docstring); SystemExit with
    a message for a missing file or an unusable feature."""
    path = Path(params_file) if params_file else DEFAULT_PARAMS
    if not path.is_file():
        raise SystemExit(f"main_job: error: no parameter file {path}")
    params = node_params(path)
    sport = sport or params.get("sport") or "soccer"
    if detector is None:
        detector = params.get("detector") if params_file and params.get("detector") \
            else default_detector(sport)
    prior = params.get("prior") or None
    given = database or os.environ.get("SPORTSCAL_DATABASE")
    if given:
        if not Path(given).is_file():
            raise SystemExit(f"main_job: error: no such database: {given}")
        return JobSetup(path, sport, detector, str(Path(given).resolve()), None, None)
    from sportscal_core.features import default_feature, load_feature
    name = feature or params.get("feature") or default_feature(sport)
    override = feature
    try:
        load_feature(name, sport)
    except (ValueError, OSError) as exc:
        if name != "deep":
            raise SystemExit(f"main_job: error: feature {name!r}: {exc}") from exc
        log(f"warning: feature 'deep' is not available ({exc}); using the HOG feature")
        name = override = "hog"
    db = default_database(sport, name, prior, "database")
    from sportscal_core.calibrator_setup import CalibratorSetup
    fallback = CalibratorSetup(sport, prior, None, feature or params.get("feature") or None,
                               fallback=params.get("fallback_feature") or "default"
                               ).fallback_feature()
    fallback_db = default_database(sport, fallback, prior, "fallback database") \
        if fallback else None
    return JobSetup(path, sport, detector, db, override, fallback_db)


def default_database(sport: str, feature: str, prior: str | None, what: str) -> str:
    """Path of the cached default database of ``feature``, built here first if missing."""
    from sportscal_core.database import default_database_path, load_or_build_default
    path = default_database_path(sport, feature, prior=prior)
    if path.is_file():
        log(f"default {what}: {path}")
    else:
        hint = " (set SPORTSCAL_DATABASE to use another)" if what == "database" else ""
        log(f"building the default {sport} {what} ({feature}) once into {path}; this takes "
            f"minutes{hint}")
    t0 = time.perf_counter()
    db = load_or_build_default(sport, feature, prior=prior, progress=sys.stderr.isatty())
    log(f"{what} ready: {len(db)} poses, {feature} ({time.perf_counter() - t0:.1f} s)")
    del db
    return str(path)
