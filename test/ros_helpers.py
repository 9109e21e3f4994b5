"""Helpers for the tests that run sportscal's ROS nodes and bag tools as real processes.

Not a test module (no ``test_`` prefix). Each test passes the ``ros_env`` fixture's
environment (its own ROS_DOMAIN_ID) to the processes it starts, and :class:`RosProbe` joins
the same domain from the test process.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
BIN = Path(sys.executable).parent
PARAMS = REPO / "config" / "sportscal.yaml"


def console(name: str) -> list[str]:
    """A console script of the venv, else the module behind it."""
    path = BIN / name
    if path.is_file():
        return [str(path)]
    module = {"detector": "sportscal_ros.detector_node",
              "calibrator": "sportscal_ros.calibrator_node",
              "sportscal-bag": "sportscal_ros.cli",
              "sportscal-bringup": "sportscal_ros.bringup",
              "sportscal-main-job": "sportscal_ros.main_job"}[name]
    return [sys.executable, "-m", module]


def build_hog_db(tmp_path_factory) -> Path:
    """The small HOG database shared by the node tests (3000 poses, ~5-10 s, built once)."""
    path = tmp_path_factory.getbasetemp() / "hog_worldcup_3000.npz"
    lock = path.with_suffix(".lock")
    import fcntl
    with open(lock, "w") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        if not path.is_file():
            from sportscal_core.database import build_database
            from sportscal_core.features import load_feature
            build_database(load_feature("hog"), "worldcup", n=3000, seed=1,
                           progress=False).save(path)
    return path


class Proc:
    """A started process with its output collected in a file."""

    def __init__(self, cmd: list[str], env: dict, log: Path):
        self.cmd, self.log = cmd, log
        self._fh = open(log, "w")
        self.p = subprocess.Popen(cmd, env=env, stdout=self._fh, stderr=subprocess.STDOUT)

    def alive(self) -> bool:
        return self.p.poll() is None

    def output(self) -> str:
        if not self._fh.closed:
            self._fh.flush()
        return self.log.read_text(errors="replace")

    def stop(self, sig=signal.SIGINT, timeout: float = 15.0) -> int:
        if self.p.poll() is None:
            self.p.send_signal(sig)
        try:
            rc = self.p.wait(timeout)
        except subprocess.TimeoutExpired:
            self.p.kill()
            rc = self.p.wait()
            rc = f"killed after {timeout} s"
        self._fh.close()
        return rc

    def wait(self, timeout: float) -> int:
        rc = self.p.wait(timeout)
        self._fh.close()
        return rc


def start_node(name: str, env: dict, tmp_path: Path, *ros_args: str,
               params: bool = True) -> Proc:
    args = ["--ros-args"] + (["--params-file", str(PARAMS)] if params else []) + list(ros_args)
    return Proc(console(name) + args, env, tmp_path / f"{name}-{time.monotonic_ns()}.log")


class RosProbe:
    """An rclpy node in the test process, in ``env``'s ROS domain, spun in a thread."""

    def __init__(self, env: dict, name: str = "sportscal_test_probe"):
        from sportscal_ros.dds_profile import ensure_fastdds_profile
        ensure_fastdds_profile(os.environ)
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        self.context = Context()
        rclpy.init(context=self.context, domain_id=int(env["ROS_DOMAIN_ID"]))
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self):
        try:
            self.executor.spin()
        except Exception:  # noqa: BLE001 - context shut down
            pass

    def collect(self, msg_type, topic: str, qos=None, raw: bool = False) -> list:
        """Subscribe; returns the list messages are appended to (as (monotonic, msg))."""
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
        got: list = []
        qos = qos or QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                                reliability=ReliabilityPolicy.RELIABLE)
        self.node.create_subscription(msg_type, topic,
                                      lambda m: got.append((time.monotonic(), m)), qos, raw=raw)
        return got

    def publisher(self, msg_type, topic: str, qos=None):
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
        qos = qos or QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                                reliability=ReliabilityPolicy.RELIABLE)
        return self.node.create_publisher(msg_type, topic, qos)

    def wait_for(self, predicate, timeout: float, procs=()) -> bool:
        """Poll ``predicate`` until true (False on timeout or when a process died)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if predicate():
                return True
            if any(not p.alive() for p in procs):
                return bool(predicate())
            time.sleep(0.05)
        return bool(predicate())

    def close(self):
        """Stop spinning, then destroy the node and shut the context down. The spin thread is
        joined first: left spinning on a shut-down context it once held the GIL in a tight
        loop and starved the test's own ``Popen.wait`` for minutes."""
        import rclpy
        self.executor.shutdown(timeout_sec=1.0)
        self._thread.join(timeout=10.0)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def values_of(diag_array_msg) -> dict:
    """{status name: {key: value}} of a DiagnosticArray."""
    return {s.name: {kv.key: kv.value for kv in s.values} for s in diag_array_msg.status}


def set_parameters(probe: RosProbe, node: str, values: dict, timeout: float = 20.0) -> list:
    """Set parameters of a running node over its ``set_parameters`` service, as
    ``ros2 param set`` does; returns the SetParametersResult of each (in order)."""
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter
    client = probe.node.create_client(SetParameters, f"{node}/set_parameters")
    try:
        assert client.wait_for_service(timeout_sec=timeout), f"no {node}/set_parameters"
        request = SetParameters.Request(parameters=[Parameter(k, value=v).to_parameter_msg()
                                                    for k, v in values.items()])
        future = client.call_async(request)
        assert probe.wait_for(future.done, timeout), f"{node}/set_parameters did not answer"
        return list(future.result().results)
    finally:
        probe.node.destroy_client(client)
