"""What the sportscal nodes share: QoS profiles, declared parameters, frame statistics for
``/diagnostics``, and the ``main`` wrapper (Fast DDS profile, clean SIGINT/SIGTERM shutdown,
non-zero exit when start-up fails)."""
from __future__ import annotations

import os
import signal
import sys
import time
from collections import Counter, deque
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

__all__ = ["INPUT_QOS", "OUTPUT_QOS", "input_qos", "StartupError", "FrameStats", "declare",
           "run_node", "classify_image_error", "publish_node_status", "diagnostics_timer"]


class StartupError(RuntimeError):
    """A node cannot start (unknown detector, unreadable database ...): exit non-zero."""


def input_qos(depth: int = 1):
    """QoS of an image input: keep-last ``depth``, best-effort, volatile. Depth 1: always the
    newest frame (a frame that arrives while an earlier one waits replaces it); N: up to N
    frames wait while the node is busy, taken in order (at most N frame periods of lag)."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=int(depth),
                      reliability=ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.VOLATILE)


def _output_qos():
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


INPUT_QOS = input_qos(1)
"""The detector's image input: keep-last 1, best-effort (always the newest frame)."""
OUTPUT_QOS = _output_qos()
"""Outputs: reliable, depth 10."""


def declare(node, name: str, default, description: str, *, low=None, high=None, step=None,
            read_only: bool = False, constraints: str = ""):
    """Declare a parameter with a description (and a FloatingPointRange / IntegerRange when
    ``low``/``high`` are given); returns its value. A start-up value (``-p``, parameter file)
    of the wrong type or out of range raises :class:`StartupError`."""
    from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
    desc = ParameterDescriptor(name=name, description=description, read_only=read_only,
                               additional_constraints=constraints)
    if low is not None and high is not None:
        if isinstance(default, bool):
            raise TypeError("bool parameters have no range")
        if isinstance(default, int):
            desc.integer_range = [IntegerRange(from_value=int(low), to_value=int(high),
                                               step=int(step or 1))]
        else:
            desc.floating_point_range = [FloatingPointRange(from_value=float(low),
                                                            to_value=float(high),
                                                            step=float(step or 0.0))]
    from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
    try:
        value = node.declare_parameter(name, default, desc).value
    except InvalidParameterTypeException as exc:
        raise StartupError(f"parameter {name}: expected {_TYPE_WORDS[type(default)]} "
                           f"({_one_line(exc).removesuffix(': ' + name)})") from None
    except InvalidParameterValueException as exc:
        raise StartupError(f"parameter {name}: {_one_line(exc).removesuffix(': ' + name)}") \
            from None
    _check_override_taken(node, name, value)
    return value


_TYPE_WORDS = {bool: "true or false", int: "an integer", float: "a number with a decimal point "
               "(e.g. 1.0, not 1)", str: "a string"}


def process_age_s() -> float | None:
    """Seconds since this process started (Linux ``/proc``; None elsewhere): the start-up
    log's "after the process started", which includes Python's imports."""
    try:
        fields = Path("/proc/self/stat").read_text().rsplit(")", 1)[1].split()
        started = int(fields[19]) / os.sysconf("SC_CLK_TCK")  # field 22: starttime, ticks
        return time.clock_gettime(time.CLOCK_BOOTTIME) - started
    except (OSError, ValueError, IndexError, AttributeError):
        return None


_COMMAND_LINE_PARAMS: list[tuple[str, str, str]] = []
"""``-p [node:]name:=value`` of the running node's command line as (node, name, value text),
set by :func:`run_node`; :func:`declare` checks that each was taken."""


def _command_line_params(argv: Sequence[str]) -> list[tuple[str, str, str]]:
    out, ros, args = [], False, list(argv)
    for i, arg in enumerate(args):
        if arg == "--ros-args":
            ros = True
        elif arg == "--":
            ros = False
        elif ros and arg in ("-p", "--param") and i + 1 < len(args):
            target, sep, text = args[i + 1].partition(":=")
            if sep:
                owner, _, name = target.rpartition(":")
                out.append((owner, name, text))
    return out


