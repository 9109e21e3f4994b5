"""``sportscal-bag``: record, play, inspect and make rosbag2 (MCAP) bags for sportscal.

    sportscal-bag record TOPIC[:TYPE]... -o DIR [--duration S] [--max-messages N]
    sportscal-bag play DIR [--rate R] [--loop | --loops N] [--topics T...] [--wait-subscribers S]
                  [--min-subscribers N]
    sportscal-bag info DIR [--check] [--json]
    sportscal-bag reindex DIR
    sportscal-bag from-video MATCH.mp4 -o DIR [--fps F] [--compressed | --raw] [--frame-id camera]
    sportscal-bag make-bundled [--out bags] [--force]
    sportscal-bag record-match -o DIR [--namespace /camera] [--image-topic T] [--overlay]
    sportscal-bag review DIR [-o OUT] [--image-topic T] [--sport S] [--full-size]
    sportscal-bag physical DIR [--frames N] [--detector D] [--sport S] [--image-topic T]

Bad input (missing files, damaged bags, unknown topics) is reported in one line with exit
status 2 (1 for a damaged bag that was read up to the damage), never a traceback.
"""
from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence


def _recording_options(p: argparse.ArgumentParser) -> None:
    """Options of every recording command: output folder, duration, compression."""
    p.add_argument("-o", "--output", required=True, help="new bag folder")
    p.add_argument("--duration", type=float, default=None, help="stop after this many seconds")
    p.add_argument("--no-compress", action="store_true", help="no zstd chunk compression")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="sportscal-bag",
        description="rosbag2 (MCAP, metadata v9) bag tools for sportscal, on rosbags + rclpy.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("record", help="record topics into a new bag",
                       description="Record topics (TOPIC or TOPIC:pkg/msg/Type) until Ctrl-C, "
                                   "--duration or --max-messages; the bag is closed properly "
                                   "on SIGINT/SIGTERM.")
    p.add_argument("topics", nargs="+", metavar="TOPIC")
    _recording_options(p)
    p.add_argument("--max-messages", type=int, default=None, help="stop after N messages")
    p.set_defaults(module="record")

    p = sub.add_parser("play", help="republish a bag with its original timing",
                       description="Publish a bag's messages as rclpy messages with the "
                                   "original gaps (divided by --rate); header stamps unchanged.")
    p.add_argument("bag", help="bag folder (or .mcap file)")
    p.add_argument("--rate", type=float, default=1.0, help="speed factor (default 1)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--loop", action="store_true", help="repeat until stopped")
    g.add_argument("--loops", type=int, default=1, help="play N times (default 1)")
    p.add_argument("--topics", nargs="+", default=None, help="play only these topics")
    p.add_argument("--wait-subscribers", type=float, default=0.0, metavar="S",
                   help="wait up to S seconds for a subscriber on every played topic")
    p.add_argument("--min-subscribers", type=int, default=1, metavar="N",
                   help="with --wait-subscribers: wait for N subscribers on each (default 1)")
    p.set_defaults(module="play")

    p = sub.add_parser("info", help="topics, types, counts and duration of a bag")
    p.add_argument("bag", help="bag folder (or .mcap file)")
    p.add_argument("--check", action="store_true", help="also read every message")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(module="info")

    p = sub.add_parser("reindex", help="rewrite a bag with a summary, indexes and CRCs",
                       description="Repair a killed recording (no MCAP summary/footer) or a "
                                   "bag with damaged chunks: every readable message is "
                                   "copied into a complete bag that replaces it.")
    p.add_argument("bag", help="bag folder")
    p.set_defaults(module="reindex")

    p = sub.add_parser("from-video", help="video file -> bag of camera frames",
                       description="Read a video with OpenCV and write its frames as JPEG "
                                   "CompressedImage (default) or raw bgr8 Image messages.")
    p.add_argument("video")
    p.add_argument("-o", "--output", required=True, help="new bag folder")
    p.add_argument("--fps", type=float, default=None, help="output rate (default: the video's)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--compressed", action="store_true", default=True,
                   help="sensor_msgs/CompressedImage JPEG on /camera/image/compressed (default)")
    g.add_argument("--raw", action="store_true", help="sensor_msgs/Image bgr8 on /camera/image")
    p.add_argument("--frame-id", default="camera", help="header frame_id (default camera)")
    p.add_argument("--topic", default=None, help="topic (default /camera/image[/compressed])")
    p.add_argument("--quality", type=int, default=80, help="JPEG quality (default 80)")
    p.add_argument("--start", type=float, default=None,
                   help="stamp of the first frame, s since the epoch (default: now)")
    p.add_argument("--max-frames", type=int, default=None)
    p.add_argument("--width", type=int, default=None, help="resize frames to this width")
    p.set_defaults(module="from_video")

    p = sub.add_parser("make-bundled", help="regenerate the bundled synthetic match bags",
                       description="Render the bundled synthetic soccer and volleyball clips "
                                   "(sportscal_core.synth) with ground truth into bags/.")
    p.add_argument("--out", default=None, help="folder (default: the repository's bags/)")
    p.add_argument("--force", action="store_true", help="replace existing bags")
    p.add_argument("--only", choices=("soccer", "volleyball"), default=None)
    p.set_defaults(module="make_bundled")

    p = sub.add_parser("record-match", help="record a match: camera input + every node output",
                       description="Record the camera topic and the nodes' outputs (pose, "
                                   "camera_info, ptz, homography, calibration_status, "
                                   "/diagnostics) into one bag until Ctrl-C or --duration.")
    _recording_options(p)
    p.add_argument("--namespace", default="/camera", help="the nodes' namespace")
    p.add_argument("--image-topic", default=None, metavar="TOPIC[:TYPE]",
                   help="camera topic (default <namespace>/image/compressed)")
    p.add_argument("--overlay", action="store_true",
                   help="also record the calibrator's overlay image (it draws it only then)")
    p.add_argument("--edges", action="store_true", help="also record the detector's edges")
    p.set_defaults(module="record_match")

    p = sub.add_parser("review", help="draw and score a recorded match, without the nodes",
                       description="From a bag recorded with record-match: frames.csv, "
                                   "summary.json, overlay.mp4, contact_sheet.jpg, ptz.png.")
    p.add_argument("bag", help="bag folder (or .mcap file)")
    p.add_argument("-o", "--output", default=None,
                   help="result folder (default: results/review_<bag name>)")
    p.add_argument("--image-topic", default=None,
                   help="camera topic (default: the bag's one Image/CompressedImage topic)")
    p.add_argument("--sport", default=None, help="sport (default: the recorded calibrator's)")
    p.add_argument("--full-size", action="store_true",
                   help="draw the video at the frames' size (default: half, faster)")
    p.set_defaults(module="review")

    p = sub.add_parser("physical", help="physical accuracy of the tracked camera on a bag "
                                        "with ground truth, without the nodes",
                       description="Detect and track every frame (the nodes' own path) and "
                                   "print position, pan, tilt and focal errors against the "
                                   "ground truth after the camera's first 25 trusted frames.")
    p.add_argument("bag", help="bag folder (or .mcap file) with /ground_truth topics")
    p.add_argument("--sport", default="soccer", help="sport (default soccer)")
    p.add_argument("--detector", default=None, help="marking detector (default: the sport's)")
    p.add_argument("--frames", type=int, default=None, help="only the first N frames")
    p.add_argument("--image-topic", default=None,
                   help="camera topic (default: the bag's one Image/CompressedImage topic)")
    p.set_defaults(module="physical")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    import importlib

    from sportscal_ros.bag.store import BagError
    package = {"review": "sportscal_ros.review.command",
               "physical": "sportscal_ros.review.physical"}.get(
        args.module, f"sportscal_ros.bag.{args.module}")
    module = importlib.import_module(package)
    try:
        return int(module.main_args(args) or 0)
    except (BagError, ValueError, OSError) as exc:
        print(f"sportscal-bag {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
