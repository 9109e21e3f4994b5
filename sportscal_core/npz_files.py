"""Opening ``.npz`` files that may come from elsewhere, without running code (DESIGN.md)."""
from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np


def open_npz(path: Path) -> np.lib.npyio.NpzFile:
    """``np.load(path, allow_pickle=False)`` of an ``.npz`` archive (use as a context manager).

    Raises ValueError("not an .npz file: ...") when it is not a zip archive: numpy would try
    to read anything else as a pickle and report "pickled data", which random bytes or a
    truncated download are not. Callers put the file's name and role in front."""
    if not zipfile.is_zipfile(path):
        raise ValueError("not an .npz file: no zip archive (truncated, or another kind of file)")
    return np.load(path, allow_pickle=False)
