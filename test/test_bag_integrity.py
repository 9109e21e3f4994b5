"""Bag integrity: checksums that find every flipped byte, playback past a corrupt chunk,
killed recordings that `reindex` repairs, and metadata.yaml that is not text."""
from __future__ import annotations

import json
import shutil
import signal
import subprocess
import threading
import time

import numpy as np
import pytest

from ros_helpers import Proc, RosProbe, console

FPS = 25
STEP_NS = 1_000_000_000 // FPS
T0_NS = 1_000_000_000


def _bag_cli(*args, env=None, timeout=120):
    return subprocess.run(console("sportscal-bag") + list(args), capture_output=True, text=True,
                          timeout=timeout, env=env)


def _frame(k: int, size: int = 8000):
    from sensor_msgs.msg import CompressedImage
    m = CompressedImage()
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(T0_NS + k * STEP_NS, 1_000_000_000)
    m.header.frame_id = "camera"
    m.format = "jpeg"
    m.data = np.random.default_rng(k).bytes(size)  # incompressible, as JPEG is
    return m


def _pose(k: int):
    from geometry_msgs.msg import PoseStamped
    m = PoseStamped()
    m.header.frame_id = "field"
    m.pose.position.x = float(k)
    m.pose.orientation.w = 1.0
    return m


def _write_bag(path, n: int = 60):
    """n frames at 25 fps (+ a pose each): chunks of 0.5 s, so n / 12.5 chunks."""
    from sportscal_ros.bag.store import BagWriter
    with BagWriter(path) as w:
        for k in range(n):
            t = T0_NS + k * STEP_NS
            w.write_msg("/camera/image/compressed", t, _frame(k))
            w.write_msg("/p", t, _pose(k))
    return path


def _chunk_indexes(bag):
    from sportscal_ros.bag.store import BagReader
    with BagReader(bag) as r:
        return sorted(r.files[0].summary.chunk_indexes, key=lambda c: c.chunk_start_offset)


def _pose_indexes(bag, topic: str = "/p") -> list[int]:
    from rclpy.serialization import deserialize_message

    from sportscal_ros.bag.store import BagReader
    from geometry_msgs.msg import PoseStamped
    with BagReader(bag) as r:
        return [int(deserialize_message(m.data, PoseStamped).pose.position.x)
                for m in r.messages([topic])]


def _corrupt(mcap, offset: int, rng=None) -> None:
    data = bytearray(mcap.read_bytes())
    data[offset] ^= int(rng.integers(1, 256)) if rng is not None else 0x5A
    mcap.write_bytes(bytes(data))


# --------------------------------------------------------------------------- checksums


def test_writer_stores_chunk_data_and_summary_crcs(tmp_path):
    from mcap.reader import make_reader

    from sportscal_ros.bag.store import CHUNK_MAX_S, BagReader
    bag = _write_bag(tmp_path / "bag", n=60)
    indexes = _chunk_indexes(bag)
    assert len(indexes) >= 4
    for c in indexes:  # time-bounded chunks
        assert c.message_end_time - c.message_start_time < CHUNK_MAX_S * 1e9
    with BagReader(bag) as r:
        f = r.files[0]
        assert f.summary is not None and f.data_section_problem() is None
        assert len(list(r.messages())) == 120 and f.chunk_crcs is True
        assert r.error is None
    # the same bag through the mcap library with CRC validation
    with open(next(bag.glob("*.mcap")), "rb") as fh:
        assert sum(1 for _ in make_reader(fh, validate_crcs=True).iter_messages()) == 120


def test_info_check_flags_every_flipped_byte(tmp_path):
    """200 bags, each with one random byte of a random chunk record flipped: all 200 flagged,
    and the report names the chunk (its byte offset and time range)."""
    from sportscal_ros.bag.info import bag_info
    base = _write_bag(tmp_path / "base", n=40)
    mcap = next(base.glob("*.mcap"))
    original = mcap.read_bytes()
    indexes = _chunk_indexes(base)
    rng = np.random.default_rng(18)
    work = tmp_path / "work"
    shutil.copytree(base, work)
    target = work / mcap.name
    flagged, named = 0, 0
    t0 = time.perf_counter()
    trials = 200
    for _ in range(trials):
        chunk = indexes[rng.integers(len(indexes))]
        offset = int(chunk.chunk_start_offset + rng.integers(chunk.chunk_length))
        data = bytearray(original)
        data[offset] ^= int(rng.integers(1, 256))
        target.write_bytes(bytes(data))
        info = bag_info(work, check=True)
        flagged += info["error"] is not None
        named += any(f"chunk at byte {chunk.chunk_start_offset} " in p for p in info["problems"])
    ms = (time.perf_counter() - t0) / trials * 1e3
    print(f"\ninfo --check flagged {flagged} of {trials} bags with one flipped byte in a "
          f"random chunk ({named} named the chunk; {len(indexes)} chunks a bag, {ms:.0f} ms "
          "a check)")
    assert flagged == trials and named == trials
    target.write_bytes(original)
    assert bag_info(work, check=True)["error"] is None


