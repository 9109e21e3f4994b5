"""The siamese edge-feature network of Chen & Little (Sec. III-B) and its weight files.

Branch network (both branches share it): input 1 x 180 x 320 (edges scaled to [0, 1]), five
stride-2 convolutions with kernels 7, 5, 3, 3, 3 (padding k // 2, ReLU; no batch norm, no max
pooling: the paper found both slightly harmful), which take 180 x 320 to 6 x 10, then a 6 x 10
convolution to 16 channels (a 1 x 1 map) and L2 normalisation: a 16-D unit feature.
Channel counts default to those of the reference implementation (SCCvSD): 4, 8, 16, 32, 16.

Weight files are written with ``torch.save`` as a plain dict (format tag, architecture,
state_dict, metadata) and read back only with ``torch.load(weights_only=True)``: loading a
weight file never runs code (DESIGN.md, "Safety of inputs").
"""
from __future__ import annotations

import hashlib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from .base import prepare_edges
from ..torch_files import load_torch_dict

__all__ = ["SiameseBranch", "SiameseFeature", "FORMAT", "KERNELS", "INPUT_SIZE",
           "DEFAULT_CHANNELS", "MODEL_DIR", "bundled_weights", "load_siamese", "save_siamese",
           "file_sha256", "recorded_path", "recorded_file"]

FORMAT = "sportscal-siamese-v1"
KERNELS = (7, 5, 3, 3, 3)
"""Kernel sizes of the five stride-2 convolutions (paper, Sec. III-B)."""
INPUT_SIZE = (320, 180)
"""(width, height) of the network input."""
DEFAULT_CHANNELS = (4, 8, 16, 32, 16)
FEATURE_DIM = 16
SINGLE_THREAD_BELOW = 8
"""Batches up to this many images are embedded on one thread."""
MODEL_DIR = Path(__file__).resolve().parent.parent / "models"
"""Bundled model files: ``siamese_<sport>.pt``, ``hog_pca_<sport>.npz``."""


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


