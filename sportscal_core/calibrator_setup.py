"""Build a :class:`~sportscal_core.pipeline.Calibrator` from names and paths (CLI, benches,
ROS nodes): one place that loads the database, feature, template and detector, once."""
from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

from . import center_fit
from .database import FeatureDatabase, load_or_build_default
from .detect import load_detector, resolve_detector
from .features import default_fallback, default_feature
from .fields import load_template
from .mount import Mount
from .pipeline import Calibrator, CalibratorConfig


def add_mount_arguments(p) -> None:
    """--mount and --mount-file of the commands that build a calibrator."""
    p.add_argument("--mount", metavar="X,Y,Z[,TOL]",
                   help="the camera's surveyed position in the field frame (m) and its "
                        "tolerance (m, default 1): candidates are moved there and the centre "
                        "is held within the tolerance (msg_docs/mount.md)")
    p.add_argument("--mount-file", metavar="SURVEY.yaml",
                   help="the same from a survey file (center_m, tolerance_m, name)")


def mount_from_arguments(args) -> Mount | None:
    """The mount of --mount or --mount-file, or None (ValueError for both or a bad one)."""
    if args.mount is not None and args.mount_file is not None:
        raise ValueError("give --mount or --mount-file, not both")
    if args.mount is not None:
        return Mount.parse(args.mount)
    return None if args.mount_file is None else Mount.from_file(args.mount_file)


def add_fallback_arguments(p) -> None:
    """--fallback and --fallback-database of the commands that build a calibrator."""
    p.add_argument("--fallback", default="default",
                   help="feature of a second database searched when the first answer is not "
                        "trusted: default (the sport's: hog-pca for soccer; with --database "
                        "only if --fallback-database is given), a feature name, or none")
    p.add_argument("--fallback-database", help="database file of the fallback (default: its "
                                               "cached default, built on first use)")


@dataclass(frozen=True)
class CalibratorSetup:
    """What to load; picklable, so worker processes can load their own copy."""

    sport: str = "soccer"
    prior: str | None = None
    """Venue prior name or YAML (default: the sport's); used when building a database."""
    database: str | None = None
    """Database file; None: the sport's cached default (built on first use)."""
    feature: str | None = None
    """Feature for the default database (None: the sport's; a given database records its
    own)."""
    detector: str | None = "default"
    """Marking detector for RGB frames: a registry name, ``"default"`` (the sport's,
    :data:`~sportscal_core.detect.DEFAULT_DETECTOR`), or None for edge images only."""
    config: CalibratorConfig = CalibratorConfig()
    fallback: str | None = "default"
    """Feature of a second database searched when the first answer is not trusted
    (:class:`Calibrator` ``fallback``): ``"default"``: the sport's (DEFAULT_FALLBACK:
    ``hog-pca`` for soccer) with the default database only; a feature name: that one;
    None or ``"none"``: none. Same as the first feature: none."""
    fallback_database: str | None = None
    """Database file of the fallback; None: its cached default (built on first use)."""
    mount: Mount | None = None
    """The camera's surveyed position (:mod:`~sportscal_core.mount`); None: search every
    position of the prior."""

    def fallback_feature(self) -> str | None:
        """The fallback's feature name, or None when there is none."""
        if self.fallback == "default":
            if self.database is not None and self.fallback_database is None:
                return None  # a given database is used alone unless paired explicitly
            name = default_fallback(self.sport)
        else:
            name = None if self.fallback in (None, "none") else self.fallback
        primary = self.feature or default_feature(self.sport)
        return None if name is None or (self.database is None and name == primary) else name

    def detector_name(self) -> str | None:
        """The marking detector's registry name (the sport's for ``"default"``)."""
        return resolve_detector(self.detector, self.sport)

    def check(self) -> None:
        """Fail early with a clear error (missing database file, unknown names)."""
        for path in (self.database, self.fallback_database):
            if path is not None and not Path(path).is_file():
                raise FileNotFoundError(f"no such database: {path}")
        load_template(self.sport)
        if self.detector is not None:
            load_detector(self.detector_name())

    def load_database(self) -> FeatureDatabase:
        """The given database, or the cached default of the sport."""
        if self.database is not None:
            db = FeatureDatabase.load(self.database)
        else:
            db = load_or_build_default(self.sport, self.feature, prior=self.prior)
        if db.sport != self.sport:
            raise ValueError(f"database {self.database} is for {db.sport}, not {self.sport}")
        return db

    def load_fallback(self) -> FeatureDatabase | None:
        """The fallback's database (given, or the cached default of its feature), or None."""
        name = self.fallback_feature()
        if name is None:
            return None
        try:
            db = (FeatureDatabase.load(self.fallback_database) if self.fallback_database
                  else load_or_build_default(self.sport, name, prior=self.prior))
        except ValueError as exc:
            raise ValueError(f"fallback {name!r}: {exc}") from exc
        except FileNotFoundError as exc:
            raise FileNotFoundError(f"fallback {name!r}: {exc}") from exc
        if db.sport != self.sport:
            raise ValueError(f"fallback database {self.fallback_database} is for {db.sport}, "
                             f"not {self.sport}")
        return db

    def loaded(self, timings: dict[str, float] | None = None) -> Calibrator:
        """A ready calibrator (models loaded once, kernels compiled: see
        :meth:`Calibrator.warm_up` and, for a tracker's centre fits,
        :func:`~sportscal_core.center_fit.warm_up`). ``timings``, if given, receives the
        seconds of each step (``database``, ``fallback``, ``models``, ``warm_up``)."""
        clock = _Stopwatch(timings)
        db = self.load_database()
        clock.lap("database")
        fb = self.load_fallback()
        clock.lap("fallback")
        template = load_template(self.sport)
        detector = load_detector(self.detector_name()) if self.detector is not None else None
        fallback = None if fb is None else Calibrator(fb, fb.load_feature(), template,
                                                      self.config, mount=self.mount)
        cal = Calibrator(db, db.load_feature(), template, self.config, detector, fallback,
                         self.mount)
        clock.lap("models")
        cal.warm_up()
        center_fit.warm_up(template, db.camera_batch([0])[0])
        clock.lap("warm_up")
        return cal


class _Stopwatch:
    """Seconds between successive :meth:`lap` calls, into a dict (None: not recorded)."""

    def __init__(self, out: dict[str, float] | None):
        self.out, self.t = out, time.perf_counter()

    def lap(self, name: str) -> None:
        now = time.perf_counter()
        if self.out is not None:
            self.out[name] = now - self.t
        self.t = now
