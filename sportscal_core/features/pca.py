"""A long edge feature compressed by PCA: ``hog-pca``, the HOG baseline in 128 dimensions.

HOG of a 320 x 180 distance image has 4,320 dimensions: a 100k database would hold 1.7 GB
and a query would take ~50 ms on two cores. Projected onto its first principal components
(fitted on edge images rendered from the venue prior, ``sportscal fit-pca``) and
L2-normalised again, it keeps its retrieval (``bench synthetic --sport tennis``, 200 frames
within 5 m: IoU_part 98.6 % with 128 dims against 99.0 % with all 4,320; the bundled
projections keep 74-87 % of the variance) at 51 MB per 100k poses and ~1-2 ms per query.

Projection files (``.npz``): ``mean`` (D,) float32, ``basis`` (D, d) float16 (columns are
the principal directions), ``meta`` (JSON: base feature description, sport, prior, samples,
seed, explained variance).
"""
from __future__ import annotations

import json
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..npz_files import open_npz
from .base import EdgeFeature, l2_normalise
from .hog import HogFeature
from .rendered import embed_rendered
from .siamese import MODEL_DIR, file_sha256, recorded_path

__all__ = ["PcaFeature", "fit_pca", "load_pca", "save_pca", "bundled_projection"]


class PcaFeature:
    """:class:`~sportscal_core.features.base.EdgeFeature`: ``base`` features minus ``mean``,
    projected on ``basis`` (D, d), L2-normalised."""

    def __init__(self, base: EdgeFeature, mean: np.ndarray, basis: np.ndarray,
                 metadata: Mapping[str, Any] | None = None, path: str | Path | None = None,
                 sha256: str | None = None) -> None:
        mean = np.asarray(mean, dtype=np.float32).reshape(-1)
        basis = np.asarray(basis, dtype=np.float32)
        if basis.ndim != 2 or basis.shape[0] != base.dim or mean.shape[0] != base.dim \
                or not 1 <= basis.shape[1] <= base.dim:
            raise ValueError(f"PCA projection of shape {basis.shape} (mean {mean.shape}) does "
                             f"not fit {base.dim}-D {base.name} features")
        self.base, self.mean, self.basis = base, mean, np.ascontiguousarray(basis)
        self.name = f"{base.name}-pca"
        self.dim = int(basis.shape[1])
        self.input_size = base.input_size
        self.metadata = dict(metadata or {})
        self.path = None if path is None else Path(path)
        self.sha256 = sha256

    def embed(self, edges: np.ndarray) -> np.ndarray:
        """(N, dim) float32 unit features (all-zero rows for images without markings)."""
        return l2_normalise((self.base.embed(edges) - self.mean) @ self.basis)

    def describe(self) -> dict:
        return {"name": self.name, "kind": "pca", "dim": self.dim,
                "input_size": list(self.input_size), "base": self.base.describe(),
                "projection": recorded_path(self.path), "sha256": self.sha256,
                "sport": self.metadata.get("sport"), "prior": self.metadata.get("prior")}


def fit_pca(base: EdgeFeature, prior: Any, template: Any, samples: int = 20_000,
            dim: int = 128, seed: int = 0, progress: bool = True) -> PcaFeature:
    """Fit the projection on ``samples`` edge images rendered from cameras of ``prior``
    (a :class:`~sportscal_core.prior.VenuePrior`; ``seed``) like database entries."""
    if not 1 <= dim <= base.dim or samples < dim:
        raise ValueError(f"need 1 <= dim <= {base.dim} and samples >= dim, got dim {dim}, "
                         f"samples {samples}")
    t0 = time.perf_counter()
    feats = embed_rendered(base, prior.sample(int(samples), seed=seed), template,
                           progress=f"fit-pca {base.name}" if progress else None)
    mean = feats.mean(axis=0)
    _, sv, vt = np.linalg.svd(feats - mean, full_matrices=False)
    var = sv ** 2
    meta = {"base": base.describe(), "sport": prior.sport, "prior": prior.name,
            "samples": int(samples), "seed": int(seed),
            "explained_variance": round(float(var[:dim].sum() / var.sum()), 4),
            "fit_s": round(time.perf_counter() - t0, 1)}
    return PcaFeature(base, mean, vt[:dim].T, meta)


def save_pca(path: str | Path, feature: PcaFeature) -> Path:
    """Write a projection file (basis as float16: 1.1 MB for 4,320 x 128)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp.npz")
    np.savez_compressed(tmp, mean=feature.mean, basis=feature.basis.astype(np.float16),
                        meta=np.array(json.dumps(feature.metadata)))
    tmp.replace(path)
    return path


def load_pca(path: str | Path, base: EdgeFeature | None = None) -> PcaFeature:
    """A :class:`PcaFeature` from a projection file, of ``base`` (default: the HOG feature
    the file was fitted on).

    Raises FileNotFoundError when it is missing and ValueError when it is not a projection
    file or was fitted on another base feature."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"PCA projection not found: {path}")
    try:
        with open_npz(path) as z:
            mean, basis, meta = z["mean"], z["basis"], json.loads(str(z["meta"]))
    except (OSError, KeyError, ValueError) as exc:
        raise ValueError(f"{path}: not a sportscal PCA projection file ({exc})") from exc
    fitted_on = meta.get("base")
    if base is None:
        if not isinstance(fitted_on, dict) or fitted_on.get("kind") != "hog":
            raise ValueError(f"{path}: fitted on {fitted_on}, not on a HOG feature")
        base = HogFeature.from_description(fitted_on)
    if fitted_on != base.describe():
        raise ValueError(f"{path}: fitted on {fitted_on}, not on {base.describe()}")
    return PcaFeature(base, mean, basis, meta, path, file_sha256(path))


def bundled_projection(sport: str, base_name: str = "hog") -> Path:
    """Path of the bundled projection of ``sport`` (may not exist)."""
    return MODEL_DIR / f"{base_name}_pca_{sport}.npz"
