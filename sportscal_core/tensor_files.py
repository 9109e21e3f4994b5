"""Reading ``torch.save`` files as numpy arrays, without torch and without running code.

A torch file is a zip archive: ``<name>/data.pkl`` (a pickle of the saved object, whose
tensors refer to their storages by key) and ``<name>/data/<key>`` (each storage's raw bytes,
in the byte order of ``<name>/byteorder``). The pickle is read by an unpickler that resolves
only the three names a file of tensors and plain values needs (``torch._utils.
_rebuild_tensor_v2``, ``torch.<Type>Storage``, ``collections.OrderedDict``), each to a numpy
stand-in, and refuses every other name: what ``torch.load(weights_only=True)`` allows for
such a file, so loading one never runs code (DESIGN.md, "Safety of inputs"). Tensors come
back as C-contiguous numpy arrays of their dtype. The processes that only run the siamese
feature (the calibrator) read its weights this way and so never import torch (~190 MB).
"""
from __future__ import annotations

import collections
import io
import pickle
import re
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["read_tensor_dict", "checked_format", "unsafe_reason", "first_line"]

_STORAGE_DTYPES = {"FloatStorage": "f4", "DoubleStorage": "f8", "HalfStorage": "f2",
                   "LongStorage": "i8", "IntStorage": "i4", "ShortStorage": "i2",
                   "CharStorage": "i1", "ByteStorage": "u1", "BoolStorage": "?"}
"""The storage types of ``torch.save`` and their numpy dtypes (byte order from the file)."""

_UNSAFE_GLOBAL = re.compile(r"(Unsupported global: [^\n]*"
                            r"|Trying to load unsupported GLOBAL [^\n]*)")


class _StorageType:
    """Stand-in for ``torch.<Type>Storage``: the dtype of a storage."""

    def __init__(self, code: str):
        self.code = code


def _rebuild_tensor(storage: np.ndarray, offset: int, size: tuple, stride: tuple,
                    *_: Any) -> np.ndarray:
    """Stand-in for ``torch._utils._rebuild_tensor_v2``: the tensor of ``size`` and element
    ``stride`` starting ``offset`` elements into ``storage`` (1-D), as a contiguous copy."""
    size, stride = tuple(int(n) for n in size), tuple(int(s) for s in stride)
    if len(size) != len(stride) or min(size + stride + (offset,), default=0) < 0:
        raise ValueError("malformed tensor (size, stride or offset)")
    last = offset + sum((n - 1) * s for n, s in zip(size, stride)) if all(size) else offset - 1
    if last >= len(storage):
        raise ValueError("a tensor reaches past the end of its storage")
    item = storage.itemsize
    view = np.lib.stride_tricks.as_strided(storage[offset:], size, [s * item for s in stride],
                                           writeable=False)
    return np.array(view, dtype=storage.dtype.newbyteorder("="), order="C")


class _Unpickler(pickle.Unpickler):
    """Resolves the names of a file of tensors to numpy stand-ins and refuses any other;
    storages are read from the zip archive."""

    def __init__(self, archive: zipfile.ZipFile, prefix: str, byteorder: str):
        super().__init__(io.BytesIO(archive.read(f"{prefix}/data.pkl")))
        self.archive, self.prefix, self.byteorder = archive, prefix, byteorder
        self.storages: dict[str, np.ndarray] = {}

    def find_class(self, module: str, name: str) -> Any:
        if (module, name) == ("torch._utils", "_rebuild_tensor_v2"):
            return _rebuild_tensor
        if module == "torch" and name in _STORAGE_DTYPES:
            return _StorageType(_STORAGE_DTYPES[name])
        if (module, name) == ("collections", "OrderedDict"):
            return collections.OrderedDict
        raise pickle.UnpicklingError(f"Unsupported global: GLOBAL {module}.{name}")

    def persistent_load(self, pid: Any) -> np.ndarray:
        if not (isinstance(pid, tuple) and len(pid) == 5 and pid[0] == "storage"
                and isinstance(pid[1], _StorageType)):
            raise pickle.UnpicklingError(f"unsupported persistent id {str(pid)[:80]}")
        _, kind, key, _, numel = pid
        key = str(key)
        if key not in self.storages:
            dtype = np.dtype(kind.code).newbyteorder(self.byteorder)
            try:
                data = self.archive.read(f"{self.prefix}/data/{key}")
            except KeyError:
                raise ValueError(f"storage {key} is missing") from None
            if len(data) < int(numel) * dtype.itemsize:
                raise ValueError(f"storage {key} is shorter than its tensors")
            self.storages[key] = np.frombuffer(data, dtype, int(numel))
        return self.storages[key]


