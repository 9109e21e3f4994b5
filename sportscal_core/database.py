"""Feature-pose database (Chen & Little, Sec. III): cameras from a venue prior, their features.

Building: ``prior.sample(n, seed)`` cameras -> edge images rendered at the feature's input size
(320 x 180, 1 px antialiased lines, ``iter_render_edges`` in batches) -> ``feature.embed`` ->
(N, D) float32 features beside the (N, 7) float64 ``CameraBatch.as_array()`` parameters
(f px at ``image_size``, pan, tilt, roll rad, centre m).

Query: brute force. Features are L2 normalised, so the squared distance is
``|q|^2 + |x|^2 - 2 q.x`` (= ``2 - 2 q.x`` for unit rows): one matmul per block of queries and
``argpartition`` for the k nearest (100k x 16-D: about a millisecond per query). Features
ordered by variance (``hog-pca``: principal components) are first ranked on their leading
:data:`LEAD_DIMS` dimensions, and the best :data:`LEAD_POOL` of those exactly: a quarter of
the memory traffic, the same neighbours.

File: ONE ``.npz`` (``np.savez``): ``features``, ``cameras`` and ``meta``, a 0-d unicode array
holding JSON (format tag, sport, prior, feature description, image size, seed, ...). Loading
uses ``np.load(allow_pickle=False)``, so a database file never runs code; a missing file raises
FileNotFoundError and a malformed one ValueError, both naming the path and the reason.

Default databases are cached under ``$SPORTSCAL_CACHE`` (else ``~/.cache/sportscal``), keyed
by sport, prior, feature (weights hash), size and seed: :func:`load_or_build_default`.
"""
from __future__ import annotations

import hashlib
import json
import os
import sys
import time
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .camera import CameraBatch
from .features import EdgeFeature, load_feature
from .features.rendered import embed_rendered
from .npz_files import open_npz
from .fields import load_template
from .prior import DEFAULT_PRIOR, VenuePrior, load_prior

__all__ = ["FORMAT", "FeatureDatabase", "build_database", "default_cache_dir",
           "default_database_path", "load_or_build_default", "feature_tag", "retrieval_check"]

FORMAT = "sportscal-feature-db-v2"
"""v2: camera rolls about the optical axis (:func:`~sportscal_core.camera.ptz_rotation`); a
v1 file's rolls turned about the field's Y axis, so its poses are refused."""
_QUERY_BLOCK = 1 << 24  # floats of the (queries x database) distance block
_GEMM_MIN_QUERIES = 16  # fewer queries: blocked single-threaded gemv (see _dots)
_GEMV_BLOCK = 1 << 17  # elements per gemv block: OpenBLAS stays on the calling thread below ~2^18
LEAD_DIMS = 16
"""Leading dimensions of variance-ordered (PCA) features that pre-rank a query."""
LEAD_POOL = 512
"""Entries of the pre-ranking ranked again on all dimensions."""


