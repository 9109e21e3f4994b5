"""Loading torch files that may come from elsewhere, without running code (DESIGN.md)."""
from __future__ import annotations

import pickle
import re
from pathlib import Path

import torch

_UNSAFE_GLOBAL = re.compile(r"(Unsupported global: [^\n]*"
                            r"|Trying to load unsupported GLOBAL [^\n]*)")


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
        raise ValueError(f"cannot load {what} {path}: {_unsafe_reason(str(exc))}") from None
    except Exception as exc:  # noqa: BLE001 - zip, EOF and format errors have many types
        raise ValueError(f"cannot load {what} {path}: not a torch file "
                         f"({type(exc).__name__}: {_first_line(str(exc))})") from None
    if not isinstance(blob, dict) or blob.get("format") != fmt:
        raise ValueError(f"{path}: not a sportscal {what} file (format {fmt!r})")
    return blob


def _unsafe_reason(text: str) -> str:
    """What a weights-only refusal found, in one line: code/objects, or data that is no
    pickle at all."""
    found = _UNSAFE_GLOBAL.search(text)
    if found:
        return ("it holds Python objects or code, which sportscal never loads (only tensors "
                f"and plain values): {found.group(1).strip()}")
    return "not a torch file (its data is not a readable tensor pickle)"


def _first_line(text: str) -> str:
    lines = [ln.strip() for ln in text.splitlines()
             if ln.strip() and "weights_only" not in ln]
    return lines[0] if lines else "unreadable"
