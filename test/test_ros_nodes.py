"""The ROS nodes as real processes: bundled bag replay through detector + calibrator, outputs
checked against the bag's ground truth; parameters; start-up failures; bringup; conversions."""
from __future__ import annotations

import math
import signal
import time

import numpy as np
import pytest

from ros_helpers import (PARAMS, REPO, Proc, RosProbe, build_hog_db, console, set_parameters,
                         start_node, values_of)

SOCCER_BAG = REPO / "bags" / "soccer_synthetic"


@pytest.fixture(scope="session")
def hog_db(tmp_path_factory):
    return build_hog_db(tmp_path_factory)


# --------------------------------------------------------------------------- conversions


def test_pose_and_camera_info_conventions():
    from std_msgs.msg import Header

    from sportscal_core.camera import PTZCamera
    from sportscal_ros.conversions import (camera_from_msgs, camera_info_msg, homography_from_msg,
                                           homography_from_pose, homography_msg,
                                           joint_state_msg, matrix_from_quaternion, pose_msg)
    cam = PTZCamera(2500.0, math.radians(20.0), math.radians(-11.0), [52.0, -45.0, 17.0],
                    (1280, 720), math.radians(0.3))
    header = Header(frame_id="camera")
    header.stamp.sec, header.stamp.nanosec = 12, 345
    pose = pose_msg(cam, header)
    info = camera_info_msg(cam.focal_length, 1280, 720, header)
    assert pose.header.frame_id == "field" and info.header.frame_id == "camera"
    assert (pose.header.stamp.sec, pose.header.stamp.nanosec) == (12, 345)
    o = pose.pose.orientation
    r_opt_in_field = matrix_from_quaternion(o.x, o.y, o.z, o.w)
    np.testing.assert_allclose(r_opt_in_field, cam.R.T, atol=1e-12)
    # optical z (forward) at pan 20 deg right, looking down: +X and +Y components, Z < 0
    z = r_opt_in_field[:, 2]
    assert z[0] > 0 and z[1] > 0 and z[2] < 0
    np.testing.assert_allclose([pose.pose.position.x, pose.pose.position.y,
                                pose.pose.position.z], cam.center)
    # CameraInfo counts pixel centres at integers: the principal point is (w-1)/2, (h-1)/2
    ros_k = cam.K - np.array([[0, 0, 0.5], [0, 0, 0.5], [0, 0, 0]])
    np.testing.assert_allclose(np.reshape(info.k, (3, 3)), ros_k)
    np.testing.assert_allclose(np.reshape(info.p, (3, 4))[:, :3], ros_k)
    np.testing.assert_allclose(homography_from_pose(pose, info), cam.homography, rtol=1e-9)
    assert (info.width, info.height, info.distortion_model) == (1280, 720, "plumb_bob")
    back = camera_from_msgs(pose, info)
    assert back.pan == pytest.approx(cam.pan) and back.tilt == pytest.approx(cam.tilt)
    assert back.roll == pytest.approx(cam.roll) and back.focal_length == cam.focal_length
    h = homography_from_pose(pose, info)
    h_cam = cam.homography
    np.testing.assert_allclose(h / h[2, 2], h_cam / h_cam[2, 2], rtol=1e-9, atol=1e-9)
    hm = homography_msg(h_cam)
    assert [d.label for d in hm.layout.dim] == ["rows", "cols"]
    assert [(d.size, d.stride) for d in hm.layout.dim] == [(3, 9), (3, 3)]
    np.testing.assert_allclose(homography_from_msg(hm), h_cam / h_cam[2, 2])
    js = joint_state_msg(cam.pan, cam.tilt, header)
    assert list(js.name) == ["pan", "tilt"] and js.position[0] == pytest.approx(cam.pan)


