"""Reading torch files without torch (sportscal_core.tensor_files): the same values as
``torch.load(weights_only=True)``, and nothing else accepted."""
from __future__ import annotations

import os
import zipfile
from pathlib import Path

import numpy as np
import pytest
import torch

from sportscal_core.features.siamese import MODEL_DIR
from sportscal_core.tensor_files import read_tensor_dict


def _same(got, want, where="") -> None:
    """``got`` (numpy) holds what ``want`` (torch.load) holds, recursively."""
    if isinstance(want, torch.Tensor):
        assert isinstance(got, np.ndarray) and got.flags.c_contiguous, where
        assert got.dtype == want.numpy().dtype and got.shape == tuple(want.shape), where
        np.testing.assert_array_equal(got, want.numpy(), err_msg=where)
    elif isinstance(want, dict):
        assert isinstance(got, dict) and list(got) == list(want), where
        for k in want:
            _same(got[k], want[k], f"{where}/{k}")
    elif isinstance(want, (list, tuple)):
        assert type(got) is type(want) and len(got) == len(want), where
        for i, (a, b) in enumerate(zip(got, want)):
            _same(a, b, f"{where}[{i}]")
    else:
        assert type(got) is type(want) and got == want, (where, got, want)


@pytest.mark.parametrize("path", sorted(MODEL_DIR.glob("*.pt")), ids=lambda p: p.name)
def test_every_bundled_weight_file_reads_as_torch_reads_it(path):
    want = torch.load(path, map_location="cpu", weights_only=True)
    _same(read_tensor_dict(path, want["format"], "weights"), want)


def test_views_shared_storages_and_dtypes(tmp_path):
    base = torch.arange(60, dtype=torch.float32).reshape(6, 10)
    blob = {"format": "t", "view": base[1:5, ::3], "transposed": base.t(), "base": base,
            "scalar": torch.tensor(2.5, dtype=torch.float64), "empty": torch.zeros(0, 3),
            "ints": torch.arange(5), "half": torch.ones(3, dtype=torch.float16),
            "flags": torch.tensor([True, False]), "bytes": torch.arange(4, dtype=torch.uint8),
            "plain": {"a": [1, 2.5, None, "x", (3, False)]}}
    path = tmp_path / "t.pt"
    torch.save(blob, path)
    _same(read_tensor_dict(path, "t", "test file"), torch.load(path, weights_only=True))


class _RunsCode:
    def __init__(self, marker: Path):
        self.marker = marker

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


def test_code_other_files_and_damaged_archives_are_refused(tmp_path):
    marker = tmp_path / "ran"
    code = tmp_path / "code.pt"
    torch.save({"format": "t", "w": torch.ones(2), "x": _RunsCode(marker)}, code)
    with pytest.raises(ValueError, match="code.pt: it holds Python objects or code"):
        read_tensor_dict(code, "t", "test file")
    assert not marker.exists()
    good = tmp_path / "good.pt"
    torch.save({"format": "t", "w": torch.ones(4)}, good)
    with pytest.raises(ValueError, match="good.pt: not a sportscal test file"):
        read_tensor_dict(good, "other", "test file")
    cut = tmp_path / "cut.pt"
    with zipfile.ZipFile(good) as src, zipfile.ZipFile(cut, "w") as dst:
        for item in src.infolist():
            if "/data/" not in item.filename:  # the storage's bytes are missing
                dst.writestr(item, src.read(item))
    with pytest.raises(ValueError, match="cut.pt: .*storage 0 is missing"):
        read_tensor_dict(cut, "t", "test file")
    legacy = tmp_path / "legacy.pt"
    torch.save({"format": "t"}, legacy, _use_new_zipfile_serialization=False)
    for path in (legacy, tmp_path / "missing.pt"):
        with pytest.raises(ValueError, match=path.name) as err:
            read_tensor_dict(path, "t", "test file")
        assert "\n" not in str(err.value)
