"""sportscal_core results -> ROS messages (and back, for the consumers and tests).

Conventions (msg_docs/frames.md, msg_docs/calibrator.md):

* ``camera_pose`` (geometry_msgs/PoseStamped, frame ``field``): the pose of the camera's
  REP-103 optical frame (z forward, x right, y down) in the field frame: orientation is the
  quaternion of ``R^T`` (``R``: world-to-camera rotation of the PTZ model), position the camera
  centre ``C`` in metres.
* ``camera_pose_covariance`` (geometry_msgs/PoseWithCovarianceStamped, frame ``field``): the
  same pose with its 6 x 6 covariance, row-major over x, y, z (m) and rotations about the
  field's X, Y, Z axes (rad), from the estimate's covariance of pan, tilt, roll and centre
  (position block 0 while the centre is held fixed).
* ``camera_info`` (sensor_msgs/CameraInfo, frame_id of the image): ``K = [[f,0,w/2],[0,f,h/2],
  [0,0,1]]`` of the frame as received, ``P = [K | 0]``, ``R = I``, ``plumb_bob`` with zero
  distortion, ``width``/``height`` of the input.
* ``ptz`` (sensor_msgs/JointState, frame_id of the image): names ``pan``, ``tilt``; positions in
  rad (pan positive turns right, tilt negative looks down); velocity/effort empty.
* ``homography`` (std_msgs/Float64MultiArray): ``H_field_to_image`` row-major, layout
  ``dim = [rows (size 3, stride 9), cols (size 3, stride 3)]``, ``data_offset = 0``, scaled so
  that ``H[2][2] = 1`` when the field origin is in front of the camera (else to unit norm),
  always keeping ``w > 0`` for field points in front of the camera.
* ``calibration_status`` and ``/diagnostics``: diagnostic_msgs (see :func:`make_status`).

Nothing here imports sportscal_core heavy modules except :mod:`sportscal_core.camera`.
"""
from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
from sensor_msgs.msg import CameraInfo, JointState
from std_msgs.msg import Float64MultiArray, Header, MultiArrayDimension

from sportscal_core.camera import PTZCamera, ptz_angles, ptz_rotation

__all__ = [
    "FIELD_FRAME",
    "quaternion_from_matrix",
    "matrix_from_quaternion",
    "pose_msg",
    "pose_covariance_msg",
    "orientation_jacobian",
    "camera_info_msg",
    "joint_state_msg",
    "homography_msg",
    "homography_from_msg",
    "camera_from_msgs",
    "homography_from_pose",
    "make_status",
    "status_values",
    "diagnostic_array",
    "stamp_ns",
    "copy_header",
]

FIELD_FRAME = "field"
OK, WARN, ERROR, STALE = (DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR,
                          DiagnosticStatus.STALE)


# --------------------------------------------------------------------------- rotations