def test_pose_covariance_axes_and_units():
    """camera_pose_covariance: the pose of camera_pose; 6 x 6 over x, y, z (m) and rotations
    about the field's X, Y, Z (rad). Pan turns about the field's Z (roll 0, any tilt), tilt
    about the horizontal axis across the view; the centre block is the centre's."""
    from std_msgs.msg import Header

    from sportscal_core.camera import PTZCamera
    from sportscal_ros.conversions import pose_covariance_msg, pose_msg
    cam = PTZCamera(2500.0, math.radians(20.0), math.radians(-11.0), [52.0, -45.0, 17.0],
                    (1280, 720))
    header = Header(frame_id="camera")
    cov = np.zeros((7, 7))  # pan, tilt, roll (rad), ln f, centre (m)
    cov[0, 0], cov[1, 1], cov[3, 3] = 1e-6, 4e-6, 1e-4
    cov[4:, 4:] = np.diag([0.01, 0.04, 0.09])
    msg = pose_covariance_msg(cam, cov, header)
    assert msg.header.frame_id == "field" and msg.pose.pose == pose_msg(cam, header).pose
    c = np.reshape(msg.pose.covariance, (6, 6))
    np.testing.assert_allclose(c[:3, :3], cov[4:, 4:])
    np.testing.assert_allclose(c[:3, 3:], 0.0, atol=1e-18)
    pan_only = np.zeros((7, 7))
    pan_only[0, 0] = 1e-6
    rot = np.reshape(pose_covariance_msg(cam, pan_only, header).pose.covariance, (6, 6))[3:, 3:]
    np.testing.assert_allclose(rot, np.diag([0.0, 0.0, 1e-6]), atol=1e-12)
    tilt_only = np.zeros((7, 7))
    tilt_only[1, 1] = 4e-6
    rot = np.reshape(pose_covariance_msg(cam, tilt_only, header).pose.covariance, (6, 6))[3:, 3:]
    axis = np.array([math.cos(cam.pan), -math.sin(cam.pan), 0.0])  # horizontal, across view
    np.testing.assert_allclose(rot, 4e-6 * np.outer(axis, axis), atol=1e-12)
    with pytest.raises(ValueError):
        pose_covariance_msg(cam, None, header)


# --------------------------------------------------------------------------- bag replay


def _ground_truth(bag):
    from geometry_msgs.msg import PoseStamped
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import CameraInfo

    from sportscal_ros.bag.store import BagReader
    from sportscal_ros.conversions import homography_from_pose, stamp_ns
    poses, infos, image_stamps = {}, {}, set()
    with BagReader(bag) as r:
        for m in r.messages():
            t = m.timestamp_ns
            if m.topic == "/camera/image/compressed":
                image_stamps.add(t)
            elif m.topic == "/ground_truth/camera_pose":
                poses[t] = deserialize_message(m.data, PoseStamped)
                assert stamp_ns(poses[t].header) == t
            elif m.topic == "/ground_truth/camera_info":
                infos[t] = deserialize_message(m.data, CameraInfo)
    truth = {t: homography_from_pose(poses[t], infos[t]) for t in image_stamps}
    return image_stamps, truth


