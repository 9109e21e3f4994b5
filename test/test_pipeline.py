"""The calibrator end to end on a small database: accuracy on synthetic frames, honest
refusals, the JSON schema, and the `sportscal calibrate` command."""
import dataclasses
import json
import re
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from sportscal_core.camera import PTZCamera
from sportscal_core.database import build_database
from sportscal_core.engine import render_edges
from sportscal_core.features import load_feature
from sportscal_core.fields import load_template
from sportscal_core.metrics import iou_part
from sportscal_core.pipeline import Calibrator
from sportscal_core.prior import load_prior
from sportscal_core.refine import RefineConfig, observe, refine, visible_structure
from sportscal_core.results import estimate_to_json

REPO = Path(__file__).resolve().parents[1]
SIZE = (1280, 720)
TEMPLATE = load_template("soccer")
RECT = (0.0, 0.0, TEMPLATE.length, TEMPLATE.width)


@pytest.fixture(scope="module")
def database(tmp_path_factory):
    db = build_database(load_feature("hog"), "worldcup", TEMPLATE, n=3000, seed=1,
                        progress=False)
    path = tmp_path_factory.mktemp("db") / "soccer_hog_3k.npz"
    db.save(path)
    return db, path


@pytest.fixture(scope="module")
def calibrator(database):
    db, _ = database
    return Calibrator(db, db.load_feature(), TEMPLATE)


def informative(n, seed):
    cams = load_prior("worldcup").sample(20 * n, seed=seed)
    out = [cams[i] for i in range(len(cams))
           if visible_structure(TEMPLATE, cams[i].homography, SIZE) >= 5]
    return out[:n]


def test_calibrates_synthetic_frames(calibrator):
    ious, oks = [], []
    for cam in informative(12, seed=5):
        est = calibrator.calibrate(render_edges(cam.homography, TEMPLATE, SIZE, line_width_px=4))
        ious.append(iou_part(est.homography, cam.homography, SIZE, RECT))
        oks.append(est.ok)
        if est.ok:
            assert est.confidence >= 0.5 and est.reason == ""
            assert set(est.timing_ms) >= {"observe", "retrieve", "refine", "total"}
    ious = np.array(ious)
    assert np.median(ious) > 0.99
    assert np.mean(oks) > 0.7
    # trusted answers are right
    assert all(i > 0.85 for i, ok in zip(ious, oks) if ok)


def test_a_database_at_one_centre_frees_the_centre_from_the_first_stage(calibrator):
    assert calibrator.refine_config == calibrator.config.refine  # centres drawn from the prior
    prior = load_prior("worldcup")
    one = build_database(load_feature("hog"), prior.at_center(),
                         TEMPLATE, n=50, seed=1, progress=False)
    cfg = Calibrator(one, one.load_feature(), TEMPLATE).refine_config
    assert cfg.schedule == cfg.single_center_schedule and cfg.schedule[0][3]


def test_fallback_answers_where_the_first_database_cannot(calibrator):
    """A 3-pose database alone trusts few frames; with the 3k one as fallback the others get
    right answers, and a trusted first answer never searches the fallback."""
    tiny = build_database(load_feature("hog"), "worldcup", TEMPLATE, n=3, seed=2,
                          progress=False)
    alone = Calibrator(tiny, tiny.load_feature(), TEMPLATE)
    paired = Calibrator(tiny, tiny.load_feature(), TEMPLATE, fallback=calibrator)
    rows = []
    for cam in informative(8, seed=11):
        edges = render_edges(cam.homography, TEMPLATE, SIZE, line_width_px=4)
        a, b = alone.calibrate(edges), paired.calibrate(edges)
        rows.append((a.ok, b.ok, iou_part(b.homography, cam.homography, SIZE, RECT)))
    assert sum(b for _, b, _ in rows) >= sum(a for a, _, _ in rows) + 3
    assert all(iou > 0.85 for _, b, iou in rows if b)

    class Refusing(Calibrator):
        def _search(self, edges, levels):
            raise AssertionError("the fallback was searched for a trusted answer")

    db = calibrator.database
    first = Calibrator(db, db.load_feature(), TEMPLATE,
                       fallback=Refusing(db, db.load_feature(), TEMPLATE))
    cam = informative(1, seed=8)[0]
    assert first.calibrate(render_edges(cam.homography, TEMPLATE, SIZE, line_width_px=4)).ok
    volley = build_database(load_feature("hog"), "volleyball", load_template("volleyball"),
                            n=3, seed=2, progress=False)
    with pytest.raises(ValueError, match="fallback database is for volleyball"):
        Calibrator(db, db.load_feature(), TEMPLATE,
                   fallback=Calibrator(volley, volley.load_feature(), load_template("volleyball")))


