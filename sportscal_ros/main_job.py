"""``sportscal-main-job``: the bundled soccer bag through the ROS nodes, end to end.

1. the database: ``--database`` / ``$SPORTSCAL_DATABASE``, else the calibrator's default
   (``sport``/``feature``/``prior`` of the parameter file, an empty feature meaning the
   sport's default; built once into the cache on first use, which takes minutes; ``deep``
   falls back to ``hog`` when the bundled siamese weights are missing, with a warning). The
   calibrator's fallback database (``fallback_feature``, soccer: ``hog-pca``) is built here
   too when the default database is used;
2. ``detector`` and ``calibrator`` (the venv's console scripts) as two processes in namespace
   ``/camera`` with ``config/sportscal.yaml`` and ``compressed:=true``;
3. ``sportscal-bag play`` of ``bags/soccer_synthetic`` (``/camera/image/compressed``);
4. an rclpy collector (this process) receives ``camera_pose``, ``camera_info``,
   ``calibration_status`` and the images, then the nodes are stopped with SIGINT.

Writes ``results/main_job/``: ``frames.csv`` (one row per frame of the bag), ``summary.json``,
``overlay_strip.jpg`` (a few frames with the estimated template in red, the true one in green)
and the nodes' logs; prints a summary: frames, calibrated share, mean IoU_part against the
bag's ground truth, latency p50/p95 (image arrival -> pose arrival at the collector) and rates.

``--bench`` prints the same figures without the per-frame outputs; ``--loop N`` plays the bag
N times and samples the resident memory of both nodes (memory-growth check).
"""
from __future__ import annotations

import argparse
import csv
import json
import os
import random
import signal
import subprocess
import sys
import threading
import time
from collections import defaultdict
from pathlib import Path

import numpy as np
import yaml

from sportscal_ros.bringup import child_preexec

REPO = Path(__file__).resolve().parents[1]
DEFAULT_BAG = REPO / "bags" / "soccer_synthetic"
IMAGE_TOPIC = "/camera/image/compressed"
GT_POSE, GT_INFO = "/ground_truth/camera_pose", "/ground_truth/camera_info"
NAMESPACE = "/camera"


def log(text: str) -> None:
    print(f"main_job: {text}", flush=True)


# --------------------------------------------------------------------------- set-up


def _script(name: str) -> list[str]:
    from sportscal_ros.bringup import node_command
    if name in ("detector", "calibrator"):
        return node_command(name)
    beside = Path(sys.executable).parent / name
    if beside.is_file():
        return [str(beside)]
    return [sys.executable, "-m", "sportscal_ros.cli"]


def calibrator_params(params_file: Path) -> dict:
    """The calibrator's values in a sportscal parameter YAML (wildcard and node sections)."""
    data = yaml.safe_load(params_file.read_text()) or {}
    out: dict = {}
    for key in ("/**", "/**/calibrator", "calibrator", "/camera/calibrator"):
        section = data.get(key) or {}
        out.update(section.get("ros__parameters") or {})
    return out


def resolve_database(args, params: dict) -> tuple[str, str | None]:
    """(database path, feature override or None): given, or the default one (built once)."""
    given = args.database or os.environ.get("SPORTSCAL_DATABASE")
    if given:
        if not Path(given).is_file():
            raise SystemExit(f"main_job: error: no such database: {given}")
        return str(Path(given).resolve()), None
    from sportscal_core.features import default_feature, load_feature
    sport = params.get("sport", "soccer")
    prior = params.get("prior") or None
    feature = args.feature or params.get("feature") or default_feature(sport)
    override = args.feature
    try:
        load_feature(feature, sport)
    except (ValueError, OSError) as exc:
        if feature != "deep":
            raise SystemExit(f"main_job: error: feature {feature!r}: {exc}") from exc
        log(f"warning: feature 'deep' is not available ({exc}); using the HOG feature")
        feature = override = "hog"
    return default_database(sport, feature, prior, "database"), override


def default_database(sport: str, feature: str, prior: str | None, what: str) -> str:
    """Path of the cached default database of ``feature``, built here first if missing (so
    that the node does not spend minutes building it while the bag plays)."""
    from sportscal_core.database import default_database_path, load_or_build_default
    path = default_database_path(sport, feature, prior=prior)
    if path.is_file():
        log(f"default {what}: {path}")
    else:
        hint = " (set SPORTSCAL_DATABASE to use another)" if what == "database" else ""
        log(f"building the default {sport} {what} ({feature}) once into {path}; this takes "
            f"minutes{hint}")
    t0 = time.perf_counter()
    db = load_or_build_default(sport, feature, prior=prior, progress=sys.stderr.isatty())
    log(f"{what} ready: {len(db)} poses, {feature} ({time.perf_counter() - t0:.1f} s)")
    del db
    return str(path)