def test_info_check_names_a_message_whose_cdr_is_broken(tmp_path):
    """A message whose CDR does not deserialise (written so: its chunk CRC is right) is
    named by topic, index and time; the command exits 1."""
    from sportscal_ros.bag.store import BagWriter
    bag = tmp_path / "bag"
    with BagWriter(bag) as w:
        w.write_msg("/p", T0_NS, _pose(0))
        w.write("/p", T0_NS + STEP_NS, b"\x00\x01\x00\x00" + b"\x01" * 7)  # cut short
    proc = _bag_cli("info", str(bag), "--check", "--json")
    assert proc.returncode == 1, proc.stderr
    info = json.loads(proc.stdout)
    assert any("message 1 on /p at 1.040000000 s does not deserialise as "
               "geometry_msgs/msg/PoseStamped" in p for p in info["problems"]), info["problems"]


# --------------------------------------------------------------------------- playback


def test_a_corrupt_chunk_is_skipped_and_the_rest_is_read(tmp_path):
    """Reading (BagReader, info --check) skips a corrupt chunk in the middle, says which time
    range it held, and delivers every message of the other chunks; also in a bag whose
    summary is gone (read record by record)."""
    bag = _write_bag(tmp_path / "bag", n=60)
    indexes = _chunk_indexes(bag)
    bad = indexes[len(indexes) // 2]
    mcap = next(bag.glob("*.mcap"))
    _corrupt(mcap, bad.chunk_start_offset + bad.chunk_length // 2)
    lost = {k for k in range(60) if bad.message_start_time <= T0_NS + k * STEP_NS
            <= bad.message_end_time}
    assert 0 < len(lost) < 20
    assert _pose_indexes(bag) == [k for k in range(60) if k not in lost]
    proc = _bag_cli("info", str(bag), "--check", "--json")
    info = json.loads(proc.stdout)
    assert proc.returncode == 1
    reads = {t["name"]: t["read"] for t in info["topics"]}
    assert reads == {"/camera/image/compressed": 60 - len(lost), "/p": 60 - len(lost)}
    span = (f"messages {bad.message_start_time // 10**9}.{bad.message_start_time % 10**9:09d}"
            f" s .. {bad.message_end_time // 10**9}.{bad.message_end_time % 10**9:09d} s")
    assert any(span in p and "skipped" in p for p in info["problems"]), info["problems"]

    # the same bag without its summary and footer: scanned, the bad chunk skipped
    data = mcap.read_bytes()
    summary_start = indexes[-1].chunk_start_offset + indexes[-1].chunk_length
    mcap.write_bytes(data[:summary_start + 200])
    assert _pose_indexes(bag) == [k for k in range(60) if k not in lost]


def test_play_survives_a_corrupt_chunk(ros_env, tmp_path):
    from geometry_msgs.msg import PoseStamped
    bag = _write_bag(tmp_path / "bag", n=60)
    indexes = _chunk_indexes(bag)
    bad = indexes[len(indexes) // 2]
    _corrupt(next(bag.glob("*.mcap")), bad.chunk_start_offset + bad.chunk_length // 2)
    want = _pose_indexes(bag)
    assert len(want) < 60
    probe = RosProbe(ros_env)
    try:
        got = probe.collect(PoseStamped, "/p")
        play = Proc(console("sportscal-bag") + ["play", str(bag), "--rate", "4", "--topics",
                                                "/p", "--wait-subscribers", "20"],
                    ros_env, tmp_path / "play.log")
        assert play.wait(60) == 1, play.output()
        probe.wait_for(lambda: len(got) >= len(want), 5)
    finally:
        probe.close()
    assert [int(m.pose.position.x) for _, m in got] == want
    out = play.output()
    assert f"warning: {bag}" in out and "skipped" in out and f"published {len(want)}" in out
    print(f"\nplay delivered {len(got)} of {len(want)} messages outside the corrupt chunk "
          f"({60 - len(want)} in it)")


def test_a_killed_recording_with_a_corrupt_first_chunk_keeps_the_others(tmp_path):
    """The first chunk of a file without summary also holds the channel definitions; with it
    damaged, the recording's metadata.yaml snapshot names the channels of the later chunks."""
    from sportscal_ros.bag.store import BagReader, BagWriter
    live = tmp_path / "live"
    writer = BagWriter(live)
    for k in range(40):
        t = T0_NS + k * STEP_NS
        writer.write_msg("/camera/image/compressed", t, _frame(k))
        writer.write_msg("/p", t, _pose(k))
    writer.flush()
    killed = tmp_path / "killed"
    shutil.copytree(live, killed)  # the files as a SIGKILL would leave them
    writer.close()
    mcap = next(killed.glob("*.mcap"))
    first = _chunk_indexes(live)[0]
    _corrupt(mcap, first.chunk_start_offset + first.chunk_length // 2)
    lost = {k for k in range(40) if T0_NS + k * STEP_NS <= first.message_end_time}
    assert _pose_indexes(killed) == [k for k in range(40) if k not in lost]
    with BagReader(killed) as r:
        assert r.tolerant and r.topics["/camera/image/compressed"].count == 40 - len(lost)
        assert r.topics["/p"].msgtype == "geometry_msgs/msg/PoseStamped"
        assert any("skipped" in p for p in r.problems)


# --------------------------------------------------------------------------- metadata.yaml


def test_binary_metadata_yaml_falls_back_to_the_mcap(tmp_path):
    bag = _write_bag(tmp_path / "bag", n=10)
    (bag / "metadata.yaml").write_bytes(b"\xff\xfe\x00\x81garbage\x00" * 10)
    proc = _bag_cli("info", str(bag), "--json")
    assert proc.returncode == 1, proc.stderr
    info = json.loads(proc.stdout)
    assert info["messages"] == 20 and "not UTF-8" in info["error"]
    assert "the MCAP alone is read" in info["error"]


# --------------------------------------------------------------------------- killed recording


def _snapshot_count(bag) -> int:
    """Messages the recording's metadata.yaml snapshot counts (0 before its first chunk)."""
    import yaml
    try:
        meta = yaml.safe_load((bag / "metadata.yaml").read_text())
        return int(meta["rosbag2_bagfile_information"]["message_count"])
    except (OSError, yaml.YAMLError, KeyError, TypeError):
        return 0


def _publish_frames(pubs: list, sent: list, stop: threading.Event) -> None:
    """Frames k = 0, 1, ... at 25 fps on the newest publisher of ``pubs``; ``sent[k]`` is the
    monotonic time frame k was published. A late frame is not made up for with a burst: the
    stream stays at most 25 fps however the thread is scheduled."""
    k = 0
    due = time.monotonic()
    while not stop.is_set():
        if pubs:
            pubs[-1].publish(_pose(k))
            sent.append(time.monotonic())
            k += 1
        due = max(due + 1 / FPS, time.monotonic())
        time.sleep(max(0.0, due - time.monotonic()))


@pytest.mark.parametrize("trials", [20])
def test_killed_recorder_loses_at_most_a_second(ros_env, tmp_path, trials):
    """Record 25 fps, SIGKILL the recorder at a random moment once the recording is under way
    (its first chunk written), `reindex`: the bag opens in rosbags' AnyReader and mcap's
    reader, holds every frame from its first one on, and lacks at most 1 s of what was
    published before the kill. Each trial has its own topic (a
    killed subscriber stays matched until its DDS lease runs out)."""
    from mcap.reader import make_reader
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    from geometry_msgs.msg import PoseStamped

    from sportscal_ros.bag.reindex import reindex
    rng = np.random.default_rng(3)
    probe = RosProbe(ros_env)
    stop = threading.Event()
    sent: list[float] = []
    pubs: list = []
    losses = []
    thread = threading.Thread(target=_publish_frames, args=(pubs, sent, stop), daemon=True)
    thread.start()
    try:
        for trial in range(trials):
            topic, bag = f"/p{trial}", tmp_path / f"rec{trial}"
            pub = probe.publisher(PoseStamped, topic)
            rec = Proc(console("sportscal-bag") + ["record", topic, "-o", str(bag)], ros_env,
                       tmp_path / f"rec{trial}.log")
            assert probe.wait_for(lambda: pub.get_subscription_count() >= 1, 30, (rec,)), \
                rec.output()
            pubs.append(pub)
            # the recording is under way once its first chunk is in the file (on a loaded
            # machine the recorder may take a while to receive its first frame)
            assert probe.wait_for(lambda: _snapshot_count(bag) > 0, 30, (rec,)), rec.output()
            time.sleep(float(rng.uniform(0.3, 3.0)))
            n_sent = len(sent)
            rec.p.send_signal(signal.SIGKILL)
            assert rec.wait(10) == -signal.SIGKILL
            assert (bag / "metadata.yaml").is_file()
            if trial == 0:  # the command once, the function after (saves a start-up each)
                proc = _bag_cli("reindex", str(bag))
                assert proc.returncode == 0, proc.stderr
            else:
                assert reindex(bag, log=lambda _: None) == 0
            got = _pose_indexes(bag, topic)
            assert got and got == list(range(got[0], got[-1] + 1)), got
            # seconds of the stream lost: from the last frame kept to the last one published
            losses.append(sent[n_sent - 1] - sent[got[-1]])
            with open(next(bag.glob("*.mcap")), "rb") as fh:
                assert sum(1 for _ in make_reader(fh, validate_crcs=True)
                           .iter_messages()) == len(got)
            with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as r:
                assert sum(1 for _ in r.messages()) == len(got)
    finally:
        stop.set()
        thread.join(2)
        probe.close()
    print(f"\nSIGKILL during recording at 25 fps, {trials} trials: lost "
          f"{min(losses):.2f} .. {max(losses):.2f} s (median {np.median(losses):.2f} s) of "
          "what was published before the kill")
    assert max(losses) <= 1.0, losses
