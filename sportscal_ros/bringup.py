"""``sportscal-bringup``: the detector and calibrator nodes as two processes, one command.

For people without ``ros2 launch`` (see launch/sportscal.launch.py for those with it)::

    sportscal-bringup [--params-file FILE | --no-params-file] [--namespace NS]
                      [--compressed true|false] [-p NAME:=VALUE]... [-r FROM:=TO]...
                      [--ros-args ...]

The defaults are the launch file's: namespace ``camera``, ``compressed: true``, so the nodes
read ``/camera/image/compressed``, the topic of the bundled bags and of ``sportscal-bag
from-video``. Both nodes get the same parameter file (default: the installed or source-tree
``config/sportscal.yaml``) and the same ``-p`` / ``-r`` / ``--ros-args`` arguments (after the
file's values, so they override them). SIGINT and SIGTERM are forwarded to both; when one node
exits on its own with a non-zero status (e.g. it cannot load its database) the other is
stopped and ``sportscal-bringup`` exits with that status. Exit status 0 after a clean stop.
"""
from __future__ import annotations

import argparse
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

NODES = ("detector", "calibrator")
STOP_TIMEOUT_S = 10.0
DEFAULT_NAMESPACE = "camera"
"""The namespace of the bundled bags' camera topics (``/camera/image/compressed``)."""


def default_params_file() -> Path | None:
    """config/sportscal.yaml of the source tree, else of the installed share/ folder."""
    here = Path(__file__).resolve().parent
    candidates = [here.parent / "config" / "sportscal.yaml",
                  Path(sys.prefix) / "share" / "sportscal_ros" / "config" / "sportscal.yaml"]
    if len(here.parents) >= 4:
        candidates.insert(1, here.parents[3] / "share" / "sportscal_ros" / "config"
                          / "sportscal.yaml")
    return next((p for p in candidates if p.is_file()), None)


def node_command(name: str) -> list[str]:
    """The console script ``name`` beside this interpreter (a venv's bin/), else on PATH,
    else ``python -m sportscal_ros.<name>_node``."""
    beside = Path(sys.executable).parent / name
    if beside.is_file() and os.access(beside, os.X_OK):
        return [str(beside)]
    found = shutil.which(name)
    if found:
        return [found]
    return [sys.executable, "-m", f"sportscal_ros.{name}_node"]


def build_commands(params_file: str | None, namespace: str | None,
                   ros_args: list[str]) -> dict[str, list[str]]:
    """The command line of each node."""
    extra = ["--ros-args"]
    if params_file:
        extra += ["--params-file", str(params_file)]
    if namespace:
        extra += ["-r", f"__ns:={namespace if namespace.startswith('/') else '/' + namespace}"]
    extra += [a for a in ros_args if a != "--ros-args"]
    return {name: node_command(name) + extra for name in NODES}


def child_preexec() -> None:
    """In a started node: its own session (a terminal's Ctrl-C reaches the supervisor only,
    which forwards it once), and on Linux SIGTERM when the supervisor dies (no orphans)."""
    os.setsid()
    if sys.platform.startswith("linux"):
        try:
            import ctypes
            ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            pass