def _check_override_taken(node, name: str, value) -> None:
    """A ``-p`` value of another type than the parameter's: rcl drops it silently when a
    parameter file also sets the parameter (``-p top_k:=abc`` beside ``--params-file`` left
    top_k at the file's 16; without a file rclpy raises, handled in :func:`declare`)."""
    import yaml
    for owner, key, text in _COMMAND_LINE_PARAMS:
        if key != name or owner not in ("", node.get_name()):
            continue
        try:
            given = yaml.safe_load(text)
        except yaml.YAMLError:
            given = text
        if type(given) is not type(value):
            raise StartupError(f"parameter {name}: {text!r} is not "
                               f"{_TYPE_WORDS[type(value)]}")


DIAGNOSTICS_PERIOD = "diagnostics_period_s"


def diagnostics_timer(node, callback: Callable[[], None]):
    """Declare ``diagnostics_period_s`` and return the timer calling ``callback`` at it; a
    value set while the node runs (``ros2 param set``) reschedules the timer at once."""
    period = declare(node, DIAGNOSTICS_PERIOD, 1.0, "period of /diagnostics messages (s); a new "
                     "value takes effect at once", low=0.1, high=60.0)
    timer = node.create_timer(period, callback)

    def reschedule(params) -> None:
        for p in params:
            if p.name == DIAGNOSTICS_PERIOD:
                timer.timer_period_ns = int(round(float(p.value) * 1e9))
                timer.reset()

    node.add_post_set_parameters_callback(reschedule)
    return timer


def publish_node_status(node, publisher, level: int, message: str, values: dict) -> None:
    """Publish the node's ``/diagnostics`` status (name ``sportscal: <node>``), stamped now."""
    from sportscal_ros.conversions import diagnostic_array, make_status
    name = node.get_fully_qualified_name()
    status = make_status(f"sportscal: {name}", name, level, message, values)
    publisher.publish(diagnostic_array([status], stamp=node.get_clock().now().to_msg()))


_ERROR_KINDS = (
    ("too large", "too_large"),
    ("unsupported image encoding", "unsupported_encoding"),
    ("empty image", "empty_image"),
    ("image data has", "short_data"),
    ("step", "bad_step"),
    ("has no data", "empty_compressed"),
    ("cannot decode", "undecodable"),
    ("only 8-bit", "not_8bit"),
)


def classify_image_error(text: str) -> str:
    """Short skip-reason key of an ImageConversionError message."""
    for needle, kind in _ERROR_KINDS:
        if needle in text:
            return kind
    return "bad_image"


class FrameStats:
    """Counters and sliding windows of a node's frames (for ``/diagnostics``).

    ``counts``: received, published ...; ``skips``: reason -> frames dropped for it;
    latency and arrival windows cover the last ``window_s`` seconds.
    """

    def __init__(self, window_s: float = 10.0):
        self.window_s = float(window_s)
        self.counts: Counter = Counter()
        self.skips: Counter = Counter()
        self._arrivals: deque = deque()
        self._outputs: deque = deque()
        self._latency: deque = deque()
        self.last_input = None
        self.last_skip = ""
        self.started = time.monotonic()

    def _trim(self, q: deque, now: float) -> None:
        while q and now - q[0][0] > self.window_s:
            q.popleft()

    def arrived(self) -> float:
        now = time.monotonic()
        self.counts["received"] += 1
        self._arrivals.append((now, 0.0))
        self._trim(self._arrivals, now)
        self.last_input = now
        return now

    def skipped(self, reason: str) -> None:
        self.skips[reason] += 1
        self.last_skip = reason

    def output(self, t_arrival: float, key: str = "published") -> float:
        now = time.monotonic()
        self.counts[key] += 1
        ms = 1e3 * (now - t_arrival)
        self._outputs.append((now, ms))
        self._trim(self._outputs, now)
        self._latency.append((now, ms))
        self._trim(self._latency, now)
        return ms

    def processed(self, t_arrival: float) -> float:
        """A frame fully handled (whatever the outcome): its latency joins the window."""
        now = time.monotonic()
        ms = 1e3 * (now - t_arrival)
        self._latency.append((now, ms))
        self._trim(self._latency, now)
        return ms

    def rates(self) -> tuple[float, float]:
        now = time.monotonic()
        self._trim(self._arrivals, now)
        self._trim(self._outputs, now)
        span = min(self.window_s, max(1e-3, now - self.started))
        return len(self._arrivals) / span, len(self._outputs) / span

    def latency(self) -> tuple[float, float, float]:
        """p50, p95, max processing latency (ms) over the window (0 when empty)."""
        now = time.monotonic()
        self._trim(self._latency, now)
        if not self._latency:
            return 0.0, 0.0, 0.0
        a = np.array([v for _, v in self._latency])
        return float(np.percentile(a, 50)), float(np.percentile(a, 95)), float(a.max())

    def values(self) -> dict:
        rin, rout = self.rates()
        p50, p95, mx = self.latency()
        out = {k: int(v) for k, v in sorted(self.counts.items())}
        out["skipped"] = int(sum(self.skips.values()))
        out.update({f"skipped.{k}": int(v) for k, v in sorted(self.skips.items())})
        out.update({"input_rate_hz": rin, "output_rate_hz": rout, "latency_ms_p50": p50,
                    "latency_ms_p95": p95, "latency_ms_max": mx, "last_skip_reason":
                    self.last_skip, "uptime_s": time.monotonic() - self.started})
        return out


