"""The real-footage dev set: the manifest, materialising sources from git, keypoint labels,
the image check, and ``sportscal bench footage`` on a tiny clip made here."""
from __future__ import annotations

import dataclasses
import subprocess
from pathlib import Path

import cv2
import numpy as np
import pytest

from sportscal_core.camera import PTZCamera
from sportscal_core.cli import main as cli_main
from sportscal_core.database import build_database
from sportscal_core.engine import render_edges, render_surface_mask
from sportscal_core.features import load_feature
from sportscal_core.fields import load_template
from sportscal_core.footage import (homography_from_eagle_label, load_manifest,
                                    materialise)
from sportscal_core.footage.keypoints import EAGLE_KEYPOINTS_M
from sportscal_core.footage.manifest import Source
from sportscal_core.image_support import RidgeImage, image_support
from sportscal_core.metrics import iou_part
from sportscal_core.prior import load_prior

SIZE = (1280, 720)
SOCCER = load_template("soccer")
RESERVED = {"lood339/SCCvSD", "lood339/CalibMe", "zakerytclarke/sports_analysis",
            "Rubi-co/soccer_AI", "Dhruvil5995/Football_player-detection",
            "Heejae-L/YOLOv10_with_cocodataset", "DonsetPG/narya",
            "vcg-uvic/sportsfield_release", "ArtLabss/tennis-tracking"}


def test_manifest_is_valid_and_holds_a_third_out():
    sources = load_manifest()
    assert not RESERVED & {s.repo for s in sources}
    assert {s.sport for s in sources} >= {"soccer", "tennis", "volleyball", "basketball",
                                          "ice_hockey"}
    held = [s for s in sources if s.split == "held_out"]
    assert held and any(s.split == "thirds" for s in sources)
    for sport in ("soccer", "tennis"):
        clips = [s for s in sources if s.sport == sport and s.is_video]
        assert sum(s.split == "dev" for s in clips) >= 3, sport
        assert any(s.split == "held_out" for s in clips), sport
    thirds = next(s for s in sources if s.split == "thirds")
    assert [thirds.frame_split(i) for i in range(6)] == ["held_out", "dev", "dev"] * 2


@pytest.mark.parametrize("bad, match", [
    ({"commit": "abc"}, "40 hex"),
    ({"split": "train"}, "split must be"),
    ({"colour": "red"}, "unknown key"),
    ({"sport": ""}, "missing sport"),
    ({"shots": [[0, "main"], [0, "close_up"]]}, "first frames increasing"),
    ({"shots": [[0, "main"], ["x", "close_up"]]}, "shots must be"),
    ({"path": "a.jpg", "shots": [[0, "main"]]}, "shots are for clips"),
])
def test_bad_manifest_entries_are_refused(tmp_path, bad, match):
    entry = {"id": "x", "repo": "a/b", "commit": "0" * 40, "path": "v.mp4", "sport": "soccer",
             "camera": "main", "surface": "grass", "licence": "none", "split": "dev", **bad}
    import yaml
    path = tmp_path / "m.yaml"
    path.write_text(yaml.safe_dump({"sources": [entry]}))
    with pytest.raises(ValueError, match=match):
        load_manifest(path)


def test_shots_give_each_frame_its_camera():
    src = Source("x", "a/b", "0" * 40, "v.mp4", "soccer", "main", "grass", "none", "dev",
                 shots=((0, "main"), (480, "close_up"), (586, "main")))
    assert [src.camera_of(f) for f in (0, 479, 480, 585, 586, 10_000)] == \
        ["main", "main", "close_up", "close_up", "main", "main"]
    assert dataclasses.replace(src, shots=None).camera_of(500) == "main"
    japan = next(s for s in load_manifest() if s.id == "soccer_japan_qualifier")
    assert japan.camera_of(500) == "close_up"


