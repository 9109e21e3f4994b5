"""The siamese branch as a torch module, for training (:mod:`.training`): the network of
:mod:`.siamese` (architecture, weight-file format), trained and saved with torch. Queries
and database builds run :class:`~.siamese.SiameseFeature`, its numpy inference, which
:func:`siamese_feature` makes of a module."""
from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from .siamese import (DEFAULT_CHANNELS, FEATURE_DIM, FORMAT, INPUT_SIZE, KERNELS, SiameseFeature,
                      architecture)

__all__ = ["SiameseBranch", "images_to_tensor", "save_siamese", "siamese_feature", "to_branch"]


class SiameseBranch(nn.Module):
    """One branch f_w: (N, 1, 180, 320) float in [0, 1] -> (N, 16) unit vectors."""

    def __init__(self, channels: tuple[int, ...] = DEFAULT_CHANNELS, dim: int = FEATURE_DIM,
                 input_size: tuple[int, int] = INPUT_SIZE) -> None:
        super().__init__()
        arch = architecture(channels, dim, input_size)
        self.channels, self.dim = tuple(arch["channels"]), arch["dim"]
        self.input_size = tuple(arch["input_size"])
        self.final_map = tuple(arch["final_kernel"])  # 6 x 10 for 180 x 320
        layers: list[nn.Module] = []
        c_in = 1
        for k, c in zip(KERNELS, self.channels):
            layers += [nn.Conv2d(c_in, c, kernel_size=k, stride=2, padding=k // 2), nn.ReLU()]
            c_in = c
        self.features = nn.Sequential(*layers)
        self.head = nn.Conv2d(c_in, self.dim, kernel_size=self.final_map)  # the 6 x 10 conv

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = self.head(self.features(x)).flatten(1)
        return nn.functional.normalize(y, p=2.0, dim=1)

    def architecture(self) -> dict:
        """JSON-able description, stored with the weights (:func:`.siamese.architecture`)."""
        return architecture(self.channels, self.dim, self.input_size)


def images_to_tensor(edges: np.ndarray) -> torch.Tensor:
    """(N, h, w) uint8 -> (N, 1, h, w) float32 tensor in [0, 1]."""
    return torch.from_numpy(np.ascontiguousarray(edges)).unsqueeze(1).float().div_(255.0)


def siamese_feature(net: SiameseBranch, metadata: Mapping[str, Any] | None = None,
                    path: str | Path | None = None, sha256: str | None = None
                    ) -> SiameseFeature:
    """The numpy :class:`SiameseFeature` of ``net``'s current weights."""
    state = {k: v.detach().to("cpu", torch.float32).numpy().copy()
             for k, v in net.state_dict().items()}
    return SiameseFeature(state, net.architecture(), metadata, path, sha256)


def to_branch(feature: SiameseFeature) -> SiameseBranch:
    """A :class:`SiameseBranch` (eval mode) holding ``feature``'s weights."""
    arch = feature.architecture
    net = SiameseBranch(tuple(arch["channels"]), int(arch["dim"]), tuple(arch["input_size"]))
    net.load_state_dict({k: torch.from_numpy(np.array(v)) for k, v in feature.state.items()})
    return net.eval()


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
