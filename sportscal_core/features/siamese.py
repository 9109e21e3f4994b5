"""The siamese edge-feature network of Chen & Little (Sec. III-B): its weight files and its
inference in numpy.

Branch network (both branches share it): input 1 x 180 x 320 (edges scaled to [0, 1]), five
stride-2 convolutions with kernels 7, 5, 3, 3, 3 (padding k // 2, ReLU; no batch norm, no max
pooling: the paper found both slightly harmful), which take 180 x 320 to 6 x 10, then a 6 x 10
convolution to 16 channels (a 1 x 1 map) and L2 normalisation: a 16-D unit feature.
Channel counts default to those of the reference implementation (SCCvSD): 4, 8, 16, 32, 16.

Training uses the torch module of :mod:`.siamese_net`; queries and database builds run
:class:`SiameseFeature`, the same network as im2col matrix products in numpy (within 1e-6 of
torch's output, test_features checks it), so a process that only calibrates never imports
torch (~190 MB of memory). Weight files are written with ``torch.save`` as a plain dict
(format tag, architecture, state_dict, metadata) and read here without torch by
:func:`~sportscal_core.tensor_files.read_tensor_dict`, which resolves only the names of
tensors and plain values: loading a weight file never runs code (DESIGN.md, "Safety of
inputs").
"""
from __future__ import annotations

import hashlib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .base import l2_normalise, prepare_edges
from ..tensor_files import read_tensor_dict

__all__ = ["SiameseFeature", "FORMAT", "KERNELS", "INPUT_SIZE", "DEFAULT_CHANNELS", "MODEL_DIR",
           "architecture", "bundled_weights", "load_siamese", "file_sha256", "recorded_path",
           "recorded_file"]

FORMAT = "sportscal-siamese-v1"
KERNELS = (7, 5, 3, 3, 3)
"""Kernel sizes of the five stride-2 convolutions (paper, Sec. III-B)."""
INPUT_SIZE = (320, 180)
"""(width, height) of the network input."""
DEFAULT_CHANNELS = (4, 8, 16, 32, 16)
FEATURE_DIM = 16
BATCH = 8
"""Images per numpy forward pass: the first layer's im2col matrix is 2.8 MB an image."""
_SINGLE_THREAD_MNK = 1 << 18
"""OpenBLAS runs an (m, k) x (k, n) product on the calling thread when m n k is at most
this (65536 x GEMM_MULTITHREAD_THRESHOLD 4)."""
MODEL_DIR = Path(__file__).resolve().parent.parent / "models"
"""Bundled model files: ``siamese_<sport>.pt``, ``hog_pca_<sport>.npz``."""


def architecture(channels: tuple[int, ...] = DEFAULT_CHANNELS, dim: int = FEATURE_DIM,
                 input_size: tuple[int, int] = INPUT_SIZE) -> dict:
    """JSON-able description of a branch, stored with its weights (ValueError for channel
    counts that do not fit :data:`KERNELS`)."""
    if len(channels) != len(KERNELS) or any(int(c) < 1 for c in channels):
        raise ValueError(f"need {len(KERNELS)} positive channel counts, got {channels}")
    w, h = int(input_size[0]), int(input_size[1])
    fw, fh = w, h
    for _ in KERNELS:
        fh, fw = (fh - 1) // 2 + 1, (fw - 1) // 2 + 1  # stride 2, 'same' padding
    return {"type": "siamese_branch", "kernels": list(KERNELS), "strides": 2,
            "channels": [int(c) for c in channels], "final_kernel": [fh, fw],
            "dim": int(dim), "input_size": [w, h],
            "activation": "relu", "batch_norm": False, "max_pool": False,
            "normalisation": "l2", "input_scale": "uint8 / 255"}


def _state_shapes(arch: dict) -> dict[str, tuple[int, ...]]:
    """state_dict names and shapes of a branch of ``arch`` (torch's, :mod:`.siamese_net`)."""
    shapes, c_in = {}, 1
    for i, (k, c) in enumerate(zip(KERNELS, arch["channels"])):
        shapes[f"features.{2 * i}.weight"] = (c, c_in, k, k)
        shapes[f"features.{2 * i}.bias"] = (c,)
        c_in = c
    shapes["head.weight"] = (arch["dim"], c_in, *arch["final_kernel"])
    shapes["head.bias"] = (arch["dim"],)
    return shapes


def recorded_path(path: Path | None) -> str | None:
    """How a feature description records a model file: ``bundled:<name>`` for a file of
    :data:`MODEL_DIR` (so a database stays valid when the package moves), else the path."""
    if path is None:
        return None
    bundled = MODEL_DIR / path.name
    return (f"bundled:{path.name}" if bundled.exists() and path.resolve() == bundled.resolve()
            else str(path))


def recorded_file(recorded: str) -> Path:
    """The file of a :func:`recorded_path`."""
    return MODEL_DIR / recorded[len("bundled:"):] if recorded.startswith("bundled:") \
        else Path(recorded)