class SiameseBranch(nn.Module):
    """One branch f_w: (N, 1, 180, 320) float in [0, 1] -> (N, 16) unit vectors."""

    def __init__(self, channels: tuple[int, ...] = DEFAULT_CHANNELS, dim: int = FEATURE_DIM,
                 input_size: tuple[int, int] = INPUT_SIZE) -> None:
        super().__init__()
        if len(channels) != len(KERNELS) or any(int(c) < 1 for c in channels):
            raise ValueError(f"need {len(KERNELS)} positive channel counts, got {channels}")
        self.channels = tuple(int(c) for c in channels)
        self.dim = int(dim)
        self.input_size = (int(input_size[0]), int(input_size[1]))
        layers: list[nn.Module] = []
        c_in = 1
        h, w = self.input_size[1], self.input_size[0]
        for k, c in zip(KERNELS, self.channels):
            layers += [nn.Conv2d(c_in, c, kernel_size=k, stride=2, padding=k // 2), nn.ReLU()]
            c_in = c
            h, w = (h - 1) // 2 + 1, (w - 1) // 2 + 1  # stride 2, 'same' padding
        self.features = nn.Sequential(*layers)
        self.final_map = (h, w)  # 6 x 10 for 180 x 320
        self.head = nn.Conv2d(c_in, self.dim, kernel_size=(h, w))  # the 6 x 10 convolution

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = self.head(self.features(x)).flatten(1)
        return nn.functional.normalize(y, p=2.0, dim=1)

    def architecture(self) -> dict:
        """JSON-able description, stored with the weights."""
        return {"type": "siamese_branch", "kernels": list(KERNELS), "strides": 2,
                "channels": list(self.channels), "final_kernel": list(self.final_map),
                "dim": self.dim, "input_size": list(self.input_size),
                "activation": "relu", "batch_norm": False, "max_pool": False,
                "normalisation": "l2", "input_scale": "uint8 / 255"}


def images_to_tensor(edges: np.ndarray) -> torch.Tensor:
    """(N, h, w) uint8 -> (N, 1, h, w) float32 tensor in [0, 1]."""
    return torch.from_numpy(np.ascontiguousarray(edges)).unsqueeze(1).float().div_(255.0)


def file_sha256(path: str | Path) -> str:
    """Hex SHA-256 of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


class SiameseFeature:
    """:class:`~sportscal_core.features.base.EdgeFeature` of a trained :class:`SiameseBranch`."""

    name = "deep"

    def __init__(self, net: SiameseBranch, metadata: Mapping[str, Any] | None = None,
                 path: str | Path | None = None, sha256: str | None = None,
                 batch: int = 64) -> None:
        self.net = net.eval()
        self.dim = net.dim
        self.input_size = net.input_size
        self.metadata = dict(metadata or {})
        self.path = None if path is None else Path(path)
        self.sha256 = sha256
        self.batch = int(batch)

    def embed(self, edges: np.ndarray) -> np.ndarray:
        """(N, 16) float32 unit features of uint8 edge images (h, w) / (N, h, w), any size.

        A few images (the per-frame path) run on one thread: the network is so small that
        thread hand-offs cost more than they save (measured 3.8 ms vs 78 ms per frame on a
        busy 2-core machine)."""
        e = prepare_edges(edges, self.input_size)
        out = np.empty((len(e), self.dim), dtype=np.float32)
        threads = torch.get_num_threads()
        if len(e) <= SINGLE_THREAD_BELOW:
            torch.set_num_threads(1)
        try:
            with torch.inference_mode():
                for s in range(0, len(e), self.batch):
                    out[s:s + self.batch] = self.net(
                        images_to_tensor(e[s:s + self.batch])).numpy()
        finally:
            torch.set_num_threads(threads)
        return out

    def describe(self) -> dict:
        return {"name": self.name, "kind": "siamese", "dim": self.dim,
                "input_size": list(self.input_size), "weights": recorded_path(self.path),
                "sha256": self.sha256,
                "architecture": self.net.architecture(),
                "sport": self.metadata.get("sport"), "prior": self.metadata.get("prior")}


def save_siamese(path: str | Path, net: SiameseBranch, metadata: Mapping[str, Any]) -> Path:
    """Write ``net``'s weights (float32 state_dict) and JSON-able ``metadata`` to ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    state = {k: v.detach().to("cpu", torch.float32).clone() for k, v in net.state_dict().items()}
    tmp = path.with_name(path.name + ".tmp")
    torch.save({"format": FORMAT, "architecture": net.architecture(), "state_dict": state,
                "metadata": dict(metadata)}, tmp)
    tmp.replace(path)
    return path


def _net_from_architecture(arch: Any, where: str) -> SiameseBranch:
    if not isinstance(arch, dict):
        raise ValueError(f"{where}: no architecture description")
    try:
        if tuple(arch["kernels"]) != KERNELS:
            raise ValueError(f"{where}: kernels {arch['kernels']} are not {list(KERNELS)}")
        return SiameseBranch(tuple(arch["channels"]), int(arch["dim"]),
                             tuple(arch["input_size"]))
    except (KeyError, TypeError) as exc:
        raise ValueError(f"{where}: malformed architecture ({exc!r})") from exc


def load_siamese(path: str | Path, batch: int = 64) -> SiameseFeature:
    """A :class:`SiameseFeature` from a weight file (``torch.load(weights_only=True)``).

    Raises FileNotFoundError when the file is missing and ValueError naming the path and the
    reason when it is not a sportscal siamese weight file.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"siamese weights not found: {path}")
    blob = load_torch_dict(path, FORMAT, "siamese weights")
    net = _net_from_architecture(blob.get("architecture"), str(path))
    try:
        net.load_state_dict(blob["state_dict"])
    except (KeyError, RuntimeError, TypeError) as exc:
        raise ValueError(f"{path}: weights do not fit the architecture ({exc})") from exc
    meta = blob.get("metadata") if isinstance(blob.get("metadata"), dict) else {}
    return SiameseFeature(net, meta, path, file_sha256(path), batch)


def bundled_weights(sport: str = "soccer") -> Path:
    """Path of the bundled weights of ``sport`` (may not exist)."""
    return MODEL_DIR / f"siamese_{sport}.pt"
