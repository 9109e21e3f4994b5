"""The main job's processes: its ROS environment, the two nodes (with their resident memory
sampled once a second), the bag player and the match recorder."""
from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import threading
import time
from collections import defaultdict
from pathlib import Path

from sportscal_ros.bringup import child_preexec, node_command
from sportscal_ros.review.input_bag import ImageTopic

from .job_setup import JobSetup, log

NAMESPACE = "/camera"


def ros_environment(out: Path) -> None:
    """Isolate this job's ROS traffic (own domain unless set, localhost discovery)."""
    if "ROS_DOMAIN_ID" not in os.environ:
        os.environ["ROS_DOMAIN_ID"] = str(random.SystemRandom().randint(1, 101))
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    if not os.environ.get("ROS_LOG_DIR") and not os.environ.get("HOME"):
        os.environ["ROS_LOG_DIR"] = str(out / "ros_log")
    os.environ.pop("_ROS_WHEELS_BOOTSTRAP_COMPLETE", None)
    from sportscal_ros.dds_profile import ensure_fastdds_profile
    ensure_fastdds_profile()


def bag_tool() -> list[str]:
    """The ``sportscal-bag`` command of this environment."""
    beside = Path(sys.executable).parent / "sportscal-bag"
    return [str(beside)] if beside.is_file() else [sys.executable, "-m", "sportscal_ros.cli"]


def input_args(topic: ImageTopic) -> list[str]:
    """Node arguments that make the nodes read ``topic`` (compressed or raw)."""
    own = f"{NAMESPACE}/image/compressed" if topic.compressed else f"{NAMESPACE}/image"
    args = ["-p", f"compressed:={'true' if topic.compressed else 'false'}"]
    if topic.name != own:
        args += ["-r", f"{'image/compressed' if topic.compressed else 'image'}:={topic.name}"]
    return args


def rss_mb(pid: int) -> float | None:
    """Resident memory of a process (MB), None when it is gone."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    except (OSError, ValueError, IndexError):
        return None
    return None


class Nodes:
    """The detector and calibrator processes (logs into ``out``), and their RSS samples
    (node -> [(s since start, MB)])."""

    def __init__(self, setup: JobSetup, topic: ImageTopic, out: Path):
        common = ["--ros-args", "--params-file", str(setup.params_file), "-r",
                  f"__ns:={NAMESPACE}", *input_args(topic)]
        self.procs: dict[str, subprocess.Popen] = {}
        self.logs: dict[str, Path] = {}
        self.rss: dict[str, list] = defaultdict(list)
        for name, extra in (("detector", ["-p", f"detector:={setup.detector}"]),
                            ("calibrator", setup.calibrator_args())):
            cmd = node_command(name) + common + extra
            self.logs[name] = out / f"{name}.log"
            with open(self.logs[name], "w") as fh:
                log(f"starting {name}: {' '.join(cmd)}")
                self.procs[name] = subprocess.Popen(cmd, stdout=fh, stderr=subprocess.STDOUT,
                                                    preexec_fn=child_preexec)
        self._stop = threading.Event()
        self.t0 = time.monotonic()
        self._sampler = threading.Thread(target=self._sample, daemon=True)
        self._sampler.start()

    def _sample(self) -> None:
        while not self._stop.is_set():
            for name, p in self.procs.items():
                mb = rss_mb(p.pid)
                if mb is not None:
                    self.rss[name].append((time.monotonic() - self.t0, mb))
            self._stop.wait(1.0)

    def dead(self) -> dict[str, int]:
        return {n: p.returncode for n, p in self.procs.items() if p.poll() is not None}

    def tail(self, name: str, lines: int = 15) -> str:
        try:
            return "\n".join(self.logs[name].read_text().splitlines()[-lines:])
        except OSError:
            return ""

    def stop(self) -> dict[str, int]:
        """SIGINT both, wait (15 s, then kill); their exit codes."""
        self._stop.set()
        return {name: stop_process(p) for name, p in self.procs.items()}

    def write_rss(self, path: Path) -> None:
        """Every RSS sample as CSV: node, t_s (since start), rss_mb."""
        path.write_text("node,t_s,rss_mb\n" + "".join(
            f"{n},{t:.1f},{v:.1f}\n" for n, samples in self.rss.items() for t, v in samples))

    def memory(self, warm_after_s: float) -> dict:
        """Per node: RSS at start, end, max, after ``warm_after_s`` (the first pass) and the
        growth since then (MB)."""
        out = {}
        for name, samples in self.rss.items():
            if not samples:
                continue
            base = next((v for t, v in samples if t >= warm_after_s), samples[-1][1])
            out[name] = {"start": samples[0][1], "end": samples[-1][1],
                         "max": max(v for _, v in samples), "after_first_pass": base,
                         "growth_after_first_pass": samples[-1][1] - base,
                         "samples": len(samples)}
        return out


def stop_process(p: subprocess.Popen, timeout_s: float = 15.0) -> int:
    """SIGINT a child, wait for it (kill after ``timeout_s``); its exit code."""
    if p.poll() is None:
        p.send_signal(signal.SIGINT)
    try:
        return p.wait(timeout_s)
    except subprocess.TimeoutExpired:
        p.kill()
        return p.wait()


def start_recorder(bag: Path, topic: ImageTopic, log_path: Path) -> subprocess.Popen:
    """``sportscal-bag record-match`` of the camera input and the nodes' outputs into ``bag``."""
    cmd = bag_tool() + ["record-match", "-o", str(bag), "--namespace", NAMESPACE,
                        "--image-topic", f"{topic.name}:{topic.msgtype}"]
    log(f"recording: {' '.join(cmd)}")
    with open(log_path, "w") as fh:
        return subprocess.Popen(cmd, stdout=fh, stderr=subprocess.STDOUT,
                                preexec_fn=child_preexec)


def play(bag: Path, topic: ImageTopic, rate: float, loops: int, subscribers: int,
         timeout_s: float) -> int:
    """Play the camera topic of ``bag`` once ``subscribers`` readers have matched; its exit
    code (1 when it ran past ``timeout_s``)."""
    cmd = bag_tool() + ["play", str(bag), "--topics", topic.name, "--wait-subscribers", "10",
                        "--min-subscribers", str(subscribers), "--rate", str(rate)]
    if loops > 1:
        cmd += ["--loops", str(loops)]
    log(f"playing: {' '.join(cmd)}")
    try:
        return subprocess.run(cmd, timeout=timeout_s).returncode
    except subprocess.TimeoutExpired:
        log(f"error: play ran past {timeout_s:.0f} s")
        return 1