def test_which_setups_get_a_fallback():
    from sportscal_core.calibrator_setup import CalibratorSetup as S
    assert S("soccer").fallback_feature() == "hog-pca"
    assert S("soccer", feature="hog-pca").fallback_feature() is None  # the same feature
    assert S("soccer", fallback="none").fallback_feature() is None
    assert S("soccer", database="a.npz").fallback_feature() is None  # a given one: alone
    assert S("soccer", database="a.npz", fallback_database="b.npz").fallback_feature() == \
        "hog-pca"
    assert S("tennis").fallback_feature() is None
    assert S("tennis", fallback="deep").fallback_feature() == "deep"
    with pytest.raises(FileNotFoundError, match="no such database"):
        S("soccer", fallback_database="/nonexistent/b.npz").check()


def test_no_field_is_refused_not_guessed(calibrator):
    est = calibrator.calibrate(np.zeros((720, 1280), np.uint8))
    assert not est.ok and est.reason == "no field markings" and est.homography is None
    noise = (np.random.default_rng(0).random((720, 1280)) > 0.995).astype(np.uint8) * 255
    est = calibrator.calibrate(noise)
    assert not est.ok


def test_single_line_is_ambiguous(calibrator):
    cam = PTZCamera(5000.0, np.radians(10), np.radians(-9), [52, -30, 19], SIZE)
    edges = render_edges(cam.homography, TEMPLATE, SIZE, line_width_px=4)
    assert visible_structure(TEMPLATE, cam.homography, SIZE) < 3
    est = calibrator.calibrate(edges)
    assert not est.ok


def test_a_rolled_camera_is_not_trusted(calibrator):
    """A well-aligned pose with a crooked picture, which the venue prior (+-0.5 deg) cannot
    produce, is refused."""
    cam = informative(1, seed=8)[0]
    edges = render_edges(cam.homography, TEMPLATE, SIZE, line_width_px=4)
    est = calibrator.calibrate(edges)
    assert est.ok and abs(est.camera.horizon_roll) < calibrator.max_roll
    assert calibrator.max_roll == pytest.approx(np.radians(2.0))
    levels = observe(edges)
    for roll_deg, ok in ((1.0, True), (5.0, False)):
        rolled = dataclasses.replace(est.camera, roll=np.radians(roll_deg))
        assert (abs(rolled.horizon_roll) <= calibrator.max_roll) == ok
        a = refine(levels, TEMPLATE, [rolled], RefineConfig(schedule=(), polish_iterations=0))
        a = dataclasses.replace(a, precision=1.0, recall=1.0, structure=5,
                                contradicted=False)  # judge the roll only
        trusted, reason, _ = calibrator.judge(a)
        assert trusted == ok and reason == ("" if ok else "implausible camera roll")


def test_a_pose_matched_to_the_wrong_lines_is_not_trusted(calibrator):
    """An alignment whose edges contradict it (test_refine: a long marking missing and a long
    observed line unexplained) is refused, with its reason."""
    cam = informative(1, seed=8)[0]
    edges = render_edges(cam.homography, TEMPLATE, SIZE, line_width_px=4)
    a = refine(observe(edges), TEMPLATE, [cam])
    assert calibrator.judge(a)[:2] == (True, "") and not a.contradicted
    trusted, reason, _ = calibrator.judge(dataclasses.replace(a, contradicted=True))
    assert not trusted and reason == "markings matched to the wrong lines"


