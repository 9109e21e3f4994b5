"""PTZ camera model: conventions, round trips, homography decomposition and fitting."""
import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from sportscal_core.camera import (CameraBatch, PTZCamera, aim_points, apply_homography,
                                   front_of_camera, homographies, ptz_angles, ptz_rotation,
                                   to_image)
from sportscal_core.camera_fit import decompose_homography, fit_camera, normalize_homography
from sportscal_core.prior import load_prior

WORLDCUP = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "worldcup2014"
SIZE = (1280, 720)


def random_cameras(n: int, seed: int = 1) -> list[PTZCamera]:
    rng = np.random.default_rng(seed)
    return [PTZCamera(rng.uniform(1000, 6000), np.radians(rng.uniform(-35, 35)),
                      np.radians(rng.uniform(-15, -5)),
                      rng.normal([52, -45, 17], [2, 9, 3]), SIZE,
                      np.radians(rng.uniform(-0.5, 0.5))) for _ in range(n)]


def optical_axis(cam: PTZCamera) -> np.ndarray:
    return cam.R.T @ np.array([0.0, 0.0, 1.0])


def test_level_camera_looks_along_plus_y():
    cam = PTZCamera(2000.0, 0.0, 0.0, [52.5, -40.0, 15.0])
    np.testing.assert_allclose(optical_axis(cam), [0, 1, 0], atol=1e-12)
    # image x is field +X, image y is field -Z (down)
    np.testing.assert_allclose(cam.R[0], [1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(cam.R[1], [0, 0, -1], atol=1e-12)


def test_pan_right_and_tilt_down_signs():
    right = PTZCamera(2000.0, np.radians(20), 0.0, [52.5, -40.0, 15.0])
    down = PTZCamera(2000.0, 0.0, np.radians(-10), [52.5, -40.0, 15.0])
    axis = optical_axis(right)
    assert axis[0] > 0.3 and axis[2] == pytest.approx(0, abs=1e-12)
    np.testing.assert_allclose(np.degrees(np.arctan2(axis[0], axis[1])), 20, atol=1e-9)
    axis = optical_axis(down)
    np.testing.assert_allclose(np.degrees(np.arcsin(axis[2])), -10, atol=1e-9)
    # a point further along +X appears further right in the image
    u = down.project(np.array([[50.0, 10.0], [55.0, 10.0]]))[:, 0]
    assert u[1] > u[0]


def test_horizon_roll_is_the_picture_rotation():
    """Level base: a level horizon at any pan and tilt. Roll r turns the picture by r about
    the optical axis at any pan (behind a goal as on the main camera); upside down: pi."""
    r = np.radians(2.0)
    for pan in np.radians([-60.0, 0.0, 35.0, 90.0]):
        level = PTZCamera(2000.0, pan, np.radians(-15.0), [0.0, -40.0, 15.0], (1280, 720))
        assert abs(level.horizon_roll) < 1e-12
    for pan_deg in (0.0, 45.0, 90.0, 180.0):
        cam = PTZCamera(2000.0, np.radians(pan_deg), np.radians(-15.0), [0.0, -40.0, 15.0],
                        (1280, 720), r)
        assert cam.horizon_roll == pytest.approx(r, abs=1e-12)
    flipped = PTZCamera(2000.0, np.pi, np.radians(-15.0), [0.0, -40.0, 15.0], (1280, 720), np.pi)
    assert abs(flipped.horizon_roll) == pytest.approx(np.pi, abs=1e-9)


def test_rotation_angle_round_trip():
    rng = np.random.default_rng(0)
    pan, tilt, roll = rng.uniform(-3.1, 3.1, 500), *rng.uniform(-1.2, 1.2, (2, 500))
    r = ptz_rotation(pan, tilt, roll)
    assert r.shape == (500, 3, 3)
    np.testing.assert_allclose(r @ np.swapaxes(r, 1, 2), np.broadcast_to(np.eye(3), r.shape),
                               atol=1e-12)
    back = ptz_angles(r)
    np.testing.assert_allclose(np.stack(back), np.stack([pan, tilt, roll]), atol=1e-9)


def test_homography_is_projection_of_ground_plane():
    for cam in random_cameras(5):
        np.testing.assert_allclose(cam.homography, cam.P[:, [0, 1, 3]], rtol=1e-12)
        pts = np.array([[10.0, 5.0], [52.0, 30.0], [100.0, 60.0]])
        np.testing.assert_allclose(apply_homography(cam.homography, pts), cam.project(pts),
                                   atol=1e-9)


def test_batch_homographies_match_single_cameras():
    cams = random_cameras(20)
    batch = CameraBatch.from_array(np.array([[c.focal_length, c.pan, c.tilt, c.roll, *c.center]
                                             for c in cams]), SIZE)
    hs = batch.homographies()
    for h, cam in zip(hs, cams):
        np.testing.assert_allclose(h, cam.homography, rtol=1e-12)
    np.testing.assert_allclose(batch[3].homography, cams[3].homography, rtol=1e-12)
    small = batch.homographies((320, 180))
    np.testing.assert_allclose(apply_homography(small[0], np.array([[52.0, 30.0]])) * 4,
                               apply_homography(hs[0], np.array([[52.0, 30.0]])), atol=1e-9)
    np.testing.assert_allclose(homographies(cams[0].focal_length, cams[0].pan, cams[0].tilt,
                                            cams[0].roll, cams[0].center, SIZE), hs[0])


def test_project_back_project_round_trip():
    rng = np.random.default_rng(2)
    for cam in random_cameras(10):
        px = rng.uniform([0, 400], [1280, 720], (100, 2))
        ground = cam.back_project(px)
        ok = np.isfinite(ground[:, 0])
        assert ok.mean() > 0.9
        np.testing.assert_allclose(cam.project(ground[ok]), px[ok], atol=1e-9)
    sky = PTZCamera(2000.0, 0.0, np.radians(10), [52, -40, 15]).back_project(np.array([[640, 0.0]]))
    assert np.all(np.isnan(sky))


def test_front_of_camera():
    cam = PTZCamera(2000.0, 0.0, np.radians(-10), [52.5, -40.0, 15.0])
    inside = front_of_camera(cam.homography, np.array([[52.5, 30.0], [52.5, -60.0]]))
    assert inside.tolist() == [True, False]


def test_one_in_front_test_for_h_homogeneous_points_and_p():
    """to_image: the same pixels and the same in-front flags for field points through H, the
    same points homogeneous, any positive scale of H, and their 3-D points through P; a point
    on the camera's plane (w = 0) is behind, and a negative scale turns every flag."""
    cam = PTZCamera(2000.0, 0.3, np.radians(-10), [52.5, -40.0, 15.0])
    pts = np.array([[52.5, 30.0], [80.0, 10.0], [52.5, -60.0], [10.0, -45.0]])
    hom = np.c_[pts, np.ones(len(pts))]
    u, front = to_image(cam.homography, pts)
    for h, p in ((cam.homography, hom), (1e-6 * cam.homography, pts),
                 (1e6 * cam.homography, hom), (cam.P, np.c_[pts, np.zeros(len(pts))])):
        u2, front2 = to_image(h, p)
        assert front2.tolist() == front.tolist() == [True, True, False, False]
        np.testing.assert_allclose(u2[front2], u[front], rtol=1e-9)
    assert not to_image(-cam.homography, pts)[1][:2].any()
    axis = cam.R[2]  # optical axis, field frame: the ground point of depth 0 lies behind the foot
    on_plane = cam.center[:2] + cam.center[2] * axis[2] / np.hypot(*axis[:2]) \
        * axis[:2] / np.hypot(*axis[:2])
    assert abs((np.r_[on_plane, 0.0] - cam.center) @ axis) < 1e-9
    assert not to_image(cam.homography, on_plane[None])[1][0]


def test_projection_matrix_round_trip():
    for cam in random_cameras(10):
        back = PTZCamera.from_projection(-2.5 * cam.P, SIZE)
        np.testing.assert_allclose([back.focal_length, back.pan, back.tilt, back.roll],
                                   [cam.focal_length, cam.pan, cam.tilt, cam.roll], atol=1e-9)
        np.testing.assert_allclose(back.center, cam.center, atol=1e-9)


@pytest.mark.parametrize("scale", [1.0, -3.1, 1e-4])
def test_decompose_homography_round_trip(scale):
    for cam in random_cameras(10):
        back = decompose_homography(scale * cam.homography, SIZE)
        np.testing.assert_allclose([back.focal_length, back.pan, back.tilt, back.roll],
                                   [cam.focal_length, cam.pan, cam.tilt, cam.roll], atol=1e-9,
                                   rtol=1e-9)
        np.testing.assert_allclose(back.center, cam.center, atol=1e-9)


def test_fit_camera_with_known_center_recovers_ptz():
    for cam in random_cameras(5, seed=7):
        start = PTZCamera(cam.focal_length * 1.1, cam.pan + 0.02, cam.tilt - 0.01, cam.center,
                          SIZE)
        back = fit_camera(cam.homography, SIZE, center=cam.center, initial=start)
        np.testing.assert_allclose([back.focal_length, back.pan, back.tilt, back.roll],
                                   [cam.focal_length, cam.pan, cam.tilt, cam.roll], atol=1e-6,
                                   rtol=1e-7)


def test_fit_camera_is_nearest_camera_for_noisy_homography():
    cam = random_cameras(1, seed=3)[0]
    noisy = cam.homography @ np.array([[1.0, 2e-4, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    fitted = fit_camera(noisy, SIZE)
    grid = np.array([[40.0, 10.0], [60.0, 10.0], [50.0, 40.0]])
    err_fit = np.linalg.norm(apply_homography(fitted.homography, grid) -
                             apply_homography(noisy, grid), axis=1).max()
    err_true = np.linalg.norm(apply_homography(cam.homography, grid) -
                              apply_homography(noisy, grid), axis=1).max()
    assert err_fit <= err_true + 1e-6


def test_bad_camera_and_homography_input():
    with pytest.raises(ValueError):
        PTZCamera(float("nan"), 0.0, 0.0, [0, 0, 10])
    with pytest.raises(ValueError):
        PTZCamera(-5.0, 0.0, 0.0, [0, 0, 10])
    with pytest.raises(ValueError):
        normalize_homography(np.zeros((3, 3)), SIZE)
    with pytest.raises(ValueError):
        normalize_homography(np.full((3, 3), np.inf), SIZE)


@pytest.fixture(scope="module")
def worldcup_cameras() -> dict:
    path = WORLDCUP / "train_val_cameras.json"
    if not path.is_file():
        pytest.skip(f"shared WorldCup data not found at {WORLDCUP}")
    return json.loads(path.read_text())["cameras"]


def test_worldcup_cameras_follow_the_convention(worldcup_cameras):
    """Real fitted cameras decompose into the paper's ranges: pan ~+-35, tilt -15..-5 deg."""
    for key, entry in worldcup_cameras.items():
        u, v, f, rx, ry, rz, cx, cy, cz = entry["camera9"]
        r = cv2.Rodrigues(np.array([rx, ry, rz]))[0]
        pan, tilt, roll = np.degrees(ptz_angles(r))
        assert (u, v) == (640.0, 360.0)
        assert -45 < pan < 45 and -17 < tilt < -5 and abs(roll) < 1.5, key
        cam = PTZCamera(f, np.radians(pan), np.radians(tilt), [cx, cy, cz], SIZE, np.radians(roll))
        np.testing.assert_allclose(cam.R, r, atol=1e-12)
        assert cz > 5 and cy < 0  # above the field, behind the near touchline


def test_worldcup_cameras_reproduce_their_homographies(worldcup_cameras):
    """FORMAT.md: the 22 PTZ-fitted cameras approximate the ground truth (IoU_part >= 0.9)."""
    from sportscal_core.metrics import WORLDCUP_FIELD_RECT, load_worldcup_homographies, iou_part
    truth = load_worldcup_homographies(WORLDCUP / "train_val_homographies.json")
    for key, entry in worldcup_cameras.items():
        u, v, f, rx, ry, rz, cx, cy, cz = entry["camera9"]
        pan, tilt, roll = ptz_angles(cv2.Rodrigues(np.array([rx, ry, rz]))[0])
        cam = PTZCamera(f, float(pan), float(tilt), [cx, cy, cz], SIZE, float(roll))
        iou = iou_part(cam.homography, truth[int(key.split("/")[1])], SIZE, WORLDCUP_FIELD_RECT)
        assert iou >= 0.9, key
        assert iou == pytest.approx(entry["iou_vs_homography"], abs=0.02), key


def test_best_fit_cameras_of_the_worldcup_ground_truth(worldcup_cameras):
    """Free-centre fits of all 209 hand-made homographies: mean IoU_part ~0.99 (the ground
    truth is a few px off any pinhole camera), centres near the venue prior."""
    from sportscal_core.metrics import WORLDCUP_FIELD_RECT, load_worldcup_homographies, iou_part
    truth = load_worldcup_homographies(WORLDCUP / "train_val_homographies.json")
    ious, centers = [], []
    for h in truth.values():
        cam = fit_camera(h, SIZE)
        ious.append(iou_part(cam.homography, h, SIZE, WORLDCUP_FIELD_RECT))
        centers.append(cam.center)
    assert np.mean(ious) >= 0.985 and np.min(ious) > 0.9
    np.testing.assert_allclose(np.mean(centers, 0), [52.4, -45.2, 16.8], atol=1.5)


def test_aim_points_is_where_the_image_centre_meets_the_ground():
    cams = load_prior("worldcup").sample(50, seed=2)
    g = aim_points(cams.pan, cams.tilt, cams.roll, cams.center)
    for i in range(len(cams)):
        q = np.linalg.solve(cams[i].homography, [640.0, 360.0, 1.0])  # image centre -> field
        np.testing.assert_allclose(g[i], q[:2] / q[2], atol=1e-6)
    # looking down 45 deg along +Y from 10 m up, 10 m before the origin: aims at the origin
    np.testing.assert_allclose(aim_points(0.0, -np.pi / 4, 0.0, [0.0, -10.0, 10.0]), [0, 0],
                               atol=1e-9)
    assert np.isnan(aim_points(0.0, 0.1, 0.0, [0.0, -10.0, 10.0])).all()  # above the horizon