def resolve_fallback(args, params: dict, database_given: bool) -> str | None:
    """The fallback database path the calibrator gets (its default, built once here), or
    None for no fallback (none for the sport, or a database given: used alone)."""
    from sportscal_core.calibrator_setup import CalibratorSetup
    sport, prior = params.get("sport", "soccer"), params.get("prior") or None
    setup = CalibratorSetup(sport, prior, None, args.feature or params.get("feature") or None,
                            fallback=params.get("fallback_feature") or "default")
    name = setup.fallback_feature()
    if name is None or database_given:
        return None
    return default_database(sport, name, prior, "fallback database")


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


# --------------------------------------------------------------------------- collector


class Collector:
    """rclpy node receiving the calibrator's outputs and the images (arrival times)."""

    def __init__(self):
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import PoseStamped
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import CameraInfo, CompressedImage

        from sportscal_ros.conversions import stamp_ns
        self._stamp = stamp_ns
        rclpy.init()
        self.node = Node("sportscal_main_job")
        reliable = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                              reliability=ReliabilityPolicy.RELIABLE)
        best_effort = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                                 reliability=ReliabilityPolicy.BEST_EFFORT)
        self.image_arrival: dict[int, float] = {}
        self.poses: list = []       # (arrival, stamp, msg)
        self.infos: dict[int, object] = {}
        self.status: list = []      # (arrival, stamp, values)
        self.diagnostics: dict[str, dict] = {}
        n = self.node
        n.create_subscription(CompressedImage, NAMESPACE + "/image/compressed",
                              self._on_image, best_effort)
        n.create_subscription(PoseStamped, NAMESPACE + "/camera_pose",
                              lambda m: self.poses.append((time.monotonic(), stamp_ns(m.header),
                                                           m)), reliable)
        n.create_subscription(CameraInfo, NAMESPACE + "/camera_info",
                              lambda m: self.infos.__setitem__(stamp_ns(m.header), m), reliable)
        n.create_subscription(DiagnosticArray, NAMESPACE + "/calibration_status",
                              self._on_status, reliable)
        n.create_subscription(DiagnosticArray, "/diagnostics", self._on_diagnostics, reliable)
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(n)
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        from rclpy.executors import ExternalShutdownException
        try:
            self.executor.spin()
        except (ExternalShutdownException, KeyboardInterrupt):
            pass
        except Exception:  # noqa: BLE001 - the context went away at shutdown
            pass

    def _on_image(self, msg) -> None:
        self.image_arrival[self._stamp(msg.header)] = time.monotonic()

    def _on_status(self, msg) -> None:
        from sportscal_ros.conversions import status_values
        for s in msg.status:
            self.status.append((time.monotonic(), self._stamp(msg.header), status_values(s)))

    def _on_diagnostics(self, msg) -> None:
        from sportscal_ros.conversions import status_values
        for s in msg.status:
            self.diagnostics[s.name] = {"message": s.message, **status_values(s)}

    def subscribers(self, topic: str) -> int:
        return self.node.count_subscribers(topic)

    def close(self) -> None:
        import rclpy
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        rclpy.try_shutdown()


# --------------------------------------------------------------------------- processes