@pytest.mark.skipif(not SOCCER_BAG.is_dir(), reason="bundled bag bags/soccer_synthetic missing")
def test_bag_replay_through_detector_and_calibrator(ros_env, tmp_path, hog_db):
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
    from sensor_msgs.msg import CameraInfo, Image, JointState
    from std_msgs.msg import Float64MultiArray

    from sportscal_core.fields import load_template
    from sportscal_core.metrics import iou_part
    from sportscal_ros.conversions import (homography_from_msg, homography_from_pose,
                                           stamp_ns, status_values)

    image_stamps, truth = _ground_truth(SOCCER_BAG)
    ns = ["-r", "__ns:=/camera", "-p", "compressed:=true"]
    det = start_node("detector", ros_env, tmp_path, *ns)
    cal = start_node("calibrator", ros_env, tmp_path, *ns, "-p", f"database:={hog_db}")
    probe = RosProbe(ros_env)
    try:
        # images raw (deserialized afterwards): the probe must keep up with the nodes
        got = {name: probe.collect(t, "/camera/" + name, raw=t is Image) for name, t in (
            ("edges", Image), ("camera_pose", PoseStamped), ("camera_info", CameraInfo),
            ("ptz", JointState), ("homography", Float64MultiArray),
            ("camera_pose_covariance", PoseWithCovarianceStamped),
            ("calibration_status", DiagnosticArray), ("overlay", Image))}
        diags = probe.collect(DiagnosticArray, "/diagnostics")
        assert probe.wait_for(lambda: probe.node.count_subscribers("/camera/edges") >= 2
                              and probe.node.count_subscribers("/camera/image/compressed") >= 1,
                              60, (det, cal)), det.output() + cal.output()
        play = Proc(console("sportscal-bag") + ["play", str(SOCCER_BAG), "--topics",
                                                "/camera/image/compressed",
                                                "--wait-subscribers", "10"],
                    ros_env, tmp_path / "play.log")
        assert play.wait(60) == 0, play.output()
        n_status = -1
        while n_status != len(got["calibration_status"]):  # drain
            n_status = len(got["calibration_status"])
            time.sleep(1.5)
        assert det.alive() and cal.alive(), det.output() + cal.output()
    finally:
        rc_det = det.stop(signal.SIGTERM)
        rc_cal = cal.stop(signal.SIGINT)
        probe.close()
    assert rc_det == 0, det.output()
    assert rc_cal == 0, cal.output()
    assert "ready in" in cal.output() and "ready in" in det.output()

    from rclpy.serialization import deserialize_message
    msgs = {k: [deserialize_message(m, Image) if isinstance(m, bytes) else m for _, m in v]
            for k, v in got.items()}
    # every output carries the stamp of an input frame (homography has no header)
    for name in ("edges", "camera_pose", "camera_info", "ptz", "calibration_status", "overlay",
                 "camera_pose_covariance"):
        stamps = {stamp_ns(m.header) for m in msgs[name]}
        assert stamps <= image_stamps, f"{name}: stamps not from the bag"
    assert msgs["edges"] and all(m.encoding == "mono8" and m.header.frame_id == "camera"
                                 and (m.width, m.height) == (1280, 720) for m in msgs["edges"])
    assert all(m.header.frame_id == "field" for m in msgs["camera_pose"])
    assert all(m.header.frame_id == "camera" for m in msgs["camera_info"] + msgs["ptz"])
    assert msgs["overlay"], "overlay subscribed but nothing published"
    assert all(m.encoding == "bgr8" for m in msgs["overlay"])

    # untrusted frames publish nothing; trusted ones publish all four outputs
    status = {stamp_ns(m.header): status_values(m.status[0]) for m in msgs["calibration_status"]}
    trusted = {s for s, v in status.items() if v["ok"] == "true"}
    untrusted = set(status) - trusted
    pose_stamps = [stamp_ns(m.header) for m in msgs["camera_pose"]]
    assert not set(pose_stamps) & untrusted, "pose published for an untrusted frame"
    # (reliable keep-last 10 may drop a message when a subscriber lags; nearly all arrive)
    assert len(set(pose_stamps) & trusted) >= 0.9 * len(trusted)
    assert [stamp_ns(m.header) for m in msgs["camera_info"]] == pose_stamps
    assert [stamp_ns(m.header) for m in msgs["ptz"]] == pose_stamps
    assert [stamp_ns(m.header) for m in msgs["camera_pose_covariance"]] == pose_stamps
    for pose, cov in zip(msgs["camera_pose"], msgs["camera_pose_covariance"]):
        c = np.reshape(cov.pose.covariance, (6, 6))
        assert cov.header.frame_id == "field" and cov.pose.pose == pose.pose
        assert np.all(np.isfinite(c)) and np.all(np.diag(c) >= 0) and np.allclose(c, c.T)
        assert np.all(np.diag(c)[3:] > 0)  # orientation always estimated
    for s in trusted:  # the sigmas of pan, tilt and focal length of each trusted frame
        assert all(float(status[s][k]) > 0 for k in (
            "pan_sigma_rad", "tilt_sigma_rad", "focal_length_sigma_rel",
            "focal_length_sigma_px")), status[s]
    assert len(msgs["homography"]) == len(pose_stamps)
    for s in untrusted:
        assert status[s]["reason"], "an untrusted frame must say why"

    # accuracy against ground truth
    template = load_template("soccer")
    rect = (0.0, 0.0, template.length, template.width)
    infos = {stamp_ns(m.header): m for m in msgs["camera_info"]}
    ious, ious_h = [], []
    for pose, hmsg in zip(msgs["camera_pose"], msgs["homography"]):
        s = stamp_ns(pose.header)
        ious.append(iou_part(homography_from_pose(pose, infos[s]), truth[s], (1280, 720), rect))
        ious_h.append(iou_part(homography_from_msg(hmsg), truth[s], (1280, 720), rect))
    share = len(pose_stamps) / len(image_stamps)
    print(f"\nreplay: {len(image_stamps)} frames, {len(msgs['edges'])} edge images, "
          f"{len(status)} processed, {len(pose_stamps)} calibrated ({100 * share:.0f} % of "
          f"frames), mean IoU_part {np.mean(ious):.4f} (camera) {np.mean(ious_h):.4f} "
          f"(homography), min {np.min(ious):.4f}")
    assert len(pose_stamps) >= 20
    assert np.mean(ious) >= 0.9
    assert np.mean(ious_h) >= 0.9

    names = {}
    for _, d in diags:
        names.update(values_of(d))
    det_diag = names["sportscal: /camera/detector"]
    cal_diag = names["sportscal: /camera/calibrator"]
    for key in ("received", "published", "skipped", "input_rate_hz", "latency_ms_p50"):
        assert key in det_diag
    for key in ("received", "calibrated", "calibrated_share", "pose_rate_hz", "latency_ms_p95",
                "confidence_last", "state"):
        assert key in cal_diag