def test_other_resolution_same_aspect(calibrator):
    """640x360 edges of six views: the cameras refer to that size and (almost) all are right
    (a 3000-pose database: one view lands at IoU_part 0.88)."""
    ious = []
    for seed in range(5, 11):
        small = informative(1, seed=seed)[0].scaled((640, 360))
        est = calibrator.calibrate(render_edges(small.homography, TEMPLATE, (640, 360),
                                                line_width_px=2))
        assert est.camera.image_size == (640, 360)
        ious.append(iou_part(est.homography, small.homography, (640, 360), RECT))
    assert min(ious) > 0.85 and sum(i > 0.95 for i in ious) >= 5, ious


@pytest.mark.parametrize("bad", [np.zeros((0, 0), np.uint8), np.zeros((720, 1280), np.float32),
                                 np.zeros((720, 1280, 3), np.uint8),
                                 np.zeros((720, 720), np.uint8)])
def test_bad_edge_images_raise(calibrator, bad):
    with pytest.raises(ValueError):
        calibrator.calibrate(bad)


def test_json_schema(calibrator):
    cam = informative(1, seed=3)[0]
    est = calibrator.calibrate(render_edges(cam.homography, TEMPLATE, SIZE, line_width_px=4))
    out = json.loads(json.dumps(estimate_to_json("f.png", "soccer", est)))
    assert out["image"] == "f.png" and out["sport"] == "soccer"
    assert isinstance(out["ok"], bool) and 0 <= out["confidence"] <= 1
    assert set(out["timing_ms"]) >= {"observe", "retrieve", "refine", "total"}
    assert out["ok"] is True and "reason" not in out, out  # an informative synthetic frame
    h = np.array(out["homography_field_to_image"])
    assert h.shape == (3, 3)
    c = out["camera"]
    assert set(c) >= {"pan_deg", "tilt_deg", "roll_deg", "focal_length_px", "center_m",
                      "rotation_world_to_camera"}
    r = np.array(c["rotation_world_to_camera"])
    np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-9)
    assert abs(c["pan_deg"] - np.degrees(cam.pan)) < 1.0
    cov = np.array(c["covariance"], dtype=np.float64)  # pan, tilt, roll, ln f, centre
    assert cov.shape == (7, 7) and np.all(np.isfinite(cov)) and np.allclose(cov, cov.T)
    assert c["pan_sigma_deg"] == pytest.approx(np.degrees(np.sqrt(cov[0, 0])), rel=1e-4)
    assert c["tilt_sigma_deg"] == pytest.approx(np.degrees(np.sqrt(cov[1, 1])), rel=1e-4)
    assert c["focal_length_sigma_rel"] == pytest.approx(np.sqrt(cov[3, 3]), rel=1e-4)
    assert 0 < c["pan_sigma_deg"] < 1 and 0 < c["focal_length_sigma_rel"] < 0.1
    refused = estimate_to_json("x.png", "soccer", calibrator.calibrate(
        np.zeros((720, 1280), np.uint8)))
    assert refused["ok"] is False and refused["reason"] and "camera" not in refused