def test_bench_footage_counts_each_camera_of_a_clip():
    from sportscal_core.bench.footage import FrameResult, summarise
    rows = [FrameResult(f"c#{i}", i < 8, "tracking", "", 0.7, 1.0, 1.0, support=0.5,
                        camera="main" if i < 10 else "close_up") for i in range(14)]
    lines = summarise("c", rows, 0.2)
    assert "  camera main: 10 frames, trusted 8 (80.0 %)" in lines
    assert "  camera close_up: 4 frames, trusted 0 (0.0 %)" in lines
    assert not any("camera" in x for x in summarise("c", rows[:10], 0.2))


def test_bench_footage_counts_trusted_centres_far_from_the_clips():
    """A clip's trusted poses whose centres lie metres from the clip's median centre (the far
    end of the centre-zoom trade-off: one broadcast camera does not move) are counted;
    untrusted ones and stills are not."""
    from sportscal_core.bench.footage import FrameResult, summarise

    def row(i, ok, y):
        return FrameResult(f"c#{i}", ok, "tracking", "", 0.7, 1.0, 1.0, support=0.5,
                           camera="main", pose={"center_m": [52.0, y, 15.0]})

    rows = [row(i, True, -40.0 + 0.1 * i) for i in range(8)]
    rows += [row(8, True, -20.0), row(9, True, -19.0), row(10, False, 0.0)]
    line = next(x for x in summarise("c", rows, 0.2, clip=True) if "trusted centres" in x)
    assert line.endswith("2 of 10 over 5 m"), line
    assert " 0.25 m median" in line, line
    assert not any("trusted centres" in x for x in summarise("c", rows, 0.2))


def _git(repo: Path, *args: str) -> str:
    return subprocess.run(["git", "-C", str(repo), *args], check=True, capture_output=True,
                          text=True).stdout.strip()