class Nodes:
    """The detector and calibrator processes (logs into ``out``), and their RSS samples."""

    def __init__(self, params_file: Path, database: str, feature: str | None,
                 fallback: str | None, out: Path):
        common = ["--ros-args", "--params-file", str(params_file), "-p", "compressed:=true",
                  "-r", f"__ns:={NAMESPACE}"]
        extra = ["-p", f"database:={database}"] + (["-p", f"feature:={feature}"] if feature
                                                    else [])
        if fallback:
            extra += ["-p", f"fallback_database:={fallback}"]
        self.procs: dict[str, subprocess.Popen] = {}
        self.logs: dict[str, Path] = {}
        self.rss: dict[str, list] = defaultdict(list)
        for name, args in (("detector", common), ("calibrator", common + extra)):
            cmd = _script(name) + args
            self.logs[name] = out / f"{name}.log"
            fh = open(self.logs[name], "w")
            log(f"starting {name}: {' '.join(cmd)}")
            self.procs[name] = subprocess.Popen(cmd, stdout=fh, stderr=subprocess.STDOUT,
                                                preexec_fn=child_preexec)
            fh.close()
        self._stop = threading.Event()
        self.t0 = time.monotonic()
        self._sampler = threading.Thread(target=self._sample, daemon=True)
        self._sampler.start()

    def _sample(self) -> None:
        t0 = self.t0 = time.monotonic()
        while not self._stop.is_set():
            for name, p in self.procs.items():
                kb = _rss_kb(p.pid)
                if kb is not None:
                    self.rss[name].append((time.monotonic() - t0, kb / 1024.0))
            self._stop.wait(1.0)

    def dead(self) -> dict[str, int]:
        return {n: p.returncode for n, p in self.procs.items() if p.poll() is not None}

    def tail(self, name: str, lines: int = 15) -> str:
        try:
            return "\n".join(self.logs[name].read_text().splitlines()[-lines:])
        except OSError:
            return ""

    def stop(self) -> dict[str, int]:
        self._stop.set()
        for p in self.procs.values():
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        codes = {}
        for name, p in self.procs.items():
            try:
                codes[name] = p.wait(15)
            except subprocess.TimeoutExpired:
                p.kill()
                codes[name] = p.wait()
        return codes


def _rss_kb(pid: int) -> int | None:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    except (OSError, ValueError, IndexError):
        return None
    return None


# --------------------------------------------------------------------------- evaluation


def load_ground_truth(bag: Path):
    """Per image stamp: (frame index, ground-truth H, camera, image size) and JPEG bytes."""
    from geometry_msgs.msg import PoseStamped
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import CameraInfo, CompressedImage

    from sportscal_ros.bag.store import BagReader
    from sportscal_ros.conversions import camera_from_msgs, homography_from_pose, stamp_ns
    poses, infos, images = {}, {}, {}
    with BagReader(bag) as reader:
        missing = [t for t in (IMAGE_TOPIC, GT_POSE, GT_INFO) if t not in reader.topics]
        if missing:
            raise SystemExit(f"main_job: error: {bag} has no {', '.join(missing)}")
        for m in reader.messages([IMAGE_TOPIC, GT_POSE, GT_INFO]):
            if m.topic == IMAGE_TOPIC:
                msg = deserialize_message(m.data, CompressedImage)
                images[stamp_ns(msg.header)] = bytes(msg.data)
            elif m.topic == GT_POSE:
                msg = deserialize_message(m.data, PoseStamped)
                poses[stamp_ns(msg.header)] = msg
            else:
                msg = deserialize_message(m.data, CameraInfo)
                infos[stamp_ns(msg.header)] = msg
        if reader.error:
            raise SystemExit(f"main_job: error: {reader.error}")
    truth = {}
    for i, s in enumerate(sorted(images)):
        if s in poses and s in infos:
            truth[s] = (i, homography_from_pose(poses[s], infos[s]),
                        camera_from_msgs(poses[s], infos[s]),
                        (int(infos[s].width), int(infos[s].height)))
    return truth, images