def file_sha256(path: str | Path) -> str:
    """Hex SHA-256 of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


class SiameseFeature:
    """:class:`~sportscal_core.features.base.EdgeFeature` of trained siamese weights, run in
    numpy: ``state`` holds torch's state_dict of the branch as float32 arrays (names and
    shapes of ``architecture``, ValueError otherwise)."""

    name = "deep"

    def __init__(self, state: Mapping[str, np.ndarray], arch: dict,
                 metadata: Mapping[str, Any] | None = None, path: str | Path | None = None,
                 sha256: str | None = None, batch: int = BATCH) -> None:
        self.architecture = architecture(tuple(arch["channels"]), int(arch["dim"]),
                                         tuple(arch["input_size"]))
        shapes = _state_shapes(self.architecture)
        if set(state) != set(shapes) or any(np.shape(state[k]) != s for k, s in shapes.items()):
            got = {k: tuple(np.shape(v)) for k, v in state.items()}
            raise ValueError(f"weights do not fit the architecture: {got} instead of {shapes}")
        self.state = {k: np.array(state[k], dtype=np.float32) for k in shapes}
        for a in self.state.values():
            a.setflags(write=False)
        self.dim = self.architecture["dim"]
        self.input_size = tuple(self.architecture["input_size"])
        self.metadata = dict(metadata or {})
        self.path = None if path is None else Path(path)
        self.sha256 = sha256
        self.batch = int(batch)
        # convolutions as matrices (O, C k k) (im2col rows ordered (C, ky, kx)); the head's
        # (C h w, O)
        self._convs = [(self.state[f"features.{2 * i}.weight"].reshape(c, -1),
                        self.state[f"features.{2 * i}.bias"], k)
                       for i, (k, c) in enumerate(zip(KERNELS, self.architecture["channels"]))]
        self._head = (self.state["head.weight"].reshape(self.dim, -1).T, self.state["head.bias"])

    def embed(self, edges: np.ndarray) -> np.ndarray:
        """(N, 16) float32 unit features of uint8 edge images (h, w) / (N, h, w), any size,
        :attr:`batch` images at a time."""
        e = prepare_edges(edges, self.input_size)
        out = np.empty((len(e), self.dim), dtype=np.float32)
        for s in range(0, len(e), self.batch):
            out[s:s + self.batch] = self._forward(e[s:s + self.batch])
        return out

    def _forward(self, edges: np.ndarray) -> np.ndarray:
        """(n, 16) features of (n, H, W) uint8 images of the input size; maps (C, n, H, W)."""
        x = (edges.astype(np.float32) / np.float32(255.0))[None]
        for w, b, k in self._convs:
            x = _conv_relu(x, w, b, k)
        w, b = self._head
        return l2_normalise(x.transpose(1, 0, 2, 3).reshape(len(edges), -1) @ w + b)

    def describe(self) -> dict:
        return {"name": self.name, "kind": "siamese", "dim": self.dim,
                "input_size": list(self.input_size), "weights": recorded_path(self.path),
                "sha256": self.sha256, "architecture": self.architecture,
                "sport": self.metadata.get("sport"), "prior": self.metadata.get("prior")}


def _conv_relu(x: np.ndarray, w: np.ndarray, b: np.ndarray, k: int) -> np.ndarray:
    """ReLU of a k x k stride-2 convolution with zero padding k // 2 (torch's Conv2d): x
    (C, n, H, W) float32, w (O, C k k), b (O,) -> (O, n, H', W'), H' = (H - 1) // 2 + 1.
    im2col from the padded input's four polyphase parts (even/odd rows and columns: every
    kernel tap is then a contiguous window of one, copied for all channels at once), then one
    matrix product."""
    c, n, h, wd = x.shape
    p = k // 2
    ho, wo = (h - 1) // 2 + 1, (wd - 1) // 2 + 1
    padded = np.zeros((c, n, 2 * (ho + p), 2 * (wo + p)), np.float32)
    padded[:, :, p:p + h, p:p + wd] = x
    parts = [[np.ascontiguousarray(padded[:, :, r::2, q::2]) for q in (0, 1)] for r in (0, 1)]
    cols = np.empty((c, k, k, n, ho, wo), np.float32)
    for ky in range(k):
        for kx in range(k):
            part = parts[ky % 2][kx % 2]
            cols[:, ky, kx] = part[:, :, ky // 2:ky // 2 + ho, kx // 2:kx // 2 + wo]
    y = _on_this_thread_matmul(w, cols.reshape(c * k * k, n * ho * wo))
    y += b[:, None]
    np.maximum(y, 0.0, out=y)
    return y.reshape(-1, n, ho, wo)


def _on_this_thread_matmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a (m, k) @ b (k, n) float32 in column blocks small enough for OpenBLAS to compute on
    the calling thread (m n k <= 2^18): a threaded product waits for helper threads, up to
    tens of ms on a busy 2-core machine (a query's whole network: 48 ms against 2.6)."""
    out = np.empty((a.shape[0], b.shape[1]), np.float32)
    step = max(1, _SINGLE_THREAD_MNK // (a.shape[0] * a.shape[1]))
    for s in range(0, b.shape[1], step):
        np.matmul(a, b[:, s:s + step], out=out[:, s:s + step])
    return out


def load_siamese(path: str | Path, batch: int = BATCH) -> SiameseFeature:
    """A :class:`SiameseFeature` from a weight file (read without torch, never running code).

    Raises FileNotFoundError when the file is missing and ValueError naming the path and the
    reason when it is not a sportscal siamese weight file.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"siamese weights not found: {path}")
    blob = read_tensor_dict(path, FORMAT, "siamese weights")
    arch = blob.get("architecture")
    try:
        if not isinstance(arch, dict):
            raise ValueError("no architecture description")
        if tuple(arch["kernels"]) != KERNELS:
            raise ValueError(f"kernels {arch['kernels']} are not {list(KERNELS)}")
        state = blob["state_dict"]
        if not isinstance(state, dict):
            raise ValueError("no state_dict")
        meta = blob.get("metadata") if isinstance(blob.get("metadata"), dict) else {}
        return SiameseFeature(state, arch, meta, path, file_sha256(path), batch)
    except (KeyError, TypeError) as exc:
        raise ValueError(f"{path}: malformed architecture or weights ({exc!r})") from exc
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from exc


def bundled_weights(sport: str = "soccer") -> Path:
    """Path of the bundled weights of ``sport`` (may not exist)."""
    return MODEL_DIR / f"siamese_{sport}.pt"