def stop_all(procs: dict[str, subprocess.Popen], sig: int | None = signal.SIGINT) -> None:
    """Signal every running process (``sig`` None: they were signalled already), wait, then
    kill stragglers."""
    for p in procs.values():
        if sig is not None and p.poll() is None:
            try:
                p.send_signal(sig)
            except ProcessLookupError:
                pass
    deadline = time.monotonic() + STOP_TIMEOUT_S
    for p in procs.values():
        try:
            p.wait(max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


def run(commands: dict[str, list[str]], env: dict | None = None) -> int:
    """Start the commands, supervise them, forward SIGINT/SIGTERM; the exit status."""
    stopping = {"signal": None}

    def forward(signum, _frame):
        stopping["signal"] = signum
        for p in procs.values():
            if p.poll() is None:
                try:
                    p.send_signal(signum)
                except ProcessLookupError:
                    pass

    procs: dict[str, subprocess.Popen] = {}
    old = {s: signal.signal(s, forward) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        for name, cmd in commands.items():
            print(f"sportscal-bringup: starting {name}: {' '.join(cmd)}", flush=True)
            procs[name] = subprocess.Popen(cmd, env=env, preexec_fn=child_preexec)
        status = 0
        while True:
            codes = {n: p.poll() for n, p in procs.items()}
            if stopping["signal"] is not None:
                stop_all(procs, None)  # forward() has signalled them
                codes = {n: p.returncode for n, p in procs.items()}
                bad = {n: c for n, c in codes.items() if c not in (0, -signal.SIGINT,
                                                                     -signal.SIGTERM)}
                for n, c in bad.items():
                    print(f"sportscal-bringup: {n} exited with status {c}", file=sys.stderr)
                return next(iter(bad.values()), 0) if bad else 0
            done = {n: c for n, c in codes.items() if c is not None}
            if done:
                name, code = next(iter(done.items()))
                if code != 0:
                    print(f"sportscal-bringup: error: {name} exited with status {code}; "
                          f"stopping the other node", file=sys.stderr, flush=True)
                    status = code if code > 0 else 1
                else:
                    print(f"sportscal-bringup: {name} exited; stopping the other node",
                          flush=True)
                stop_all(procs)
                return status
            time.sleep(0.2)
    finally:
        if any(p.poll() is None for p in procs.values()):
            stop_all(procs)
        for s, h in old.items():
            signal.signal(s, h)


def _assignment(text: str) -> str:
    """argparse type of ``-p`` / ``-r``: ``NAME:=VALUE``."""
    name, sep, _ = text.partition(":=")
    if not sep or not name:
        raise argparse.ArgumentTypeError(f"expected NAME:=VALUE, got {text!r}")
    return text


def build_parser() -> argparse.ArgumentParser:
    """The command line of ``sportscal-bringup`` (arguments before ``--ros-args``)."""
    parser = argparse.ArgumentParser(
        prog="sportscal-bringup",
        description="Start the sportscal detector and calibrator nodes (two processes) with one "
                    "parameter file. -p, -r and the arguments after --ros-args go to both nodes.")
    files = parser.add_mutually_exclusive_group()
    files.add_argument("--params-file", default=None,
                       help="ROS parameter YAML for both nodes (default: config/sportscal.yaml)")
    files.add_argument("--no-params-file", action="store_true",
                       help="start the nodes with their built-in defaults")
    parser.add_argument("--namespace", default=DEFAULT_NAMESPACE,
                        help="namespace of both nodes (default camera: topics /camera/image/"
                             "compressed ...; '' or / for none)")
    parser.add_argument("--compressed", choices=("true", "false"), default="true",
                        help="true (default): read image/compressed (sensor_msgs/CompressedImage"
                             "); false: image (sensor_msgs/Image)")
    parser.add_argument("-p", "--param", dest="params", action="append", default=[],
                        type=_assignment, metavar="NAME:=VALUE",
                        help="a parameter of both nodes (repeatable), e.g. -p database:=db.npz")
    parser.add_argument("-r", "--remap", dest="remaps", action="append", default=[],
                        type=_assignment, metavar="FROM:=TO",
                        help="a remapping of both nodes (repeatable)")
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    ros_args: list[str] = []
    if "--ros-args" in argv:
        i = argv.index("--ros-args")
        argv, ros_args = argv[:i], argv[i:]
    args = build_parser().parse_args(argv)
    params = None
    if not args.no_params_file:
        params = args.params_file or default_params_file()
        if params is None:
            print("sportscal-bringup: error: config/sportscal.yaml not found; give "
                  "--params-file", file=sys.stderr)
            return 2
        if not Path(params).is_file():
            print(f"sportscal-bringup: error: no such parameter file: {params}", file=sys.stderr)
            return 2
    extra = ["-p", f"compressed:={args.compressed}"]
    for flag, values in (("-p", args.params), ("-r", args.remaps)):
        for value in values:
            extra += [flag, value]
    from sportscal_ros.dds_profile import ensure_fastdds_profile
    env = dict(os.environ)
    ensure_fastdds_profile(env)
    return run(build_commands(params, args.namespace.strip("/") or None, extra + ros_args), env)


if __name__ == "__main__":
    raise SystemExit(main())
