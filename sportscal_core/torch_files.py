"""Loading torch files that may come from elsewhere, without running code (DESIGN.md)."""
from __future__ import annotations

from pathlib import Path

import torch


def load_torch_dict(path: Path, fmt: str, what: str) -> dict:
    """The dict saved in ``path`` with ``"format": fmt``, read with ``weights_only=True``.

    Raises ValueError naming the file and the reason (unreadable, not a dict, other format);
    ``what`` says what the file should be (e.g. "siamese weights")."""
    try:
        blob = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # noqa: BLE001 - unpickling errors have many types
        raise ValueError(f"cannot load {what} {path}: {exc}") from exc
    if not isinstance(blob, dict) or blob.get("format") != fmt:
        raise ValueError(f"{path}: not a sportscal {what} file (format {fmt!r})")
    return blob