# --------------------------------------------------------------------------- parameters


def test_parameters_declared_with_descriptions_and_ranges(hog_db):
    import rclpy
    from rclpy.context import Context
    from rclpy.parameter import Parameter

    from sportscal_ros.calibrator_node import CalibratorNode
    from sportscal_ros.detector_node import DetectorNode
    ctx = Context()
    rclpy.init(context=ctx, args=["x", "--ros-args", "--params-file", str(PARAMS),
                                  "-p", f"database:={hog_db}", "-p", "top_k:=8",
                                  "-p", "mount_center_m:=[52.5, -40.0, 14.0]",
                                  "-p", "mount_tolerance_m:=0.5"])
    try:
        cal, det = CalibratorNode(context=ctx), DetectorNode(context=ctx)
        assert cal.get_parameter("sport").value == "soccer"
        assert cal.get_parameter("top_k").value == 8
        assert cal.calibrator.config.top_k == 8
        np.testing.assert_array_equal(cal.calibrator.mount.center, [52.5, -40.0, 14.0])
        assert cal.calibrator.mount.tolerance_m == 0.5
        assert det.get_parameter("detector").value == "classical"
        names = ["sport", "prior", "database", "feature", "confidence_threshold", "top_k",
                 "compressed", "diagnostics_period_s", "tracking", "mount_center_m",
                 "mount_tolerance_m", "mount_file", "input_queue_depth", "hurry_wait_ms"]
        for d in cal.describe_parameters(names):
            assert d.description, d.name
        (conf, top_k, period) = cal.describe_parameters(["confidence_threshold", "top_k",
                                                         "diagnostics_period_s"])
        assert (conf.floating_point_range[0].from_value,
                conf.floating_point_range[0].to_value) == (0.0, 1.0)
        assert (top_k.integer_range[0].from_value, top_k.integer_range[0].to_value) == (1, 256)
        assert period.floating_point_range[0].from_value > 0
        for d in det.describe_parameters(["detector", "compressed", "diagnostics_period_s"]):
            assert d.description, d.name
        # out of range: refused; in range: applied to the running calibrator
        assert not cal.set_parameters([Parameter("confidence_threshold", value=2.0)])[0].successful
        assert cal.set_parameters([Parameter("confidence_threshold", value=0.7)])[0].successful
        assert cal.calibrator.config.confidence_threshold == 0.7
        assert cal.input_qos.depth == 4
        assert not cal.set_parameters([Parameter("input_queue_depth", value=1)])[0].successful
        assert cal.set_parameters([Parameter("hurry_wait_ms", value=0.0)])[0].successful
        assert cal.hurry_wait_ms == 0.0
        assert not cal.set_parameters([Parameter("sport", value="tennis")])[0].successful
        cal.destroy_node()
        det.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)