class _StopOnSignal:
    """Python SIGINT/SIGTERM handler: the first signal raises KeyboardInterrupt in the main
    thread and makes the process ignore both signals from then on.

    Installed before ``rclpy.init``, so rclpy's own handler chains to it. rclpy's handler alone
    wakes the executor *before* it shuts the context down, so the executor can see a valid
    context and wait again; with nothing else to wake it (``use_sim_time`` true and no
    ``/clock``: no timer fires) the signal was lost. The KeyboardInterrupt raised here, as
    soon as the executor's wait returns, does not depend on that race. Ignoring later signals
    (``SIG_IGN``, which Python keeps through interpreter shutdown, where it resets handlers
    of its own to the default) keeps a second Ctrl-C (the terminal's and ``ros2 launch``'s,
    both sent on one keypress) from interrupting the cleanup with a traceback or exit -2."""

    def __init__(self):
        self.received: int | None = None

    def install(self) -> None:
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self)

    def __call__(self, signum, _frame) -> None:
        self.received = signum
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, signal.SIG_IGN)
        raise KeyboardInterrupt


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())


def run_node(make_node: Callable, args: Sequence[str] | None = None,
             segment_bytes: int | None = None) -> int:
    """Create a node and spin it until SIGINT/SIGTERM; returns the exit status.

    Calls ``ensure_fastdds_profile(segment_bytes=segment_bytes)`` before ``rclpy.init``
    (``segment_bytes``: this process's shared-memory segment, for a node that publishes only
    small messages; None: the profile's). Bad ROS arguments and a
    :class:`StartupError` raised by ``make_node`` (bad parameter value, missing database ...)
    print one ``cannot start:`` line and exit 1 (the node never runs half-configured). A
    SIGINT or SIGTERM exits 0, however many arrive (see :class:`_StopOnSignal`); the shutdown
    summary goes to stderr, not to ``/rosout``, whose publisher dies with the context.
    """
    from sportscal_ros.dds_profile import ensure_fastdds_profile
    ensure_fastdds_profile(segment_bytes=segment_bytes)
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

    stop = _StopOnSignal()
    stop.install()
    argv = list(sys.argv if args is None else args)
    _COMMAND_LINE_PARAMS[:] = _command_line_params(argv)
    try:
        rclpy.init(args=argv)
    except Exception as exc:  # noqa: BLE001 - rcl refused the arguments (RCLError ...)
        return _cannot_start(f"invalid ROS arguments: {_one_line(exc)}")
    node = None
    try:
        try:
            node = make_node()
        except StartupError as exc:
            return _cannot_start(str(exc))
        # single-threaded on purpose: rclpy's MultiThreadedExecutor delivered 39 of 250
        # 0.9 MB images at 25 Hz to a depth-1 best-effort subscription (the single-threaded
        # one: 250 of 250)
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        # a SIGINT/SIGTERM that shuts the context down while spin() sets up its next wait
        # makes rclpy raise RCLError ("context is not valid"): that is a clean shutdown too
        if stop.received is None and rclpy.ok():
            raise
    finally:
        _close(node)
        rclpy.try_shutdown()
    return 0


def _cannot_start(text: str) -> int:
    print(f"sportscal: error: cannot start: {text}", file=sys.stderr, flush=True)
    return 1


def _close(node) -> None:
    """Destroy the node, then print its one-line summary (``close()``) to stderr."""
    if node is None:
        return
    name = node.get_fully_qualified_name()
    try:
        summary = node.close()
    except Exception as exc:  # noqa: BLE001 - never hide the exit status behind a cleanup error
        summary = f"(no summary: {exc!r})"
    node.destroy_node()
    if summary:
        print(f"[{name}] shutting down: {summary}", file=sys.stderr, flush=True)
