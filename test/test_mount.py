"""A known camera mount: survey input, half-turn twins, candidates moved to the mount."""
import numpy as np
import pytest

from sportscal_core.camera import CameraBatch, aim_points
from sportscal_core.mount import Mount, half_turn, half_turn_matrix
from sportscal_core.prior import load_prior

PITCH = (105.0, 68.0)


def _normalised(h: np.ndarray) -> np.ndarray:
    return h / h[..., 2:3, 2:3]


def test_a_half_turned_camera_sees_the_turned_field_the_same():
    cams = load_prior("soccer").sample(300, seed=4)
    twins = CameraBatch.from_array(half_turn(cams.as_array(), PITCH), cams.image_size)
    np.testing.assert_allclose(_normalised(twins.homographies()),
                               _normalised(cams.homographies() @ half_turn_matrix(PITCH)),
                               atol=1e-6)
    np.testing.assert_allclose(twins.center[:, :2], np.array(PITCH) - cams.center[:, :2])
    np.testing.assert_allclose(half_turn(twins.as_array(), PITCH), cams.as_array(), atol=1e-9)


def test_candidates_moved_to_the_mount_aim_at_the_same_ground_point():
    cams = load_prior("soccer").sample(400, seed=6)
    mount = Mount(np.array([52.0, 75.0, 14.0]))  # a reverse-angle head on the far side
    moved = mount.aimed(cams, PITCH)
    np.testing.assert_array_equal(moved.center, np.tile(mount.center, (len(cams), 1)))
    a = mount.nearer_twin(cams.as_array(), PITCH)
    before = aim_points(a[:, 1], a[:, 2], a[:, 3], a[:, 4:7])
    after = aim_points(moved.pan, moved.tilt, moved.roll, moved.center)
    hit = np.isfinite(before).all(axis=1)
    assert hit.mean() > 0.95
    np.testing.assert_allclose(after[hit], before[hit], atol=1e-6)
    # main-side candidates are turned to the far side, where the mount is
    assert np.all(a[cams.center[:, 1] < 0, 5] > PITCH[1])


@pytest.mark.parametrize("text, center, tol", [("52.5,-40,15", (52.5, -40, 15), 1.0),
                                               ("-30, 34, 14, 0.3", (-30, 34, 14), 0.3)])
def test_mount_from_the_command_line(text, center, tol):
    m = Mount.parse(text)
    np.testing.assert_array_equal(m.center, center)
    assert m.tolerance_m == tol


@pytest.mark.parametrize("text", ["1,2", "1,2,3,4,5", "a,b,c", "1,2,-3", "1,2,3,-1",
                                  "nan,2,3"])
def test_bad_mounts_are_refused(text):
    with pytest.raises(ValueError, match="mount"):
        Mount.parse(text)


def test_mount_survey_file(tmp_path):
    f = tmp_path / "robot_head_2.yaml"
    f.write_text("center_m: [-31.5, 34.0, 13.2]\ntolerance_m: 0.5\n")
    m = Mount.from_file(f)
    assert m.name == "robot_head_2" and m.tolerance_m == 0.5
    np.testing.assert_array_equal(m.center, [-31.5, 34.0, 13.2])
    f.write_text("centre: [1, 2, 3]\n")
    with pytest.raises(ValueError, match="center_m"):
        Mount.from_file(f)
    with pytest.raises(ValueError, match="cannot read"):
        Mount.from_file(tmp_path / "missing.yaml")


def test_the_calibrator_node_reads_its_mount_parameters(tmp_path):
    from sportscal_ros.calibrator_node import mount_from_parameters
    assert mount_from_parameters([0.0], 1.0, "") is None
    m = mount_from_parameters([52.5, -40.0, 14.0], 0.5, "")
    np.testing.assert_array_equal(m.center, [52.5, -40.0, 14.0])
    assert m.tolerance_m == 0.5
    f = tmp_path / "head.yaml"
    f.write_text("center_m: [1.0, 2.0, 3.0]\n")
    assert mount_from_parameters([0.0], 1.0, str(f)).name == "head"
    for center, survey in (([52.5, -40.0], ""), ([1.0, 2.0, 3.0], str(f))):
        with pytest.raises(ValueError, match="mount"):
            mount_from_parameters(center, 1.0, survey)