def _load(path: Path) -> Any:
    """The object saved in the torch zip file ``path``, tensors as numpy arrays."""
    with zipfile.ZipFile(path) as archive:
        pickles = [n for n in archive.namelist() if n.endswith("/data.pkl") and n.count("/") == 1]
        if len(pickles) != 1:
            raise ValueError("not a torch file (no data.pkl in its zip archive)")
        prefix = pickles[0].split("/")[0]
        names = set(archive.namelist())
        order = (archive.read(f"{prefix}/byteorder").decode("ascii", "replace").strip()
                 if f"{prefix}/byteorder" in names else "little")
        if order not in ("little", "big"):
            raise ValueError(f"not a torch file (byte order {order[:20]!r})")
        return _Unpickler(archive, prefix, "<" if order == "little" else ">").load()


def read_tensor_dict(path: Path, fmt: str, what: str) -> dict:
    """The dict saved in ``path`` (``torch.save``) with ``"format": fmt``, tensors as numpy
    arrays, read without torch (see the module doc).

    Raises ValueError with one line that names the file and the reason (unreadable, not a torch
    file, objects or code it refuses, not a dict, other format); ``what`` says what the file
    should be (e.g. "siamese weights")."""
    try:
        if not zipfile.is_zipfile(path):
            raise ValueError("not a torch file (no zip archive: truncated, another kind of "
                             "file, or torch's legacy format)")
        blob = _load(path)
    except OSError as exc:
        raise ValueError(f"cannot read {what} {path}: {exc.strerror or exc}") from None
    except pickle.UnpicklingError as exc:
        raise ValueError(f"cannot load {what} {path}: {unsafe_reason(str(exc))}") from None
    except ValueError as exc:
        raise ValueError(f"cannot load {what} {path}: {first_line(str(exc))}") from None
    except Exception as exc:  # noqa: BLE001 - zip, EOF and pickle errors have many types
        raise ValueError(f"cannot load {what} {path}: not a torch file "
                         f"({type(exc).__name__}: {first_line(str(exc))})") from None
    return checked_format(blob, path, fmt, what)


def checked_format(blob: Any, path: Path, fmt: str, what: str) -> dict:
    """``blob`` if it is a dict with ``"format": fmt``, else ValueError naming ``path``."""
    if not isinstance(blob, dict) or blob.get("format") != fmt:
        raise ValueError(f"{path}: not a sportscal {what} file (format {fmt!r})")
    return blob


def unsafe_reason(text: str) -> str:
    """What a refused pickle held, in one line: code/objects, or data that is no pickle of
    tensors at all."""
    found = _UNSAFE_GLOBAL.search(text)
    if found:
        return ("it holds Python objects or code, which sportscal never loads (only tensors "
                f"and plain values): {found.group(1).strip()}")
    return "not a torch file (its data is not a readable tensor pickle)"


def first_line(text: str) -> str:
    """The first non-empty line of an error text that does not mention ``weights_only``."""
    lines = [ln.strip() for ln in text.splitlines()
             if ln.strip() and "weights_only" not in ln]
    return lines[0] if lines else "unreadable"
