"""Files from elsewhere: load errors name the file and the problem in one line, never an
unsafe workaround; bad input leaves no half-made output."""
from __future__ import annotations

import json
import os
import subprocess

import numpy as np
import pytest
import torch

from ros_helpers import REPO, console

FRAME = REPO / "sportscal_core" / "data" / "worldcup_train_val_16.jpg"


class _RunsCode:
    def __reduce__(self):
        return (os.system, ("echo pwned",))


@pytest.mark.parametrize("kind", ["random", "code", "empty", "zip"])
def test_a_bad_feature_file_gets_one_line_naming_it(tmp_path, kind):
    from sportscal_core.features import load_feature
    path = tmp_path / f"{kind}.pt"
    if kind == "random":
        path.write_bytes(np.random.default_rng(0).bytes(4000))
    elif kind == "code":
        torch.save({"format": "x", "payload": _RunsCode()}, path)
    elif kind == "empty":
        path.write_bytes(b"")
    else:
        torch.save({"format": "not-sportscal"}, path)
    with pytest.raises(ValueError) as err:
        load_feature(path)
    text = str(err.value)
    assert str(path) in text and "\n" not in text and "weights_only" not in text, text
    if kind == "code":
        assert "code" in text


def test_the_cli_refuses_a_code_carrying_feature_file_in_one_line(tmp_path):
    path = tmp_path / "w.pt"
    torch.save({"payload": _RunsCode()}, path)
    proc = subprocess.run(console("sportscal") + ["calibrate", str(FRAME), "--feature",
                                                  str(path)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and "pwned" not in proc.stdout + proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and str(path) in lines[0] and "weights_only" not in lines[0], lines


@pytest.mark.parametrize("kind", ["projection", "database"])
def test_random_bytes_npz_is_not_called_pickled(tmp_path, kind):
    from sportscal_core.database import FeatureDatabase
    from sportscal_core.features import load_feature
    path = tmp_path / f"{kind}.npz"
    path.write_bytes(np.random.default_rng(1).bytes(3000))
    with pytest.raises(ValueError) as err:
        load_feature(path) if kind == "projection" else FeatureDatabase.load(path)
    text = str(err.value)
    assert str(path) in text and "not an .npz file" in text and "pickle" not in text, text


def test_a_video_that_cannot_be_opened_leaves_no_output_file(tmp_path):
    video, out = tmp_path / "match.mp4", tmp_path / "out.jsonl"
    video.write_bytes(np.random.default_rng(2).bytes(3000))
    proc = subprocess.run(console("sportscal") + ["calibrate", str(video), "-o", str(out)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and f"cannot open video: {video}" in proc.stderr
    assert not out.exists()


def test_an_empty_center_file_means_no_stored_centres(tmp_path):
    from sportscal_core.track import load_centers
    path = tmp_path / "centers.json"
    path.write_text(json.dumps({"centers_m": []}))
    assert load_centers(path) == []
    path.write_text(json.dumps({"centers_m": [[1.0, 2.0]]}))
    with pytest.raises(ValueError, match="centers.json"):
        load_centers(path)
