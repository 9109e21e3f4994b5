"""``sportscal-main-job [--bag BAG]``: play a match bag through the two nodes and report.

1. the set-up (:mod:`.job_setup`): sport, detector, databases (built once into the cache);
2. the camera topic, found in the bag (any ``Image`` / ``CompressedImage`` topic name);
3. ``detector`` and ``calibrator`` as two processes in namespace ``/camera``, reading it;
4. ``sportscal-bag play`` of that topic; the collector (:mod:`.collector`) records every
   frame's, edge image's and output's arrival; ``--record OUT`` also records the camera
   input and every node output into one bag (``sportscal-bag record-match``);
5. then, from the recording alone: ``frames.csv``, ``summary.json``, ``recording.json``,
   ``overlay.mp4``, ``contact_sheet.jpg``, ``ptz.png`` (and ``overlay_strip.jpg``, estimate
   red / truth green, when the bag has ground truth) in ``--output``, and the summary printed.

``--bench`` writes the figures only (``bench.json``); ``--loop N`` plays the bag N times
(memory-growth check: every resident-memory sample of the nodes in ``rss.csv``). Exit status
1 when a step fails, a node dies, the collector hit errors or no frame was calibrated.
"""
from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

from sportscal_ros.review.input_bag import (ImageTopic, bag_image_topic, frame_messages,
                                            frame_stamps, ground_truth)
from sportscal_ros.review.recording import Recording
from sportscal_ros.review.report import print_summary, write_tables
from sportscal_ros.review.scoring import score

from . import processes
from .job_setup import REPO, JobSetup, log, resolve

DEFAULT_BAG = REPO / "bags" / "soccer_synthetic"
STARTUP_POLL_S, DRAIN_QUIET_S, DRAIN_MAX_S = 0.2, 2.0, 15.0


