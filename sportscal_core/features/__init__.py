"""Edge features for the feature-pose database: the siamese network and the HOG baseline.

``load_feature("deep")`` gives the bundled siamese network of a sport, ``load_feature("hog")``
the HOG baseline, ``load_feature("path/to/weights.pt")`` a trained network, and
``load_feature(db.feature_info)`` the feature a database was built with.
"""
from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from .base import EdgeFeature, l2_normalise, prepare_edges
from .hog import HogFeature
from .siamese import (MODEL_DIR, SiameseBranch, SiameseFeature, bundled_weights, load_siamese,
                      save_siamese)

__all__ = ["EdgeFeature", "HogFeature", "SiameseBranch", "SiameseFeature", "FEATURE_NAMES",
           "load_feature", "load_siamese", "save_siamese", "bundled_weights", "prepare_edges",
           "l2_normalise"]

FEATURE_NAMES = ("deep", "hog")
"""Names :func:`load_feature` knows besides weight-file paths."""

_HOG_KEYS = ("cell", "block_cells", "bins", "truncation_px", "threshold")


def load_feature(spec: str | Path | Mapping[str, Any] = "deep",
                 sport: str = "soccer") -> EdgeFeature:
    """An edge feature by name, weight-file path, or ``describe()`` dict.

    * ``"deep"``: the bundled siamese weights of ``sport`` (``models/siamese_<sport>.pt``).
    * ``"hog"``: the HOG baseline with default parameters.
    * a path (``*.pt``): siamese weights trained with ``sportscal train-features``.
    * a dict from ``feature.describe()`` (e.g. ``FeatureDatabase.feature_info``): the same
      feature again; for siamese weights the file's SHA-256 must match the recorded one.

    Raises ValueError (unknown name, weights of another network, hash mismatch) or
    FileNotFoundError (weights missing).
    """
    if isinstance(spec, Mapping):
        return _from_info(spec, sport)
    s = str(spec)
    if s == "hog":
        return HogFeature()
    if s == "deep":
        path = bundled_weights(sport)
        if not path.is_file():
            raise ValueError(f"no bundled siamese weights for {sport!r} ({path} is missing); "
                             f"train them with `sportscal train-features --sport {sport}`")
        return load_siamese(path)
    path = Path(s)
    if path.suffix in (".pt", ".pth") or path.exists():
        return load_siamese(path)
    raise ValueError(f"unknown feature {s!r}: use one of {', '.join(FEATURE_NAMES)} "
                     "or a path to siamese weights (.pt)")


def _from_info(info: Mapping[str, Any], sport: str) -> EdgeFeature:
    kind = info.get("kind")
    if kind == "hog":
        size = info.get("input_size", (320, 180))
        return HogFeature(tuple(size), **{k: info[k] for k in _HOG_KEYS if k in info})
    if kind == "siamese":
        weights = info.get("weights")
        if not isinstance(weights, str):
            raise ValueError("feature description has no weight file")
        path = MODEL_DIR / weights[len("bundled:"):] if weights.startswith("bundled:") \
            else Path(weights)
        feature = load_siamese(path)
        want = info.get("sha256")
        if want and feature.sha256 != want:
            raise ValueError(f"{path}: weights differ from those the database was built with "
                             f"(sha256 {feature.sha256[:12]}... != {str(want)[:12]}...)")
        return feature
    raise ValueError(f"unknown feature kind {kind!r} in feature description")