def test_materialise_reads_files_folders_and_globs_at_the_commit(tmp_path):
    repo = tmp_path / "mirror" / "owner+clips"
    (repo / "stills").mkdir(parents=True)
    _git(repo.parent, "init", "-q", str(repo))
    (repo / "clip.mp4").write_bytes(b"first")
    for i in range(3):
        (repo / "stills" / f"f{i}.jpg").write_bytes(bytes([i]))
    _git(repo, "add", ".")
    _git(repo, "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "one")
    commit = _git(repo, "rev-parse", "HEAD")
    (repo / "clip.mp4").write_bytes(b"second")  # a later change must not be read
    _git(repo, "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qam", "two")
    base = dict(repo="owner/clips", commit=commit, sport="soccer", camera="main",
                surface="grass", licence="none", split="dev")
    sources = [Source(id="clip", path="clip.mp4", **base),
               Source(id="folder", path="stills", **base),
               Source(id="glob", path="stills/f[12].jpg", **base)]
    out = tmp_path / "cache"
    log: list[str] = []
    materialise(sources, root=out, mirror=tmp_path / "mirror", log=log.append)
    assert (out / "clip" / "clip.mp4").read_bytes() == b"first"
    assert sorted(p.name for p in (out / "folder").glob("*.jpg")) == ["f0.jpg", "f1.jpg",
                                                                       "f2.jpg"]
    assert sorted(p.name for p in (out / "glob").glob("*.jpg")) == ["f1.jpg", "f2.jpg"]
    materialise(sources, root=out, mirror=tmp_path / "mirror", log=log.append)
    assert log[-3:] == ["clip: up to date", "folder: up to date", "glob: up to date"]
    with pytest.raises(OSError, match="missing.mp4 not found"):
        materialise([Source(id="gone", path="missing.mp4", **base)], root=out,
                    mirror=tmp_path / "mirror", log=log.append)


def _label_file(path: Path, h: np.ndarray, size: tuple[int, int], ids: list[int]) -> None:
    kp = np.zeros((57, 3))
    for i in ids:
        q = h @ np.array([*EAGLE_KEYPOINTS_M[i], 1.0])
        kp[i] = (q[0] / q[2] / size[0], q[1] / q[2] / size[1], 2)
    path.write_text("0 0.5 0.5 1 1 " + " ".join(f"{v:.6f}" for v in kp.ravel()))


def test_eagle_label_gives_the_camera_homography(tmp_path):
    cam = PTZCamera(2800.0, np.radians(25.0), np.radians(-11.0), np.array([52.0, -18.0, 12.0]),
                    (960, 540))
    ids = [8, 9, 10, 11, 48, 49]  # the left penalty area, its mark and the 16 m line's middle
    _label_file(tmp_path / "a.txt", cam.homography, (960, 540), ids)
    h = homography_from_eagle_label(tmp_path / "a.txt", (960, 540))
    assert iou_part(h, cam.homography, (960, 540), (0, 0, 105, 68)) > 0.995
    pts = np.array([EAGLE_KEYPOINTS_M[i] for i in ids])
    assert (np.c_[pts, np.ones(len(pts))] @ h[2] > 0).all()  # in front of the camera
    _label_file(tmp_path / "b.txt", cam.homography, (960, 540), [14, 42, 15])  # one line
    assert homography_from_eagle_label(tmp_path / "b.txt", (960, 540)) is None
    (tmp_path / "c.txt").write_text("0 0.5 0.5")
    with pytest.raises(ValueError, match="Eagle keypoint label"):
        homography_from_eagle_label(tmp_path / "c.txt", (960, 540))


def painted_frame(h: np.ndarray, seed: int = 0) -> np.ndarray:
    """A grass-and-crowd frame with the template painted white under ``h`` (12 cm lines)."""
    rng = np.random.default_rng(seed)
    crowd = cv2.resize(rng.integers(0, 256, (120, 214, 3)).astype(np.float32), SIZE,
                       interpolation=cv2.INTER_NEAREST)
    surface = render_surface_mask(h, SOCCER, SIZE) >= 128
    grass = np.float32([55, 135, 75]) + rng.normal(0, 3, (SIZE[1], SIZE[0], 3))
    img = np.where(surface[..., None], grass, crowd)
    alpha = render_edges(h, SOCCER, SIZE, physical_width=True).astype(np.float32)[..., None]
    img = img * (1 - alpha / 255) + np.float32([235, 238, 240]) * alpha / 255
    return np.clip(img, 0, 255).astype(np.uint8)


def test_image_support_tells_the_right_pose_from_one_two_metres_off():
    cam = load_prior("worldcup").sample(1, seed=4)[0]
    ridges = RidgeImage(painted_frame(cam.homography))
    right = image_support(ridges, cam.homography, SOCCER)
    off = image_support(ridges, cam.homography @ np.array([[1, 0, 2.0], [0, 1, 1.0],
                                                            [0, 0, 1]]), SOCCER)
    assert right.points > 100 and right.support > 0.5  # far 12 cm lines are sub-pixel
    assert off.support < 0.15


@pytest.fixture(scope="module")
def tiny_clip(tmp_path_factory):
    """A 12-frame synthetic pan of one camera (a clip made here) and a database holding that
    camera's centre."""
    folder = tmp_path_factory.mktemp("clip")
    prior = load_prior("worldcup").at_center()
    db = build_database(load_feature("hog"), prior, SOCCER, n=3000, seed=1, progress=False)
    db.save(folder / "db.npz")
    cam = PTZCamera(3000.0, np.radians(-8.0), np.radians(-11.0), prior.main.center_mean, SIZE)
    writer = cv2.VideoWriter(str(folder / "pan.avi"), cv2.VideoWriter_fourcc(*"MJPG"), 25, SIZE)
    for i in range(12):
        c = dataclasses.replace(cam, pan=cam.pan + np.radians(0.3 * i))
        writer.write(painted_frame(c.homography, seed=i))
    writer.release()
    return folder


def test_bench_footage_on_a_clip(tiny_clip, capsys, tmp_path):
    rc = cli_main(["bench", "footage", str(tiny_clip / "pan.avi"), "--database",
                   str(tiny_clip / "db.npz"), "--fallback", "none", "--detector", "classical",
                   "--sheets", str(tmp_path / "sheets")])
    out = capsys.readouterr().out
    assert rc == 0
    line = next(x for x in out.splitlines() if x.startswith("pan.avi"))
    frames, trusted = line.split(": ")[1].split(" frames, trusted ")
    assert int(frames) == 12
    assert int(trusted.split()[0]) >= 10, out
    check = next(x for x in out.splitlines() if "image check" in x)
    assert float(check.split("image check: ")[1].split(" %")[0]) >= 90.0, out
    centres = next(x for x in out.splitlines() if "trusted centres" in x)
    assert " 0 of " in centres, out  # one camera, no pose at the trade-off's far end
    sheet = cv2.imread(str(tmp_path / "sheets" / "dev_pan.avi.png"))
    assert sheet is not None and sheet.shape[1] == 3 * 640
    rows = (tmp_path / "sheets" / "dev_pan.avi.jsonl").read_text().splitlines()
    assert len(rows) == 12 and all(k in rows[0] for k in ("\"ok\"", "\"support\""))


def test_trust_looks_at_the_picture(tiny_clip):
    """A trusted pose the frame does not show (2 m off) is refused by the image check; the
    right one keeps its trust."""
    from sportscal_core.database import FeatureDatabase
    from sportscal_core.pipeline import Calibrator, CameraEstimate
    from sportscal_core.trust import NOT_IN_IMAGE
    db = FeatureDatabase.load(tiny_clip / "db.npz")
    cal = Calibrator(db, db.load_feature(), SOCCER)
    cam = load_prior("worldcup").sample(1, seed=4)[0]
    frame = painted_frame(cam.homography)
    off = cam.homography @ np.array([[1, 0, 2.0], [0, 1, 1.0], [0, 0, 1]])
    for h, ok in ((cam.homography, True), (off, False)):
        est = cal.check_image(CameraEstimate(True, "", 0.9, h, cam, timing_ms={"total": 1.0}),
                              frame)
        assert est.ok is ok and est.reason == ("" if ok else NOT_IN_IMAGE)
        assert est.timing_ms["total"] > 1.0 and "image" in est.timing_ms


def test_labelled_stills_give_their_cameras_and_positions(tmp_path):
    """Three stills (main-side, behind the right goal, a degenerate label): the first two
    fitted and placed at their prior positions, the behind-goal one as the twin the prior
    holds (behind the left goal); the held-out still (index 0 of ``thirds``) left alone."""
    from sportscal_core.footage.cameras import labelled_cameras
    from sportscal_core.footage.manifest import Source
    from sportscal_core.prior import load_prior

    size = (960, 540)
    cams = {"0": PTZCamera(2800.0, np.radians(10.0), np.radians(-11.0), [52.0, -18.0, 12.0],
                           size),
            "1": PTZCamera(2800.0, np.radians(25.0), np.radians(-11.0), [52.0, -18.0, 12.0],
                           size),
            "2": PTZCamera(2000.0, np.radians(-100.0), np.radians(-15.0),
                           [105.0 + 36.0, 30.0, 15.0], size)}
    ids = {"0": [8, 9, 10, 11, 48, 49], "1": [8, 9, 10, 11, 48, 49],
           "2": [16, 17, 18, 19, 20, 21, 22, 23, 55]}
    (tmp_path / "labels").mkdir()
    for name, cam in cams.items():
        cv2.imwrite(str(tmp_path / f"{name}.jpg"), np.zeros((size[1], size[0], 3), np.uint8))
        _label_file(tmp_path / "labels" / f"{name}.txt", cam.homography, size, ids[name])
    src = Source("x", "o/r", "0" * 40, "images", "soccer", "mixed", "grass", "", "thirds",
                 labels="labels")
    got = labelled_cameras(src, tmp_path, load_prior("soccer"), (105.0, 68.0))
    assert [c.name for c in got] == ["1.jpg", "2.jpg"]
    main, behind = got
    assert main.position == "main_near" and behind.position == "behind_goal"
    np.testing.assert_allclose(main.camera.center, [52.0, -18.0, 12.0], atol=0.05)
    np.testing.assert_allclose(behind.camera.center, [-36.0, 38.0, 15.0], atol=0.05)
    assert abs(main.focal_at_reference - 2800.0 * 1280 / 960) < 5