def test_an_overlay_over_the_shared_memory_segment_is_counted_not_published(
        hog_db, tmp_path, monkeypatch):
    """The calibrator reads its transport's largest message from the profile in effect; a
    frame whose bgr8 overlay exceeds it is counted ``overlay_too_large`` and not drawn or
    published, a smaller one is published."""
    import rclpy
    from rclpy.context import Context

    from sportscal_ros.calibrator_node import CalibratorNode
    from sportscal_ros.conversions import status_values
    from sportscal_ros.dds_profile import (PROFILE_ENV_VARS, packaged_profile_path,
                                           profile_with_segment)
    from sportscal_ros.image_conversion import array_to_image
    small = profile_with_segment(packaged_profile_path(), 1 << 20, tmp_path)  # 1 MiB
    for var in PROFILE_ENV_VARS:
        monkeypatch.setenv(var, small)
    ctx = Context()
    rclpy.init(context=ctx, args=["x", "--ros-args", "-p", f"database:={hog_db}"])
    try:
        cal = CalibratorNode(context=ctx)
        sent = []
        cal.overlay_pub.publish = sent.append
        for i, (w, h) in enumerate(((1280, 720), (320, 180))):  # 2.8 MB, 173 kB
            msg = array_to_image(np.zeros((h, w, 3), np.uint8), "bgr8")
            msg.header.stamp.sec = i + 1
            cal._on_frame(msg)
            cal._publish_overlay(msg.header, None)
        assert cal.outcomes["overlay_too_large"] == 1
        assert [(m.width, m.height) for m in sent] == [(320, 180)]
        diags = []
        cal.diag_pub.publish = diags.append
        cal._publish_diagnostics()  # the count is reported; no frame counts as processed
        values = status_values(diags[-1].status[0])
        assert values["overlay_too_large"] == "1" and values["processed"] == "0", values
        cal.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)


def _wait_output(proc, text: str, timeout: float) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and proc.alive():
        if text in proc.output():
            return True
        time.sleep(0.1)
    return text in proc.output()


def test_diagnostics_period_set_at_run_time_takes_effect(ros_env, tmp_path):
    from diagnostic_msgs.msg import DiagnosticArray
    det = start_node("detector", ros_env, tmp_path)
    probe = RosProbe(ros_env)
    try:
        diags = probe.collect(DiagnosticArray, "/diagnostics")
        assert probe.wait_for(lambda: len(diags) >= 3, 60, (det,)), det.output()
        before = np.diff([t for t, _ in diags])  # a late delivery can bunch two together
        results = set_parameters(probe, "/detector", {"diagnostics_period_s": 0.2})
        assert results[0].successful, results[0].reason
        n = len(diags)
        assert probe.wait_for(lambda: len(diags) >= n + 8, 10, (det,)), det.output()
        after = np.diff([t for t, _ in diags[n + 2:]])
    finally:
        probe.close()
        rc = det.stop()
    assert rc == 0, det.output()
    assert before.max() > 0.7, before
    assert np.median(after) < 0.4, after


