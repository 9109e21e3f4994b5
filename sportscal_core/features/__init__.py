"""Edge features for the feature-pose database: the siamese network and the HOG baseline.

``load_feature("deep")`` gives the bundled siamese network of a sport, ``load_feature("hog")``
the HOG baseline, ``load_feature("hog-pca")`` HOG compressed to 128-D by the sport's bundled
PCA projection, ``load_feature("path/to/weights.pt")`` a trained network, and
``load_feature(db.feature_info)`` the feature a database was built with. Without a name, each
sport gets the feature that calibrates it best (:data:`DEFAULT_FEATURE`).
"""
from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from .base import EdgeFeature, l2_normalise, prepare_edges
from .hog import HogFeature
from .pca import PcaFeature, bundled_projection, fit_pca, load_pca, save_pca
from .siamese import SiameseFeature, bundled_weights, load_siamese, recorded_file

__all__ = ["EdgeFeature", "HogFeature", "PcaFeature", "SiameseBranch", "SiameseFeature",
           "FEATURE_NAMES", "DEFAULT_FEATURE", "DEFAULT_FALLBACK", "default_feature",
           "default_fallback", "load_feature", "fit_pca", "load_pca", "save_pca",
           "bundled_projection", "load_siamese", "save_siamese", "bundled_weights",
           "prepare_edges", "l2_normalise"]

FEATURE_NAMES = ("deep", "hog", "hog-pca")
"""Names :func:`load_feature` knows besides weight-file paths."""

DEFAULT_FEATURE = {"soccer": "deep", "basketball": "deep", "ice_hockey": "hog-pca",
                   "tennis": "hog-pca", "volleyball": "hog-pca"}
"""The feature each sport calibrates best with, from ``sportscal bench synthetic`` (IoU_part
mean within 5 m of the database centre, 1,000 test cameras): PCA-HOG for tennis (97.9
against 92.1 deep) and volleyball (99.1 against 98.0, trusting 98.2 % of frames against
93.7 %); ice hockey scores 99.4 with either (trusted 98.2 % against 97.7 %); the siamese
network for basketball (95.9 against HOG 94.8, measured before the priors gained
``min_view_width_m``; 99.85 with it). HOG matches the edge image itself,
which holds up better than the siamese feature (trained on pose similarity) when the camera
stands metres from where the database was rendered, a large share of the distance to an
indoor court. Soccer keeps the siamese network first (with ``hog-pca`` as its
:data:`DEFAULT_FALLBACK`): ``hog-pca`` alone calibrates as well on WorldCup
(clean 99.1 either; corrupted 98.7 against 97.9) and better 9-10 m away (91.4 against 89.7),
but it trusts fewer frames of the bundled match bag through the detector (233 of 250 against
239, same IoU) and costs 0.6-1 ms more per frame (100k poses: 8.5-8.7 ms median against 7.9
at 19:41)."""


_BUNDLED = {"deep": (bundled_weights, load_siamese, "siamese weights", "train-features"),
            "hog-pca": (bundled_projection, load_pca, "HOG projection", "fit-pca")}
"""Names of bundled per-sport features: (file of a sport, loader, what it is, command)."""


def __getattr__(name: str) -> Any:
    """The training side of the siamese feature (:mod:`.siamese_net`), imported with torch
    only when asked for: calibrating needs neither."""
    if name in ("SiameseBranch", "save_siamese"):
        from . import siamese_net
        return getattr(siamese_net, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def default_feature(sport: str) -> str:
    """Name of :data:`DEFAULT_FEATURE` of ``sport`` (``"deep"`` for sports not listed)."""
    return DEFAULT_FEATURE.get(sport, "deep")


DEFAULT_FALLBACK = {"soccer": "hog-pca"}
"""The feature of a second database a sport searches when its first answer is not trusted
(:class:`~sportscal_core.pipeline.Calibrator` ``fallback``). Soccer: the siamese answer
first (fast, and through the tracker it trusts the most frames of the bundled bag), PCA-HOG
where that fails: every bag frame calibrated alone from detector edges 89.9 -> 97.7 mean
IoU_part (192 -> 221 trusted), WorldCup corrupted 97.85 -> 98.46, no more wrong answers
trusted."""


def default_fallback(sport: str) -> str | None:
    """Name of :data:`DEFAULT_FALLBACK` of ``sport`` (None: no fallback)."""
    return DEFAULT_FALLBACK.get(sport)


def load_feature(spec: str | Path | Mapping[str, Any] | None = None,
                 sport: str = "soccer") -> EdgeFeature:
    """An edge feature by name, weight-file path, or ``describe()`` dict.

    * None: the sport's :func:`default_feature`.
    * ``"deep"``: the bundled siamese weights of ``sport`` (``models/siamese_<sport>.pt``).
    * ``"hog"``: the HOG baseline with default parameters.
    * ``"hog-pca"``: HOG projected by the bundled ``models/hog_pca_<sport>.npz``.
    * a path (``*.pt``): siamese weights trained with ``sportscal train-features``.
    * a path (``*.npz``): a HOG projection fitted with ``sportscal fit-pca --out``.
    * a dict from ``feature.describe()`` (e.g. ``FeatureDatabase.feature_info``): the same
      feature again; for siamese weights the file's SHA-256 must match the recorded one.

    Raises ValueError (unknown name, weights of another network, hash mismatch) or
    FileNotFoundError (weights missing).
    """
    if isinstance(spec, Mapping):
        return _from_info(spec, sport)
    s = default_feature(sport) if spec is None else str(spec)
    if s == "hog":
        return HogFeature()
    if s in _BUNDLED:
        where, load, what, make = _BUNDLED[s]
        path = where(sport)
        if not path.is_file():
            raise ValueError(f"no bundled {what} for {sport!r} ({path} is missing); make it "
                             f"with `sportscal {make} --sport {sport}`")
        return load(path)
    path = Path(s)
    if path.suffix == ".npz":
        return load_pca(path)
    if path.suffix in (".pt", ".pth") or path.exists():
        return load_siamese(path)
    raise ValueError(f"unknown feature {s!r}: use one of {', '.join(FEATURE_NAMES)}, a path "
                     "to siamese weights (.pt) or to a HOG projection (.npz)")


def _from_info(info: Mapping[str, Any], sport: str) -> EdgeFeature:
    kind = info.get("kind")
    if kind == "hog":
        return HogFeature.from_description(info)
    if kind == "pca":
        projection = info.get("projection")
        if not isinstance(projection, str):
            raise ValueError("feature description has no projection file")
        feature = load_pca(recorded_file(projection), _from_info(info.get("base") or {}, sport))
        _check_hash(feature.path, feature.sha256, info.get("sha256"), "projection file")
        return feature
    if kind == "siamese":
        weights = info.get("weights")
        if not isinstance(weights, str):
            raise ValueError("feature description has no weight file")
        feature = load_siamese(recorded_file(weights))
        _check_hash(feature.path, feature.sha256, info.get("sha256"), "weight file")
        return feature
    raise ValueError(f"unknown feature kind {kind!r} in feature description")


def _check_hash(path: Path, have: str, want: str | None, what: str) -> None:
    if want and have != want:
        raise ValueError(f"{path}: differs from the {what} the database was built with "
                         f"(sha256 {have[:12]}... != {str(want)[:12]}...)")
