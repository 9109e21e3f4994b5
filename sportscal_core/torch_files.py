"""Loading torch files that may come from elsewhere, without running code (DESIGN.md)."""
from __future__ import annotations

import pickle
from pathlib import Path

import torch

from .tensor_files import checked_format, first_line, unsafe_reason


def load_torch_dict(path: Path, fmt: str, what: str) -> dict:
    """The dict saved in ``path`` with ``"format": fmt``, read with ``weights_only=True``.

    Raises ValueError with one line that names the file and the reason (unreadable, not a torch
    file, objects or code a safe load refuses, not a dict, other format); ``what`` says what
    the file should be (e.g. "siamese weights"). torch's own advice to retry with
    ``weights_only=False`` is never passed on: such a file is refused, not run."""
    try:
        blob = torch.load(path, map_location="cpu", weights_only=True)
    except OSError as exc:
        raise ValueError(f"cannot read {what} {path}: {exc.strerror or exc}") from None
    except pickle.UnpicklingError as exc:
        raise ValueError(f"cannot load {what} {path}: {unsafe_reason(str(exc))}") from None
    except Exception as exc:  # noqa: BLE001 - zip, EOF and format errors have many types
        raise ValueError(f"cannot load {what} {path}: not a torch file "
                         f"({type(exc).__name__}: {first_line(str(exc))})") from None
    return checked_format(blob, path, fmt, what)