def quaternion_from_matrix(m: np.ndarray) -> tuple[float, float, float, float]:
    """(x, y, z, w) unit quaternion of a rotation matrix (3, 3), w >= 0 (Shepperd's method)."""
    m = np.asarray(m, dtype=np.float64)
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0:
        s = 2.0 * np.sqrt(tr + 1.0)
        w, x = 0.25 * s, (m[2, 1] - m[1, 2]) / s
        y, z = (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        w, x = (m[2, 1] - m[1, 2]) / s, 0.25 * s
        y, z = (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        w, x = (m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s
        y, z = 0.25 * s, (m[1, 2] + m[2, 1]) / s
    else:
        s = 2.0 * np.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        w, x = (m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s
        y, z = (m[1, 2] + m[2, 1]) / s, 0.25 * s
    q = np.array([x, y, z, w])
    q /= np.linalg.norm(q)
    if q[3] < 0:
        q = -q
    return float(q[0]), float(q[1]), float(q[2]), float(q[3])


def matrix_from_quaternion(x: float, y: float, z: float, w: float) -> np.ndarray:
    """Rotation matrix (3, 3) of a quaternion (normalised first)."""
    q = np.array([x, y, z, w], dtype=np.float64)
    n = np.linalg.norm(q)
    if not n > 0:
        raise ValueError("zero quaternion")
    x, y, z, w = q / n
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


# --------------------------------------------------------------------------- headers


def copy_header(header: Header, frame_id: str | None = None) -> Header:
    """A new Header with ``header``'s stamp and its frame_id (or ``frame_id``)."""
    out = Header()
    out.stamp.sec = header.stamp.sec
    out.stamp.nanosec = header.stamp.nanosec
    out.frame_id = header.frame_id if frame_id is None else frame_id
    return out


def stamp_ns(header_or_stamp) -> int:
    """Nanoseconds of a Header's stamp (or of a builtin_interfaces/Time)."""
    stamp = getattr(header_or_stamp, "stamp", header_or_stamp)
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


# --------------------------------------------------------------------------- camera outputs


def pose_msg(camera: PTZCamera, header: Header) -> PoseStamped:
    """Pose of the camera optical frame in ``field``: rotation R^T, position C; ``header``'s
    stamp."""
    msg = PoseStamped()
    msg.header = copy_header(header, FIELD_FRAME)
    c = np.asarray(camera.center, dtype=np.float64)
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (float(v) for v in c)
    qx, qy, qz, qw = quaternion_from_matrix(camera.R.T)
    o = msg.pose.orientation
    o.x, o.y, o.z, o.w = qx, qy, qz, qw
    return msg


def orientation_jacobian(camera: PTZCamera, step: float = 1e-6) -> np.ndarray:
    """(3, 3) small rotations about the field's X, Y, Z axes (rad) of the optical frame per
    rad of pan, tilt and roll (columns): R'^T = exp([J d]x) R^T (central differences)."""
    angles = np.array([camera.pan, camera.tilt, camera.roll])
    d = step * np.concatenate([np.eye(3), -np.eye(3)])
    p = angles + d
    r = np.swapaxes(ptz_rotation(p[:, 0], p[:, 1], p[:, 2], camera.base_tilt), -1, -2)
    e = r[:3] @ np.swapaxes(r[3:], -1, -2)  # optical-in-field at +step times the inverse at -
    w = 0.5 * np.stack([e[:, 2, 1] - e[:, 1, 2], e[:, 0, 2] - e[:, 2, 0],
                        e[:, 1, 0] - e[:, 0, 1]], axis=1)
    return (w / (2.0 * step)).T


def pose_covariance_msg(camera: PTZCamera, covariance: np.ndarray,
                        header: Header) -> PoseWithCovarianceStamped:
    """:func:`pose_msg` with its covariance: 6 x 6 row-major over x, y, z (m) and rotations
    about the field's X, Y, Z axes (rad), from an estimate's (7, 7) covariance of pan, tilt,
    roll (rad), ln f and centre (m) (``CameraEstimate.covariance``)."""
    if covariance is None or np.shape(covariance) != (7, 7):
        raise ValueError("a pose covariance needs the estimate's (7, 7) covariance")
    j = np.zeros((6, 7))
    j[:3, 4:] = np.eye(3)
    j[3:, :3] = orientation_jacobian(camera)
    cov = j @ np.asarray(covariance, dtype=np.float64) @ j.T
    pose = pose_msg(camera, header)
    msg = PoseWithCovarianceStamped()
    msg.header = pose.header
    msg.pose.pose = pose.pose
    msg.pose.covariance = [float(v) for v in cov.reshape(36)]
    return msg


def camera_info_msg(focal_length: float, width: int, height: int, header: Header) -> CameraInfo:
    """Pinhole CameraInfo of the frame as received, principal point at the image centre.

    CameraInfo (like OpenCV) counts pixel centres at integers, so the centre of a w x h image
    is ((w - 1) / 2, (h - 1) / 2); sportscal's continuous coordinates put it at (w/2, h/2).
    """
    f, cx, cy = float(focal_length), (width - 1) / 2.0, (height - 1) / 2.0
    msg = CameraInfo()
    msg.header = copy_header(header)
    msg.width, msg.height = int(width), int(height)
    msg.distortion_model = "plumb_bob"
    msg.d = [0.0] * 5
    msg.k = [f, 0.0, cx, 0.0, f, cy, 0.0, 0.0, 1.0]
    msg.r = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
    msg.p = [f, 0.0, cx, 0.0, 0.0, f, cy, 0.0, 0.0, 0.0, 1.0, 0.0]
    return msg


def joint_state_msg(pan: float, tilt: float, header: Header) -> JointState:
    """JointState ``pan``, ``tilt`` (rad) with ``header``'s stamp and frame_id."""
    msg = JointState()
    msg.header = copy_header(header)
    msg.name = ["pan", "tilt"]
    msg.position = [float(pan), float(tilt)]
    return msg


def normalise_homography(h: np.ndarray) -> np.ndarray:
    """Scale H so that H[2,2] = 1 if it is clearly positive, else to unit Frobenius norm
    (never flipping its sign, so w > 0 stays 'in front of the camera')."""
    h = np.asarray(h, dtype=np.float64)
    norm = float(np.linalg.norm(h))
    if not np.all(np.isfinite(h)) or norm == 0:
        raise ValueError("homography must be finite and non-zero")
    if h[2, 2] > 1e-9 * norm:
        return h / h[2, 2]
    return h / norm


def homography_msg(h: np.ndarray) -> Float64MultiArray:
    """H_field_to_image as a row-major 3x3 Float64MultiArray (see the module docstring)."""
    h = normalise_homography(h)
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label="rows", size=3, stride=9),
                      MultiArrayDimension(label="cols", size=3, stride=3)]
    msg.layout.data_offset = 0
    msg.data = [float(v) for v in h.reshape(9)]
    return msg


def homography_from_msg(msg: Float64MultiArray) -> np.ndarray:
    """Inverse of :func:`homography_msg` (honours ``data_offset``)."""
    off = int(msg.layout.data_offset)
    data = np.asarray(msg.data, dtype=np.float64)
    if data.size < off + 9:
        raise ValueError(f"homography message holds {data.size} values, 9 needed")
    return data[off:off + 9].reshape(3, 3).copy()


def camera_from_msgs(pose: PoseStamped, info: CameraInfo) -> PTZCamera:
    """The PTZCamera a ``camera_pose`` + ``camera_info`` pair describes (for consumers)."""
    o = pose.pose.orientation
    r_world_to_cam = matrix_from_quaternion(o.x, o.y, o.z, o.w).T
    pan, tilt, roll = ptz_angles(r_world_to_cam)
    p = pose.pose.position
    return PTZCamera(float(info.k[0]), float(pan), float(tilt), np.array([p.x, p.y, p.z]),
                     (int(info.width), int(info.height)), float(roll))


def homography_from_pose(pose: PoseStamped, info: CameraInfo) -> np.ndarray:
    """H_field_to_image = K R [e1 e2 -C] from a ``camera_pose`` and its ``camera_info``."""
    o = pose.pose.orientation
    r = matrix_from_quaternion(o.x, o.y, o.z, o.w).T
    p = pose.pose.position
    k = np.asarray(info.k, dtype=np.float64).reshape(3, 3).copy()
    k[:2, 2] += 0.5 * k[2, 2]  # CameraInfo pixel centres at integers -> continuous coordinates
    a = np.array([[1.0, 0.0, -p.x], [0.0, 1.0, -p.y], [0.0, 0.0, -p.z]])
    return k @ r @ a


# --------------------------------------------------------------------------- diagnostics


def _format(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


def make_status(name: str, hardware_id: str, level: int, message: str,
                values: Mapping[str, object]) -> DiagnosticStatus:
    """A DiagnosticStatus with ``values`` as KeyValue strings (floats to 6 significant
    digits, bools as true/false)."""
    status = DiagnosticStatus()
    if isinstance(level, (bytes, bytearray)):
        level = level[0]
    status.level = bytes([int(level)])  # diagnostic_msgs' byte field: bytes of length 1
    status.name = name
    status.hardware_id = hardware_id
    status.message = message
    status.values = [KeyValue(key=str(k), value=_format(v)) for k, v in values.items()]
    return status


def status_values(status: DiagnosticStatus) -> dict[str, str]:
    """The KeyValues of a DiagnosticStatus as a dict."""
    return {kv.key: kv.value for kv in status.values}


def diagnostic_array(statuses, header: Header | None = None, stamp=None) -> DiagnosticArray:
    """DiagnosticArray of ``statuses`` with ``header`` (or a header stamped ``stamp``)."""
    msg = DiagnosticArray()
    if header is not None:
        msg.header = copy_header(header)
    elif stamp is not None:
        msg.header.stamp = stamp
    msg.status = list(statuses)
    return msg