def _wait_ready(collector, nodes: processes.Nodes, topic: ImageTopic, readers: int,
                timeout_s: float) -> bool:
    """Until the detector reads the camera topic and the calibrator the edges (each besides
    this job's own readers), or a node died, or ``timeout_s`` passed."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and not nodes.dead():
        if collector.subscribers(collector.edges_topic) >= 2 and \
                collector.subscribers(topic.name) >= readers:
            return True
        time.sleep(STARTUP_POLL_S)
    return False


def _wait_recorder(collector, recorder, timeout_s: float) -> bool:
    """Until the recorder reads the calibrator's outputs (besides this job's own reader), so
    that it keeps the first frames' outputs too. (It subscribes the camera topic once the
    player publishes it; the player waits for that.)"""
    outputs = [f"{processes.NAMESPACE}/{name}" for name in ("calibration_status",
                                                              "camera_pose", "camera_info")]
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and recorder.poll() is None:
        if all(collector.subscribers(t) >= 2 for t in outputs):
            return True
        time.sleep(STARTUP_POLL_S)
    return False


def _drain(collector) -> None:
    """Until the calibrator has been quiet for DRAIN_QUIET_S (at most DRAIN_MAX_S)."""
    t_end = time.monotonic()
    last, quiet_since = collector.status_count, time.monotonic()
    while time.monotonic() - t_end < DRAIN_MAX_S and time.monotonic() - quiet_since < \
            DRAIN_QUIET_S:
        time.sleep(STARTUP_POLL_S)
        if collector.status_count != last:
            last, quiet_since = collector.status_count, time.monotonic()


def run_nodes(args, setup: JobSetup, bag: Path, topic: ImageTopic, span_s: float,
              out: Path) -> tuple[Recording | None, dict, int]:
    """Start the nodes, play, collect; (recording or None, node memory, exit status)."""
    from .collector import Collector
    nodes = processes.Nodes(setup, topic, out)  # before any thread of this process
    collector, recorder, status, t_play = None, None, 0, None
    loops = max(1, int(args.loop))
    try:
        collector = Collector(topic, processes.NAMESPACE)
        readers = 2 + bool(args.record)  # detector, this collector (, the recorder)
        if not _wait_ready(collector, nodes, topic, 2, args.startup_timeout):
            for name, code in nodes.dead().items():
                log(f"error: {name} exited with status {code}:\n{nodes.tail(name)}")
            if not nodes.dead():
                log(f"error: the nodes did not come up within {args.startup_timeout:.0f} s")
                for name in nodes.procs:
                    log(f"{name} log:\n{nodes.tail(name)}")
            return None, {}, 1
        if args.record:
            recorder = processes.start_recorder(Path(args.record), topic, out / "record.log")
            if not _wait_recorder(collector, recorder, args.startup_timeout):
                log(f"error: the recorder did not subscribe (see {out / 'record.log'})")
                return None, {}, 1
        t_play = time.monotonic()
        if processes.play(bag, topic, args.rate, loops, readers,
                          60 + loops * span_s / args.rate) != 0:
            log("error: play failed")
            status = 1
        _drain(collector)
    finally:
        if recorder is not None and processes.stop_process(recorder) != 0:
            log(f"error: the recorder failed (see {out / 'record.log'})")
            status = 1
        codes = nodes.stop()
        rec = collector.close() if collector is not None else None
    for name, code in codes.items():
        if code != 0:
            log(f"error: {name} exited with status {code} after SIGINT:\n{nodes.tail(name)}")
            status = 1
    if loops > 1:
        nodes.write_rss(out / "rss.csv")
    # memory growth: from the end of the first pass (warm-up: models, caches, DDS buffers)
    warm = (t_play or nodes.t0) - nodes.t0 + span_s / args.rate + 2.0
    return rec, nodes.memory(warm), status


def run(args) -> int:
    out, bag = Path(args.output), Path(args.bag)
    if not bag.exists():
        log(f"error: no bag at {bag} (the bundled ones: `sportscal-bag make-bundled`)")
        return 2
    out.mkdir(parents=True, exist_ok=True)
    if args.record and Path(args.record).exists():
        log(f"error: {args.record} exists already; give a new bag folder to --record")
        return 2
    try:
        topic = bag_image_topic(bag, args.image_topic)
        stamps = frame_stamps(bag, topic)
        truth = ground_truth(bag)
    except ValueError as exc:
        log(f"error: {bag}: {exc}")
        return 2
    if not stamps:
        log(f"error: {bag} has no frames on {topic.name}")
        return 2
    processes.ros_environment(out)
    setup = resolve(args.params_file, args.sport, args.detector, args.database, args.feature)
    log(f"bag {bag}: {len(stamps)} frames on {topic.name}, "
        f"{'with' if truth else 'no'} ground truth; sport {setup.sport}, detector "
        f"{setup.detector}; ROS_DOMAIN_ID={os.environ['ROS_DOMAIN_ID']}")
    span_s = (stamps[-1] - stamps[0]) / 1e9 * len(stamps) / max(1, len(stamps) - 1)
    rec, memory, status = run_nodes(args, setup, bag, topic, span_s, out)
    if rec is None:
        return status
    from sportscal_core.fields import load_template
    template = load_template(setup.sport)
    rect = (0.0, 0.0, float(template.length), float(template.width))
    frames, rows, summary = score(stamps, rec, truth, rect)
    summary.update(rss_mb=memory, bag=str(bag), image_topic=topic.name, sport=setup.sport,
                   detector=setup.detector, database=setup.database)
    print_summary(summary, log)
    if args.bench:
        (out / "bench.json").write_text(json.dumps(summary, indent=2))
        log(f"wrote {out / 'bench.json'}")
    else:
        rec.save(out / "recording.json")
        written = [str(p) for p in write_tables(out, rows, summary)] + [str(out /
                                                                        "recording.json")]
        from sportscal_ros.review.command import render_outputs
        t0 = time.perf_counter()
        written += render_outputs(bag, topic, frames, template, out)
        if truth:
            from sportscal_ros.review.overlay_video import truth_strip
            strip = truth_strip(frame_messages(bag, topic), topic, frames, truth, template,
                                out / "overlay_strip.jpg")
            written += [str(strip)] if strip else []
        log(f"review drawn in {time.perf_counter() - t0:.1f} s; wrote {', '.join(written)}")
    if rec.errors:
        log("error: the collector hit errors: " + "; ".join(rec.errors))
        status = 1
    if summary["calibrated"] == 0 and status == 0:
        log("error: no frame was calibrated")
        status = 1
    return status


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="sportscal-main-job",
        description="Play a match bag (default: the bundled soccer bag) through the detector "
                    "and calibrator nodes, measure what they did with every frame, score it "
                    "against the bag's ground truth when it has one, and draw the review.")
    p.add_argument("--bag", default=str(DEFAULT_BAG), help="bag (default: bundled soccer)")
    p.add_argument("--image-topic", default=None,
                   help="camera topic (default: the bag's one Image/CompressedImage topic)")
    p.add_argument("--output", default="results/main_job", help="result folder")
    p.add_argument("--params-file", default=None,
                   help="node parameter YAML (default: config/sportscal.yaml)")
    p.add_argument("--sport", default=None, help="sport (default: the parameter file's)")
    p.add_argument("--detector", default=None,
                   help="marking detector (default: a given --params-file's, else the "
                        "sport's: network for soccer, network-<sport> where bundled)")
    p.add_argument("--database", default=None,
                   help="database .npz (default: $SPORTSCAL_DATABASE, else the default)")
    p.add_argument("--feature", default=None, help="feature of the default database")
    p.add_argument("--rate", type=float, default=1.0, help="playback speed factor")
    p.add_argument("--record", default=None, metavar="OUT_BAG",
                   help="also record the camera input and every node output into this new "
                        "bag (review it with `sportscal-bag review OUT_BAG`)")
    p.add_argument("--bench", action="store_true",
                   help="print the figures only (bench.json), no per-frame outputs")
    p.add_argument("--loop", type=int, default=1, metavar="N",
                   help="play the bag N times (with --bench: memory-growth check)")
    p.add_argument("--startup-timeout", type=float, default=120.0,
                   help="seconds to wait for the nodes to come up")
    return p


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    if not args.rate > 0:
        log("error: --rate must be positive")
        return 2
    try:
        return run(args)
    except KeyboardInterrupt:
        log("interrupted")
        return 130