def evaluate(collector: Collector, truth: dict, template, play_span_s: float) -> tuple[list, dict]:
    """Per-frame rows and the summary figures."""
    from sportscal_core.metrics import iou_part
    from sportscal_ros.conversions import camera_from_msgs, homography_from_pose

    rect = (0.0, 0.0, float(template.length), float(template.width))
    status = {s: v for _, s, v in collector.status}
    pose_by_stamp = {s: (t, m) for t, s, m in collector.poses}
    rows, ious, lat = [], [], []
    for stamp in sorted(truth):
        idx, h_true, gt_cam, size = truth[stamp]
        st = status.get(stamp)
        row = {"stamp": f"{stamp // 1_000_000_000}.{stamp % 1_000_000_000:09d}", "frame": idx,
               "processed": int(st is not None), "calibrated": 0,
               "state": st.get("state", "") if st else "", "reason": st.get("reason", "")
               if st else "not processed (dropped: newer frame waiting)",
               "pan_deg": "", "tilt_deg": "", "focal_px": "",
               "confidence": f"{float(st['confidence']):.4f}" if st else "",
               "iou_part": "", "gt_pan_deg": f"{np.degrees(gt_cam.pan):.4f}",
               "gt_tilt_deg": f"{np.degrees(gt_cam.tilt):.4f}",
               "gt_focal_px": f"{gt_cam.focal_length:.2f}", "latency_ms": "",
               # the calibrator's own time on the frame (the rest of the latency is the
               # detector and the transport)
               "calibrator_ms": f"{float(st['timing_ms.total']):.1f}"
               if st and "timing_ms.total" in st else ""}
        if stamp in pose_by_stamp and stamp in collector.infos:
            t_pose, pose = pose_by_stamp[stamp]
            info = collector.infos[stamp]
            cam = camera_from_msgs(pose, info)
            iou = iou_part(homography_from_pose(pose, info), h_true, size, rect)
            ious.append(iou)
            row.update(calibrated=1, pan_deg=f"{np.degrees(cam.pan):.4f}",
                       tilt_deg=f"{np.degrees(cam.tilt):.4f}", focal_px=f"{cam.focal_length:.2f}",
                       iou_part=f"{iou:.4f}")
            if stamp in collector.image_arrival:
                ms = 1e3 * (t_pose - collector.image_arrival[stamp])
                lat.append(ms)
                row["latency_ms"] = f"{ms:.1f}"
        rows.append(row)
    n = len(rows)
    processed = sum(r["processed"] for r in rows)
    calibrated = sum(r["calibrated"] for r in rows)
    reasons: dict[str, int] = defaultdict(int)
    for r in rows:
        if r["processed"] and not r["calibrated"]:
            reasons[r["reason"] or "?"] += 1
    summary = {
        "frames": n, "processed": processed, "calibrated": calibrated,
        "calibrated_share": calibrated / n if n else 0.0,
        "calibrated_share_of_processed": calibrated / processed if processed else 0.0,
        "not_calibrated_reasons": dict(reasons),
        "iou_part_mean": float(np.mean(ious)) if ious else None,
        "iou_part_median": float(np.median(ious)) if ious else None,
        "iou_part_min": float(np.min(ious)) if ious else None,
        "iou_part_share_ge_0.9": float(np.mean(np.array(ious) >= 0.9)) if ious else None,
        "latency_ms_p50": float(np.percentile(lat, 50)) if lat else None,
        "latency_ms_p95": float(np.percentile(lat, 95)) if lat else None,
        "pose_rate_hz": calibrated / play_span_s if play_span_s > 0 else 0.0,
        "processed_rate_hz": processed / play_span_s if play_span_s > 0 else 0.0,
        "input_rate_hz": n / play_span_s if play_span_s > 0 else 0.0,
        "images_received_by_collector": len(collector.image_arrival),
    }
    return rows, summary


def overlay_strip(rows: list, truth: dict, images: dict, collector: Collector, template,
                  count: int = 4, width: int = 640):
    """Up to ``count`` calibrated frames side by side, estimate red, ground truth green."""
    import cv2

    from sportscal_core.overlay import draw_overlay
    from sportscal_ros.conversions import homography_from_pose
    good = [r for r in rows if r["calibrated"]]
    if not good:
        return None
    picks = [good[int(i)] for i in np.linspace(0, len(good) - 1, min(count, len(good)))]
    poses = {s: m for _, s, m in collector.poses}
    tiles = []
    for r in picks:
        sec, nsec = r["stamp"].split(".")
        stamp = int(sec) * 1_000_000_000 + int(nsec)
        frame = cv2.imdecode(np.frombuffer(images[stamp], np.uint8), cv2.IMREAD_COLOR)
        h_est = homography_from_pose(poses[stamp], collector.infos[stamp])
        img = draw_overlay(frame, truth[stamp][1], template, color_bgr=(0, 255, 0),
                           line_width_px=1.5)
        img = draw_overlay(img, h_est, template, color_bgr=(0, 0, 255), line_width_px=2.0)
        h = round(img.shape[0] * width / img.shape[1])
        img = cv2.resize(img, (width, h), interpolation=cv2.INTER_AREA)
        cv2.putText(img, f"frame {r['frame']}  IoU {float(r['iou_part']):.3f}  conf "
                    f"{float(r['confidence']):.2f}", (10, 25), cv2.FONT_HERSHEY_SIMPLEX, 0.6,
                    (255, 255, 255), 2, cv2.LINE_AA)
        tiles.append(img)
    return np.hstack(tiles)