@pytest.mark.parametrize("signals", [("SIGINT", "SIGINT", "SIGINT"), ("SIGTERM", "SIGINT")])
def test_shutdown_after_parameter_changes_is_clean(ros_env, tmp_path, hog_db, signals):
    """Ctrl-C under ros2 launch: the terminal's SIGINT and launch's arrive together, more may
    follow while the node cleans up. After run-time parameter changes (use_sim_time too: no
    /clock, so no timer ever fires again) the node still exits 0 at once, without a traceback
    or a rosout error from a dead context."""
    cal = start_node("calibrator", ros_env, tmp_path, "-p", f"database:={hog_db}")
    probe = RosProbe(ros_env)
    try:
        assert _wait_output(cal, "calibrator ready in", 90), cal.output()
        for values in ({"confidence_threshold": 0.6}, {"top_k": 8}, {"use_sim_time": True},
                       {"diagnostics_period_s": 0.5}):
            result = set_parameters(probe, "/calibrator", values)[0]
            assert result.successful, (values, result.reason)
    finally:
        probe.close()
    t0 = time.monotonic()
    for name in signals:
        if cal.alive():
            cal.p.send_signal(getattr(signal, name))
        time.sleep(0.05)
    rc = cal.stop(timeout=20)
    out = cal.output()
    assert rc == 0, out
    assert time.monotonic() - t0 < 15, out
    assert "Traceback" not in out and "KeyboardInterrupt" not in out, out
    assert "context is invalid" not in out, out
    assert "shutting down: received 0" in out, out


@pytest.mark.parametrize("arg, params, words", [
    ("confidence_threshold:=5.0", True, "out of range"),
    ("top_k:=abc", False, "expected an integer"),
    ("top_k:=abc", True, "'abc' is not an integer"),  # rcl drops it beside the file's top_k
    ("diagnostics_period_s:=2", False, "decimal point")])
def test_bad_start_up_parameter_is_one_line(ros_env, tmp_path, arg, params, words):
    p = start_node("calibrator", ros_env, tmp_path, "-p", arg, params=params)
    rc = p.wait(180)  # imports torch first: ~3 s, far longer on a loaded machine
    lines = p.output().strip().splitlines()
    assert rc == 1, lines
    assert len(lines) == 1 and "cannot start: parameter " in lines[0] and words in lines[0], lines


# --------------------------------------------------------------------------- start-up failures


def test_calibrator_without_database_exits_nonzero(ros_env, tmp_path):
    missing = tmp_path / "no_such_db.npz"
    bad = tmp_path / "garbage.npz"
    bad.write_bytes(b"not a database at all")
    for db, words in ((missing, "no such database"), (bad, "garbage.npz")):
        p = start_node("calibrator", ros_env, tmp_path, "-p", f"database:={db}")
        rc = p.wait(60)
        out = p.output()
        assert rc == 1, out
        assert "cannot start" in out and words in out, out


def test_bringup_runs_both_and_stops_cleanly(ros_env, tmp_path, hog_db):
    good = Proc(console("sportscal-bringup") + ["--namespace", "cam", "--ros-args", "-p",
                                                f"database:={hog_db}"],
                ros_env, tmp_path / "bringup.log")
    probe = RosProbe(ros_env)
    try:
        assert probe.wait_for(lambda: probe.node.count_subscribers("/cam/edges") >= 1
                              and probe.node.count_subscribers("/cam/image/compressed") >= 1,
                              60, (good,)), good.output()
    finally:
        probe.close()
        rc = good.stop(signal.SIGTERM, timeout=20)
    assert rc == 0, good.output()
    bad = Proc(console("sportscal-bringup") + ["--ros-args", "-p",
                                               f"database:={tmp_path / 'missing.npz'}"],
               ros_env, tmp_path / "bringup_bad.log")
    rc = bad.wait(60)
    assert rc != 0 and "calibrator exited with status 1" in bad.output(), bad.output()


def test_queue_wait_is_measured_from_the_middleware_receipt():
    from sportscal_ros.calibrator_node import queue_wait_ms
    now = time.time_ns()
    assert 50.0 <= queue_wait_ms({"received_timestamp": now - 50_000_000}) < 5000.0
    assert queue_wait_ms({"received_timestamp": 0}) == 0.0  # none given
    assert queue_wait_ms({}) == 0.0
    assert queue_wait_ms({"received_timestamp": now + 10**9}) == 0.0  # clock skew: no wait