@dataclass(eq=False)
class FeatureDatabase:
    """Features (N, D) float32 of N cameras (N, 7) float64 (``CameraBatch.as_array`` columns).

    ``image_size`` (w, h) is the image the camera parameters refer to (focal length in its
    pixels; the prior's image size), ``prior`` the prior's ``to_dict()``, ``feature_info`` the
    feature's ``describe()``, ``meta`` the rest (seed, render size, line width, build time...).
    """

    features: np.ndarray
    cameras: np.ndarray
    image_size: tuple[int, int]
    sport: str
    prior: dict
    feature_info: dict
    meta: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.features = np.ascontiguousarray(self.features, dtype=np.float32)
        self.cameras = np.ascontiguousarray(self.cameras, dtype=np.float64)
        if self.features.ndim != 2 or self.cameras.ndim != 2 or self.cameras.shape[1] != 7 \
                or len(self.features) != len(self.cameras):
            raise ValueError(f"database needs features (N, D) and cameras (N, 7), got "
                             f"{self.features.shape} and {self.cameras.shape}")
        self.image_size = (int(self.image_size[0]), int(self.image_size[1]))
        self._half_sq = 0.5 * np.einsum("ij,ij->i", self.features, self.features)
        self._lead = None
        if self.feature_info.get("kind") == "pca" and self.dim > LEAD_DIMS \
                and len(self) > 4 * LEAD_POOL:
            self._lead = np.ascontiguousarray(self.features[:, :LEAD_DIMS])
            self._lead_half_sq = 0.5 * np.einsum("ij,ij->i", self._lead, self._lead)

    def __len__(self) -> int:
        return len(self.features)

    @property
    def dim(self) -> int:
        """Feature length D."""
        return self.features.shape[1]

    def query(self, features: np.ndarray, k: int = 1) -> tuple[np.ndarray, np.ndarray]:
        """k nearest database entries of each query feature (Q, D) (or (D,)).

        Returns ``indices`` (Q, k) int64 and squared Euclidean ``distances`` (Q, k) float32,
        nearest first (``k`` is capped at the database size).
        """
        q = np.asarray(features, dtype=np.float32)
        if q.ndim == 1:
            q = q[None]
        if q.ndim != 2 or q.shape[1] != self.dim:
            raise ValueError(f"query features must be (Q, {self.dim}), got {np.shape(features)}")
        n = len(self)
        if n == 0:
            raise ValueError("query on an empty database")
        k = max(1, min(int(k), n))
        if self._lead is not None and len(q) < _GEMM_MIN_QUERIES and k <= LEAD_POOL // 4:
            idx = np.stack([self._prefiltered(row, k) for row in q])
        else:
            idx = np.empty((len(q), k), dtype=np.int64)
            block = max(1, _QUERY_BLOCK // n)
            for s in range(0, len(q), block):
                e = min(s + block, len(q))
                # rank by |x|^2 / 2 - q.x: the squared distance less constants of the query
                score = _dots(self.features, q[s:e])  # (b, N)
                np.subtract(self._half_sq, score, out=score)
                idx[s:e] = _smallest(score, k)
        diff = self.features[idx] - q[:, None, :]  # exact distances of the k selected
        dist = np.einsum("qkd,qkd->qk", diff, diff).astype(np.float32)
        return idx, dist

    def _prefiltered(self, q: np.ndarray, k: int) -> np.ndarray:
        """(k,) nearest of one query (D,): pre-ranked on the leading dimensions."""
        lead = _dots(self._lead, q[None, :LEAD_DIMS])
        np.subtract(self._lead_half_sq, lead, out=lead)
        pool = np.argpartition(lead[0], LEAD_POOL - 1)[:LEAD_POOL]
        score = self._half_sq[pool] - self.features[pool] @ q
        return pool[_smallest(score[None], k)[0]]

    def camera_batch(self, indices: np.ndarray | None = None) -> CameraBatch:
        """The cameras (all, or ``indices``) as a :class:`CameraBatch` at ``image_size``."""
        a = self.cameras if indices is None else self.cameras[np.asarray(indices)]
        return CameraBatch.from_array(np.atleast_2d(a), self.image_size)

    def load_feature(self) -> EdgeFeature:
        """The feature this database was built with (weights hash checked)."""
        return load_feature(self.feature_info, self.sport)

    def metadata(self) -> dict:
        """The JSON stored in the file."""
        return {"format": FORMAT, "sport": self.sport, "image_size": list(self.image_size),
                "prior": self.prior, "feature": self.feature_info, "meta": self.meta}

    def save(self, path: str | Path) -> Path:
        """Write ONE .npz file (atomically: a temporary file renamed into place)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
        try:
            with open(tmp, "wb") as f:
                np.savez(f, features=self.features, cameras=self.cameras,
                         meta=np.array(json.dumps(self.metadata())))
            tmp.replace(path)
        finally:
            if tmp.exists():
                tmp.unlink()
        return path

    @classmethod
    def load(cls, path: str | Path) -> "FeatureDatabase":
        """Read a file written by :meth:`save` (``np.load(allow_pickle=False)``).

        ``features`` and ``cameras`` are memory-mapped read-only from the file (``np.savez``
        stores them uncompressed): nothing is copied, pages are read on first use and shared
        by every process that loads the same file (a copy is made only for a compressed
        ``.npz``). The validity checks below read every page once."""
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"feature database not found: {path}")
        try:
            with open_npz(path) as z:
                missing = {"features", "cameras", "meta"} - set(z.files)
                if missing:
                    raise ValueError(f"missing arrays {sorted(missing)}")
                meta_arr = z["meta"]
                features, cameras = (_mapped_member(path, z, name)
                                     for name in ("features", "cameras"))
        except (ValueError, OSError, zipfile.BadZipFile, EOFError, KeyError) as exc:
            raise ValueError(f"cannot read feature database {path}: {exc}") from exc
        try:
            if meta_arr.shape != () or meta_arr.dtype.kind != "U":
                raise ValueError("meta is not a JSON string")
            meta = json.loads(str(meta_arr))
            if isinstance(meta, dict) and meta.get("format") == "sportscal-feature-db-v1":
                raise ValueError("built with the earlier camera model (roll before pan); "
                                 "build it again")
            if not isinstance(meta, dict) or meta.get("format") != FORMAT:
                raise ValueError(f"not a sportscal feature database (format {FORMAT!r})")
            if features.dtype != np.float32 or cameras.dtype != np.float64:
                raise ValueError(f"features must be float32 and cameras float64, got "
                                 f"{features.dtype} and {cameras.dtype}")
            if not np.all(np.isfinite(features)) or not np.all(np.isfinite(cameras)):
                raise ValueError("non-finite values")
            info = meta["feature"]
            if not isinstance(info, dict):
                raise ValueError("no feature description")
            if features.ndim != 2 or features.shape[1] != int(info.get("dim", -1)):
                raise ValueError(f"features {features.shape} do not match the feature "
                                 f"description (dim {info.get('dim')})")
            return cls(features, cameras, tuple(meta["image_size"]), str(meta["sport"]),
                       dict(meta["prior"]), dict(info), dict(meta.get("meta") or {}))
        except (ValueError, KeyError, TypeError, json.JSONDecodeError) as exc:
            raise ValueError(f"malformed feature database {path}: {exc}") from exc


_NPY_HEADERS = {(1, 0): np.lib.format.read_array_header_1_0,
                (2, 0): np.lib.format.read_array_header_2_0}


def _mapped_member(path: Path, npz, name: str) -> np.ndarray:
    """Array ``name`` of the open .npz ``npz`` (at ``path``), memory-mapped read-only when it
    is stored uncompressed (its .npy bytes then lie as they are inside the zip), else read."""
    info = npz.zip.getinfo(f"{name}.npy")
    if info.compress_type != zipfile.ZIP_STORED:
        return npz[name]
    with open(path, "rb") as f:
        f.seek(info.header_offset)
        local = f.read(30)  # the local file header; its name and extra field follow
        if len(local) != 30 or local[:4] != b"PK\x03\x04":
            raise ValueError(f"bad zip entry {name}.npy")
        start = info.header_offset + 30 + int.from_bytes(local[26:28], "little") \
            + int.from_bytes(local[28:30], "little")
        f.seek(start)
        read_header = _NPY_HEADERS.get(np.lib.format.read_magic(f))
        if read_header is None:
            return npz[name]
        shape, fortran, dtype = read_header(f)
        offset = f.tell()
    if dtype.hasobject:
        raise ValueError(f"{name} holds Python objects")
    if offset + dtype.itemsize * int(np.prod(shape)) > start + info.file_size:
        raise ValueError(f"{name}.npy is shorter than its header says")
    return np.memmap(path, dtype=dtype, mode="r", offset=offset, shape=shape,
                     order="F" if fortran else "C")


def _dots(features: np.ndarray, q: np.ndarray) -> np.ndarray:
    """(b, N) dot products of queries (b, D) with every row of ``features`` (N, D).

    Few queries: one matrix-vector product per block of rows, each small enough for OpenBLAS
    to run it on the calling thread (a multi-threaded call waits ~8-12 ms for its helper
    threads on a busy 2-core machine, 30x the work). Many: one GEMM.
    """
    if len(q) >= _GEMM_MIN_QUERIES:
        return q @ features.T
    n, dim = features.shape
    out = np.empty((len(q), n), dtype=np.float32)
    rows = max(1, _GEMV_BLOCK // dim)
    for i in range(len(q)):
        for s in range(0, n, rows):
            np.dot(features[s:s + rows], q[i], out=out[i, s:s + rows])
    return out


def _smallest(score: np.ndarray, k: int) -> np.ndarray:
    """(b, k) column indices of the k smallest scores of each row of (b, N), ascending."""
    n = score.shape[1]
    if k == 1:
        return np.argmin(score, axis=1)[:, None]
    part = (np.argpartition(score, k - 1, axis=1)[:, :k] if k < n
            else np.broadcast_to(np.arange(n), (len(score), n)))
    order = np.argsort(np.take_along_axis(score, part, axis=1), axis=1, kind="stable")
    return np.take_along_axis(part, order, axis=1)


def _resolve(feature: EdgeFeature | str, prior: VenuePrior | str | None, template: Any,
             sport: str | None = None) -> tuple[EdgeFeature, VenuePrior, Any]:
    if isinstance(prior, str) or prior is None:
        if prior is None:
            if sport is None:
                raise ValueError("give a prior or a sport")
            prior = DEFAULT_PRIOR.get(sport, sport)
        prior = load_prior(prior)
    sport = sport or prior.sport
    if feature is None or isinstance(feature, (str, Path)):
        feature = load_feature(feature, sport)
    if template is None or isinstance(template, str):
        template = load_template(template or prior.sport)
    return feature, prior, template


def build_database(feature: EdgeFeature | str, prior: VenuePrior | str, template: Any = None,
                   n: int = 100_000, seed: int = 0, batch: int = 1024, progress: bool = True,
                   workers: int | None = None, line_width_px: float | None = None
                   ) -> FeatureDatabase:
    """Sample ``n`` cameras from ``prior`` (``seed``), render and embed them.

    ``feature``: an EdgeFeature or a :func:`load_feature` name/path; ``prior``: a VenuePrior or
    a prior name/path; ``template``: a field template or sport name (default: the prior's
    sport). Images are rendered at ``feature.input_size`` in batches of ``batch`` on
    ``workers`` threads (default: all CPUs), with ``line_width_px`` (default 1 px at 320 px).
    """
    feature, prior, template = _resolve(feature, prior, template)
    n = int(n)
    if n < 1:
        raise ValueError(f"database size must be positive, got {n}")
    t0 = time.perf_counter()
    cams = prior.sample(n, seed=seed)
    feats = embed_rendered(feature, cams, template, batch, workers, line_width_px,
                           f"build-db {feature.name}" if progress else None)
    build_s = time.perf_counter() - t0
    meta = {"size": n, "seed": int(seed), "render_size": list(feature.input_size),
            "line_width_px": line_width_px, "build_s": round(build_s, 2),
            "created_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}
    return FeatureDatabase(feats, cams.as_array(), prior.image_size, prior.sport,
                           prior.to_dict(), feature.describe(), meta)


# --------------------------------------------------------------------------- default cache


def default_cache_dir() -> Path:
    """``$SPORTSCAL_CACHE`` if set, else ``~/.cache/sportscal``."""
    env = os.environ.get("SPORTSCAL_CACHE")
    return Path(env).expanduser() if env else Path.home() / ".cache" / "sportscal"


def feature_tag(feature: EdgeFeature) -> str:
    """``<name>-<12 hex>``: a hash of the feature's description (siamese: incl. weights hash)."""
    info = {k: v for k, v in feature.describe().items() if k != "weights"}
    digest = hashlib.sha256(json.dumps(info, sort_keys=True).encode()).hexdigest()
    return f"{feature.name}-{digest[:12]}"


def _prior_tag(prior: VenuePrior) -> str:
    digest = hashlib.sha256(json.dumps(prior.to_dict(), sort_keys=True).encode()).hexdigest()
    return f"{prior.name}-{digest[:8]}"


def default_database_path(sport: str, feature: EdgeFeature | str | None = None,
                          size: int = 100_000, seed: int = 0,
                          prior: VenuePrior | str | None = None) -> Path:
    """Cache file of the default database of ``sport`` (prior: the sport's bundled one)."""
    feature, prior, _ = _resolve(feature, prior, sport, sport)
    name = f"db_{sport}_{_prior_tag(prior)}_{feature_tag(feature)}_n{int(size)}_s{int(seed)}.npz"
    return default_cache_dir() / name


def load_or_build_default(sport: str, feature: EdgeFeature | str | None = None,
                          size: int = 100_000, progress: bool = True, seed: int = 0,
                          prior: VenuePrior | str | None = None) -> FeatureDatabase:
    """The cached default database of ``sport``; built (once, with a message) when missing.

    A cached file that cannot be read is rebuilt.
    """
    feature, prior_obj, template = _resolve(feature, prior, sport, sport)
    path = default_database_path(sport, feature, size, seed, prior_obj)
    if path.is_file():
        try:
            return FeatureDatabase.load(path)
        except ValueError as exc:
            print(f"sportscal: rebuilding unreadable cached database ({exc})", file=sys.stderr)
    print(f"sportscal: building the default {sport} feature database once ({size} poses, "
          f"feature {feature.name}, prior {prior_obj.name}) -> {path}", file=sys.stderr)
    db = build_database(feature, prior_obj, template, size, seed, progress=progress)
    db.save(path)
    return db


# --------------------------------------------------------------------------- evaluation


def retrieval_check(feature: EdgeFeature | str, prior: VenuePrior | str = "worldcup",
                    template: Any = None, db_size: int = 10_000, n_query: int = 500,
                    seed: int = 0, query_seed: int = 12345, augment: bool = False,
                    database: FeatureDatabase | None = None, progress: bool = False) -> dict:
    """Nearest-neighbour retrieval figures of a feature on synthetic queries from ``prior``.

    Database: ``db_size`` cameras (``seed``); queries: ``n_query`` other cameras of the same
    prior (``query_seed``), rendered like the database (with ``augment``: corrupted like real
    detections, :func:`sportscal_core.features.training.augment_edges`). Reports the share of
    queries whose nearest neighbour is *similar* (paper thresholds), the share for which any
    database camera is similar (the ceiling of that figure), median |dpan|, |dtilt| (deg),
    |df| (px) of the nearest neighbour and its mean/median IoU_part against the query camera.
    """
    from .engine import render_edges
    from .features.pairs import augment_edges, similar
    from .metrics import iou_part

    feature, prior, template = _resolve(feature, prior, template)
    t0 = time.perf_counter()
    db = database or build_database(feature, prior, template, db_size, seed, progress=progress)
    build_s = time.perf_counter() - t0
    q = prior.sample(n_query, seed=query_seed)
    imgs = render_edges(q.homographies(feature.input_size), template, feature.input_size,
                        workers=2)
    if augment:
        rng = np.random.default_rng(query_seed)
        for im in imgs:
            augment_edges(im, rng)
    t1 = time.perf_counter()
    idx, _ = db.query(feature.embed(imgs), k=1)
    query_s = time.perf_counter() - t1
    qa, nn = q.as_array(), db.cameras[idx[:, 0]]
    width = float(prior.image_size[0])
    hit = similar(qa, nn, width)
    reachable = np.zeros(n_query, dtype=bool)
    for i in range(n_query):
        reachable[i] = similar(np.broadcast_to(qa[i], db.cameras.shape), db.cameras, width).any()
    rect = (0.0, 0.0, float(template.length), float(template.width))
    hq, hn = q.homographies(), db.camera_batch(idx[:, 0]).homographies()
    iou = np.array([iou_part(hn[i], hq[i], prior.image_size, rect) for i in range(n_query)])
    dpan = np.degrees(np.abs(np.angle(np.exp(1j * (qa[:, 1] - nn[:, 1])))))
    return {"feature": feature.name, "dim": feature.dim, "db_size": len(db), "queries": n_query,
            "augmented_queries": bool(augment),
            "nn_similar_share": float(hit.mean()), "any_similar_share": float(reachable.mean()),
            "median_pan_err_deg": float(np.median(dpan)),
            "median_tilt_err_deg": float(np.median(np.degrees(np.abs(qa[:, 2] - nn[:, 2])))),
            "median_focal_err_px": float(np.median(np.abs(qa[:, 0] - nn[:, 0]))),
            "mean_iou_part": float(iou.mean()), "median_iou_part": float(np.median(iou)),
            "db_build_s": round(build_s, 2), "embed_query_s": round(query_s, 3)}