def run_cli(*args, cwd=REPO):
    return subprocess.run([sys.executable, "-m", "sportscal_core.cli", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=300)


def test_calibrate_command_edges_and_errors(database, tmp_path):
    _, db_path = database
    cams = informative(2, seed=21)
    for i, cam in enumerate(cams):
        cv2.imwrite(str(tmp_path / f"f{i}.png"),
                    render_edges(cam.homography, TEMPLATE, SIZE, line_width_px=4))
    cv2.imwrite(str(tmp_path / "black.png"), np.zeros((720, 1280), np.uint8))
    (tmp_path / "corrupt.png").write_bytes(b"not an image")
    out = run_cli("calibrate", str(tmp_path), "--edges", "--database", str(db_path))
    assert out.returncode == 0, out.stderr
    lines = [json.loads(line) for line in out.stdout.splitlines()]
    by_name = {Path(r["image"]).name: r for r in lines}
    assert set(by_name) == {"f0.png", "f1.png", "black.png", "corrupt.png"}
    assert by_name["black.png"]["ok"] is False
    assert by_name["corrupt.png"]["ok"] is False and "read" in by_name["corrupt.png"]["reason"]
    for i, cam in enumerate(cams):
        r = by_name[f"f{i}.png"]
        assert r["ok"] is True, r  # informative synthetic edges: trusted, and right
        assert iou_part(np.array(r["homography_field_to_image"]), cam.homography, SIZE,
                        RECT) > 0.95
    missing = run_cli("calibrate", str(tmp_path), "--edges", "--database",
                      str(tmp_path / "nope.npz"))
    assert missing.returncode == 2 and "no such database" in missing.stderr
    assert "Traceback" not in missing.stderr
    none = run_cli("calibrate", str(tmp_path / "nothing*.png"), "--edges", "--database",
                   str(db_path))
    assert none.returncode == 2 and "Traceback" not in none.stderr


def test_bench_commands_run_and_print_figures(database, tmp_path):
    _, db_path = database
    out = run_cli("bench", "synthetic", "--feature", "hog", "--db-size", "300", "--n", "6",
                  "--position", "main", "--out", str(tmp_path))
    assert out.returncode == 0, out.stderr
    assert "fallback database: 300 poses" in out.stdout  # soccer's default fallback, hog-pca
    assert (tmp_path / "synthetic_soccer_main_hog+hog-pca.png").is_file()
    placed = re.search(r"^ +main +clean +(\d+): best answer right .*? trusted poses placed at "
                       r"this position ([\d.]+|nan) %", out.stdout, re.M)
    assert placed and 1 <= int(placed.group(1)) <= 6, out.stdout
    # "|d| 0-10 m: retrieval M / m / s, refined M / m / s, ..., ok P %, IoU of ok frames M ..."
    # (IoU_part in %; 300 poses and 6 cameras: refinement must still lift retrieval well up)
    row = re.search(r"^\|d\| 0-10 m: retrieval +([\d.]+) / .*?, refined +([\d.]+) / .*? ok "
                    r"([\d.]+) %, IoU of ok frames +([\d.]+)", out.stdout, re.M)
    assert row, out.stdout
    retrieval, refined, ok_share, ok_iou = map(float, row.groups())
    assert 30 <= retrieval <= 100 and refined >= max(retrieval, 75.0), out.stdout
    assert 30 <= ok_share <= 100 and ok_iou >= 90, out.stdout
    same = re.search(r"camera vs output homography .*?: +([\d.]+) /", out.stdout)
    assert same and float(same.group(1)) >= 99.0, out.stdout
    out = run_cli("bench", "timing", "--database", str(db_path), "--n", "5")
    assert out.returncode == 0, out.stderr
    stages = {m[0]: (float(m[1]), float(m[2])) for m in
              re.findall(r"^ +(observe|retrieve|refine|total) +([\d.]+) +([\d.]+)$", out.stdout,
                         re.M)}
    assert set(stages) == {"observe", "retrieve", "refine", "total"}, out.stdout
    for name, (median, p95) in stages.items():
        assert 0 < median <= p95, (name, out.stdout)
    total = float(re.search(r"^total median ([\d.]+) ms", out.stdout, re.M).group(1))
    assert total == pytest.approx(stages["total"][0], abs=0.051)  # printed to 0.1 ms
    assert total >= max(stages[k][0] for k in ("observe", "retrieve", "refine"))
    assert total < 10_000, "a 3000-pose database frame should take well under 10 s"


_NO_TORCH = """
import sys
from sportscal_core.calibrator_setup import CalibratorSetup
from sportscal_core.database import build_database
import sportscal_core.cli
import sportscal_ros.calibrator_node
build_database("deep", "worldcup", n=64, seed=0, progress=False).save(sys.argv[1])
cal = CalibratorSetup("soccer", database=sys.argv[1], detector=sys.argv[2] or None,
                      fallback="none").loaded()
print("torch" in sys.modules)
"""


@pytest.mark.parametrize("detector", ["", "network"])
def test_calibrating_edges_never_imports_torch(tmp_path, detector):
    """The calibrator node's path and the ``sportscal`` command (the siamese feature
    included: database build, load and queries) run without torch (~190 MB); only a network
    detector brings it in."""
    out = subprocess.run([sys.executable, "-c", _NO_TORCH, str(tmp_path / "db.npz"), detector],
                         cwd=Path(__file__).resolve().parent.parent, capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == [str(bool(detector))], out.stdout
