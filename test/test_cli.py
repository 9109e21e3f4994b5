"""The ``sportscal`` command: render and demo, help, and one-line errors for bad input."""
import json
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from sportscal_core.cli import main
from sportscal_core.cli.inputs import parse_homography
from sportscal_core.engine import render_edges
from sportscal_core.fields import load_template
from sportscal_core.metrics import load_worldcup_homographies

REPO = Path(__file__).resolve().parents[1]
SAMPLE = REPO / "sportscal_core" / "data" / "worldcup_train_val_16.json"


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "sportscal_core.cli", *args], cwd=REPO,
                          capture_output=True, text=True, timeout=120)


def test_help_lists_subcommands():
    out = run_cli("--help")
    assert out.returncode == 0 and "render" in out.stdout
    assert run_cli("render", "--help").returncode == 0


def test_render_overlay_puts_lines_on_the_painted_lines(tmp_path):
    """The bundled WorldCup frame: overlay pixels from the ground truth sit on bright paint."""
    out = tmp_path / "overlay.png"
    assert main(["render", str(out), "--homography", str(SAMPLE),
                 "--image", str(SAMPLE.with_suffix(".jpg")), "--line-width", "1"]) == 0
    overlay = cv2.imread(str(out))
    image = cv2.imread(str(SAMPLE.with_suffix(".jpg")))
    drawn = np.any(overlay != image, axis=2)
    assert drawn.sum() > 2000
    # painted lines are brighter than the grass next to them: the drawn pixels (the template
    # under the true homography) are brighter than pixels 6 px away
    gray = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY).astype(float)
    near = cv2.dilate(drawn.astype(np.uint8), np.ones((13, 13), np.uint8)).astype(bool) & ~\
        cv2.dilate(drawn.astype(np.uint8), np.ones((7, 7), np.uint8)).astype(bool)
    lower = np.zeros_like(drawn)
    lower[250:] = True  # below the stands
    assert gray[drawn & lower].mean() > gray[near & lower].mean() + 15


def test_render_camera_json_matches_homography(tmp_path):
    cam = {"focal_length_px": 3000.0, "pan_deg": 10.0, "tilt_deg": -10.0,
           "center_m": [52.0, -45.0, 17.0]}
    a, b = tmp_path / "cam.png", tmp_path / "h.png"
    assert main(["render", str(a), "--camera", json.dumps(cam)]) == 0
    from sportscal_core.camera import PTZCamera
    h = PTZCamera(3000.0, np.radians(10), np.radians(-10), [52, -45, 17]).homography
    assert main(["render", str(b), "--homography", json.dumps(h.tolist())]) == 0
    ia, ib = cv2.imread(str(a), 0), cv2.imread(str(b), 0)
    assert ia.shape == (720, 1280) and ia.max() == 255
    np.testing.assert_array_equal(ia, ib)


def test_worldcup_file_needs_a_frame_and_converts_to_field(shared_data_dir):
    path = shared_data_dir / "worldcup2014" / "train_val_homographies.json"
    with pytest.raises(ValueError, match="--frame"):
        parse_homography(str(path))
    h = parse_homography(str(path), "16")
    np.testing.assert_allclose(h, load_worldcup_homographies(path)[16])
    edges = render_edges(h, load_template("soccer"), (1280, 720))
    assert edges.max() == 255


@pytest.mark.parametrize("args, message", [
    (["render", "x.png", "--homography", "/no/such.json"], "no such file"),
    (["render", "x.png", "--homography", "[[1, 2], [3]]"], "3x3"),
    (["render", "x.png", "--homography", "{not json"], "not valid JSON"),
    (["render", "x.png", "--camera", '{"pan_deg": 1}'], "focal_length_px"),
    (["render", "x.png", "--camera", '{"focal_length_px": -1, "pan_deg": 0, "tilt_deg": 0,'
      ' "center_m": [0, 0, 10]}'], "positive"),
    (["render", "x.png", "--homography", str(SAMPLE), "--image", "/no/img.jpg"], "no such image"),
    (["render", "x.png", "--homography", str(SAMPLE), "--size", "axb"], "WIDTHxHEIGHT"),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, args, message):
    out = subprocess.run([sys.executable, "-m", "sportscal_core.cli", *args], cwd=tmp_path,
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 2
    assert message in out.stderr and "Traceback" not in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1


def test_demo_calibrates_the_bundled_frame(tmp_path):
    from sportscal_core.database import build_database
    from sportscal_core.features import load_feature
    db = tmp_path / "db.npz"
    build_database(load_feature("hog"), "worldcup", n=3000, seed=1, progress=False).save(db)
    out = run_cli("demo", "--output", str(tmp_path / "demo"), "--database", str(db))
    assert out.returncode == 0, out.stderr
    assert cv2.imread(str(tmp_path / "demo" / "overlay.png")).shape == (720, 1280, 3)
    record = json.loads((tmp_path / "demo" / "calibration.json").read_text())
    assert record["ok"] is True
    iou = float(out.stdout.split("IoU_part ")[1].split(",")[0])
    assert iou > 0.9
