"""Build a :class:`~sportscal_core.pipeline.Calibrator` from names and paths (CLI, benches,
ROS nodes): one place that loads the database, feature, template and detector, once."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from .database import FeatureDatabase, load_or_build_default
from .detect import load_detector
from .fields import load_template
from .pipeline import Calibrator, CalibratorConfig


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
    detector: str | None = "classical"
    """Marking detector for RGB frames; None for edge images only."""
    config: CalibratorConfig = CalibratorConfig()

    def check(self) -> None:
        """Fail early with a clear error (missing database file, unknown names)."""
        if self.database is not None and not Path(self.database).is_file():
            raise FileNotFoundError(f"no such database: {self.database}")
        load_template(self.sport)
        if self.detector is not None:
            load_detector(self.detector)

    def load_database(self) -> FeatureDatabase:
        """The given database, or the cached default of the sport."""
        if self.database is not None:
            db = FeatureDatabase.load(self.database)
        else:
            db = load_or_build_default(self.sport, self.feature, prior=self.prior)
        if db.sport != self.sport:
            raise ValueError(f"database {self.database} is for {db.sport}, not {self.sport}")
        return db

    def loaded(self) -> Calibrator:
        """A ready calibrator (models loaded once, kernels compiled: see
        :meth:`Calibrator.warm_up`)."""
        db = self.load_database()
        detector = load_detector(self.detector) if self.detector is not None else None
        cal = Calibrator(db, db.load_feature(), load_template(self.sport), self.config,
                         detector)
        cal.warm_up()
        return cal