# --------------------------------------------------------------------------- main


def run(args) -> int:
    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    bag = Path(args.bag)
    params_file = Path(args.params_file)
    if not bag.is_dir():
        log(f"error: no bag at {bag} (regenerate with `sportscal-bag make-bundled`)")
        return 2
    if not params_file.is_file():
        log(f"error: no parameter file {params_file}")
        return 2
    ros_environment(out)
    params = calibrator_params(params_file)
    database, feature = resolve_database(args, params)
    fallback = resolve_fallback(args, params,
                                bool(args.database or os.environ.get("SPORTSCAL_DATABASE")))
    from sportscal_core.fields import load_template
    template = load_template(params.get("sport", "soccer"))
    truth, images = load_ground_truth(bag)
    log(f"bag {bag}: {len(truth)} frames with ground truth; ROS_DOMAIN_ID="
        f"{os.environ['ROS_DOMAIN_ID']}")

    nodes = Nodes(params_file, database, feature, fallback, out)  # before any thread
    collector = None
    status = 0
    try:
        collector = Collector()
        # Ready: the detector subscribes the images, the calibrator (after loading its
        # database) the edges.
        deadline = time.monotonic() + args.startup_timeout
        while time.monotonic() < deadline:
            if nodes.dead():
                break
            if collector.subscribers(NAMESPACE + "/edges") >= 1 and \
                    collector.subscribers(IMAGE_TOPIC) >= 2:
                break
            time.sleep(0.2)
        else:
            log(f"error: the nodes did not come up within {args.startup_timeout:.0f} s")
            for name in nodes.procs:
                log(f"{name} log:\n{nodes.tail(name)}")
            return 1
        if nodes.dead():
            for name, code in nodes.dead().items():
                log(f"error: {name} exited with status {code}:\n{nodes.tail(name)}")
            return 1
        loops = max(1, int(args.loop))
        # two subscribers: the detector and this job's collector (which matches first)
        play = _script("sportscal-bag") + ["play", str(bag), "--topics", IMAGE_TOPIC,
                                           "--wait-subscribers", "10", "--min-subscribers", "2",
                                           "--rate", str(args.rate)]
        if loops > 1:
            play += ["--loops", str(loops)]
        log(f"playing: {' '.join(play)}")
        t_play = time.monotonic()
        rc = subprocess.run(play, timeout=60 + loops * 30 / args.rate).returncode
        if rc != 0:
            log(f"error: play exited with status {rc}")
            status = 1
        # drain: until the calibrator has been quiet for 2 s (at most 15 s)
        t_end = time.monotonic()
        last = len(collector.status)
        quiet_since = time.monotonic()
        while time.monotonic() - t_end < 15 and time.monotonic() - quiet_since < 2.0:
            time.sleep(0.2)
            if len(collector.status) != last:
                last, quiet_since = len(collector.status), time.monotonic()
        stamps = sorted(truth)
        # one pass lasts as long as the bag's frames (n frame periods), divided by the rate
        span = ((stamps[-1] - stamps[0]) / 1e9 * len(stamps) / max(1, len(stamps) - 1)
                / args.rate) if len(stamps) > 1 else (t_end - t_play) / loops
        diagnostics = dict(collector.diagnostics)
    finally:
        codes = nodes.stop()
        if collector is not None:
            collector.close()
    for name, code in codes.items():
        if code != 0:
            log(f"error: {name} exited with status {code} after SIGINT:\n{nodes.tail(name)}")
            status = 1

    rows, summary = evaluate(collector, truth, template, span)
    if loops > 1:  # counts over all passes; IoU and latency of each frame's last pass
        played, processed, poses = loops * len(truth), len(collector.status), \
            len(collector.poses)
        summary.update(passes=loops, frames=played, processed=processed, calibrated=poses,
                       calibrated_share=poses / played,
                       calibrated_share_of_processed=poses / processed if processed else 0.0,
                       pose_rate_hz=poses / (span * loops),
                       processed_rate_hz=processed / (span * loops))
    # memory growth: from the end of the first pass (warm-up: models, caches, DDS buffers)
    # to the end of the run
    first_pass_end = t_play - nodes.t0 + span + 2.0
    summary["rss_mb"] = {}
    for name, samples in nodes.rss.items():
        if not samples:
            continue
        base = next((v for t, v in samples if t >= first_pass_end), samples[-1][1])
        summary["rss_mb"][name] = {
            "start": samples[0][1], "end": samples[-1][1],
            "max": max(v for _, v in samples),
            "after_first_pass": base, "growth_after_first_pass": samples[-1][1] - base,
            "samples": len(samples)}
    summary["database"] = database
    summary["bag"] = str(bag)
    summary["node_diagnostics"] = diagnostics
    _print_summary(summary, args.bench)
    if args.bench:
        (out / "bench.json").write_text(json.dumps(summary, indent=2))
        if loops > 1:
            (out / "rss.csv").write_text("node,t_s,rss_mb\n" + "".join(
                f"{n},{t:.1f},{v:.1f}\n" for n, s in nodes.rss.items() for t, v in s))
        log(f"wrote {out / 'bench.json'}")
    else:
        with open(out / "frames.csv", "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
        (out / "summary.json").write_text(json.dumps(summary, indent=2))
        strip = overlay_strip(rows, truth, images, collector, template)
        if strip is not None:
            import cv2
            cv2.imwrite(str(out / "overlay_strip.jpg"), strip, [cv2.IMWRITE_JPEG_QUALITY, 90])
        log(f"wrote {out / 'frames.csv'}, {out / 'summary.json'}"
            + (f", {out / 'overlay_strip.jpg'}" if strip is not None else ""))
    if summary["calibrated"] == 0 and status == 0:
        log("error: no frame was calibrated")
        status = 1
    return status


def _fmt(v, spec=".1f", unit=""):
    return "n/a" if v is None else f"{v:{spec}}{unit}"


def _print_summary(s: dict, bench: bool) -> None:
    log(f"frames {s['frames']}, processed by the calibrator {s['processed']}, calibrated "
        f"{s['calibrated']}: calibrated share {100 * s['calibrated_share']:.1f} % of frames "
        f"({100 * s['calibrated_share_of_processed']:.1f} % of processed)")
    if s["not_calibrated_reasons"]:
        log("not calibrated: " + ", ".join(f"{k} {v}" for k, v in
                                           s["not_calibrated_reasons"].items()))
    log(f"IoU_part vs ground truth (calibrated frames): mean {_fmt(s['iou_part_mean'], '.4f')}, "
        f"median {_fmt(s['iou_part_median'], '.4f')}, min {_fmt(s['iou_part_min'], '.4f')}")
    log(f"latency image -> pose: p50 {_fmt(s['latency_ms_p50'], '.0f', ' ms')}, p95 "
        f"{_fmt(s['latency_ms_p95'], '.0f', ' ms')}; rates: input {s['input_rate_hz']:.1f} Hz, "
        f"processed {s['processed_rate_hz']:.1f} Hz, poses {s['pose_rate_hz']:.1f} Hz")
    for name, r in s.get("rss_mb", {}).items():
        growth = f", growth after the first pass {r['growth_after_first_pass']:+.1f} MB" \
            if s.get("passes", 1) > 1 else ""
        log(f"RSS {name}: after the first pass {r['after_first_pass']:.0f} MB, end "
            f"{r['end']:.0f} MB, max {r['max']:.0f} MB{growth} ({r['samples']} samples)")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog="sportscal-main-job",
        description="Play the bundled soccer bag through the detector and calibrator nodes and "
                    "evaluate the published cameras against the bag's ground truth.")
    parser.add_argument("--bag", default=str(DEFAULT_BAG), help="bag (default: bundled soccer)")
    parser.add_argument("--output", default="results/main_job", help="result folder")
    parser.add_argument("--params-file", default=str(REPO / "config" / "sportscal.yaml"))
    parser.add_argument("--database", default=None,
                        help="database .npz (default: $SPORTSCAL_DATABASE, else the default)")
    parser.add_argument("--feature", default=None, help="feature of the default database")
    parser.add_argument("--rate", type=float, default=1.0, help="playback speed factor")
    parser.add_argument("--bench", action="store_true",
                        help="print the figures only (bench.json), no per-frame outputs")
    parser.add_argument("--loop", type=int, default=1, metavar="N",
                        help="play the bag N times (with --bench: memory-growth check)")
    parser.add_argument("--startup-timeout", type=float, default=120.0,
                        help="seconds to wait for the nodes to come up")
    args = parser.parse_args(argv)
    try:
        return run(args)
    except KeyboardInterrupt:
        log("interrupted")
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
