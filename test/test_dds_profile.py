"""sportscal_ros.dds_profile and config/fastdds_shm.xml."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
import xml.etree.ElementTree as ET

import pytest

from sportscal_ros import dds_profile
from sportscal_ros.dds_profile import ensure_fastdds_profile, packaged_profile_path

NS = {'f': 'http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles'}
VARS = ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE')


def test_packaged_profile_is_the_source_tree_file(repo_root):
    assert packaged_profile_path() == str(repo_root / 'config' / 'fastdds_shm.xml')


def test_sets_both_variables_when_unset(repo_root, tmp_path):
    env = {'PATH': '/usr/bin'}
    path = ensure_fastdds_profile(env, cwd=tmp_path)
    assert path == str(repo_root / 'config' / 'fastdds_shm.xml')
    assert env['FASTRTPS_DEFAULT_PROFILES_FILE'] == path
    assert env['FASTDDS_DEFAULT_PROFILES_FILE'] == path
    assert env['PATH'] == '/usr/bin'


@pytest.mark.parametrize('var', VARS)
def test_respects_a_user_profile(var, tmp_path):
    env = {var: '/etc/my_profile.xml'}
    assert ensure_fastdds_profile(env, cwd=tmp_path) == '/etc/my_profile.xml'
    assert env == {var: '/etc/my_profile.xml'}  # the other variable is not added either


def test_empty_variable_counts_as_unset(tmp_path):
    env = {'FASTRTPS_DEFAULT_PROFILES_FILE': ''}
    path = ensure_fastdds_profile(env, cwd=tmp_path)
    assert path and env['FASTRTPS_DEFAULT_PROFILES_FILE'] == path


@pytest.mark.parametrize('name', dds_profile.CWD_PROFILE_FILES)
def test_respects_a_profile_in_the_working_directory(name, tmp_path):
    (tmp_path / name).write_text('<dds/>')
    env = {}
    assert ensure_fastdds_profile(env, cwd=tmp_path) == str(tmp_path / name)
    assert env == {}


def test_missing_profile_leaves_environment_alone(monkeypatch, tmp_path):
    monkeypatch.setattr(dds_profile, '_candidate_paths', lambda: iter([tmp_path / 'nope.xml']))
    env = {}
    assert ensure_fastdds_profile(env, cwd=tmp_path) is None
    assert env == {}


def test_defaults_to_os_environ(monkeypatch, tmp_path):
    for var in VARS:
        monkeypatch.delenv(var, raising=False)
    monkeypatch.chdir(tmp_path)
    import os
    path = ensure_fastdds_profile()
    assert os.environ['FASTRTPS_DEFAULT_PROFILES_FILE'] == path  # monkeypatch restores it


def test_profile_content(repo_root):
    root = ET.parse(repo_root / 'config' / 'fastdds_shm.xml').getroot()
    transports = {t.findtext('f:transport_id', namespaces=NS): t
                  for t in root.iterfind('.//f:transport_descriptor', NS)}
    shm = [t for t in transports.values() if t.findtext('f:type', namespaces=NS) == 'SHM']
    udp = [t for t in transports.values() if t.findtext('f:type', namespaces=NS) == 'UDPv4']
    assert len(shm) == 1 and len(udp) == 1
    assert int(shm[0].findtext('f:segment_size', namespaces=NS)) == 128 * 1024 * 1024
    assert int(shm[0].findtext('f:port_queue_capacity', namespaces=NS)) == 1024
    participants = root.findall('.//f:participant', NS)
    defaults = [p for p in participants if p.get('is_default_profile') == 'true']
    assert len(defaults) == 1
    rtps = defaults[0].find('f:rtps', NS)
    assert rtps.findtext('f:useBuiltinTransports', namespaces=NS) == 'false'
    used = [e.text for e in rtps.iterfind('f:userTransports/f:transport_id', NS)]
    assert sorted(used) == sorted(transports)


# A publisher and a subscriber in two processes, both through ensure_fastdds_profile().
_NODE = textwrap.dedent('''
    import json, os, sys, time
    from sportscal_ros.dds_profile import ensure_fastdds_profile
    profile = ensure_fastdds_profile()
    import numpy as np
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import Image
    from sportscal_ros.image_conversion import array_to_image, image_to_array

    def shm_segments():
        sizes = {}
        with open('/proc/self/maps') as maps:
            for line in maps:
                path = line.split()[-1]
                if path.startswith('/dev/shm/fastrtps_') and os.path.exists(path):
                    sizes[path] = os.path.getsize(path)
        return sorted(sizes.values())

    role, count = sys.argv[1], int(sys.argv[2])
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    rclpy.init()
    node = rclpy.create_node('dds_profile_' + role)
    deadline = time.monotonic() + 30
    if role == 'sub':
        got = []
        node.create_subscription(Image, 'image', lambda m: got.append(
            (m.header.frame_id, int(image_to_array(m)[0, 0, 0]), time.time())), qos)
        print('READY', flush=True)
        while len(got) < count and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.1)
        lat = [t - float(f) for f, _, t in got]
        print(json.dumps({'profile': profile, 'received': len(got), 'shm': shm_segments(),
                          'values': [v for _, v, _ in got],
                          'median_latency_ms': 1e3 * sorted(lat)[len(lat) // 2] if lat else None}))
    else:
        pub = node.create_publisher(Image, 'image', qos)
        while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.05)
        frame = np.zeros((720, 1280, 3), np.uint8)
        for i in range(count):
            frame[0, 0, 0] = i
            msg = array_to_image(frame, 'bgr8')
            msg.header.frame_id = repr(time.time())
            pub.publish(msg)
            time.sleep(1 / 30)
        time.sleep(1.0)
        print(json.dumps({'profile': profile, 'shm': shm_segments()}))
    node.destroy_node()
    rclpy.shutdown()
''')


def test_large_frames_cross_processes_with_the_profile(ros_env, repo_root):
    """30 frames of 1280x720 bgr8 from one process to another, the profile loaded by both."""
    count = 30
    for var in VARS:
        ros_env.pop(var, None)
    ros_env['PYTHONPATH'] = str(repo_root)
    cmd = [sys.executable, '-c', _NODE]
    sub = subprocess.Popen(cmd + ['sub', str(count)], env=ros_env, cwd=repo_root,
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert sub.stdout.readline().strip() == 'READY', sub.stderr.read()
        pub = subprocess.run(cmd + ['pub', str(count)], env=ros_env, cwd=repo_root,
                             capture_output=True, text=True, timeout=60)
        assert pub.returncode == 0, pub.stderr
        sub_out, sub_err = sub.communicate(timeout=40)
    finally:
        if sub.poll() is None:
            sub.kill()
            sub.wait()
    assert sub.returncode == 0, sub_err
    for err in (pub.stderr, sub_err):
        assert 'XMLPARSER' not in err, err  # Fast DDS could not read the profile
    result = json.loads(sub_out.strip().splitlines()[-1])
    sent = json.loads(pub.stdout.strip().splitlines()[-1])
    expected = str(repo_root / 'config' / 'fastdds_shm.xml')
    assert result['profile'] == sent['profile'] == expected
    # The 128 MiB SHM segment of the profile is mapped (Fast DDS' default is 0.5 MiB).
    assert max(sent['shm']) >= 128 * 1024 * 1024, sent['shm']
    assert result['received'] == count, result
    assert result['values'] == list(range(count))


def test_a_process_can_hold_a_smaller_segment(repo_root, tmp_path):
    """segment_bytes: a copy of the packaged profile with that SHM segment, also where the
    environment names the packaged profile (as bringup and the launch file set it); a user's
    own profile is left alone."""
    small = 32 * 1024 * 1024
    packaged = str(repo_root / 'config' / 'fastdds_shm.xml')
    for env in ({}, {VARS[0]: packaged}):
        path = ensure_fastdds_profile(env, cwd=tmp_path, segment_bytes=small)
        assert path != packaged and all(env[v] == path for v in VARS)
        assert dds_profile.largest_message_bytes(path) == small - dds_profile.SEGMENT_MARGIN_BYTES
        ours, theirs = (ET.parse(p).getroot() for p in (packaged, path))
        for root in (ours, theirs):
            for size in root.iter(f"{{{NS['f']}}}segment_size"):
                size.text = '0'
        assert ET.tostring(ours) == ET.tostring(theirs)  # nothing else differs
    env = {VARS[0]: '/etc/my_profile.xml'}
    assert ensure_fastdds_profile(env, cwd=tmp_path, segment_bytes=small) == '/etc/my_profile.xml'
    assert env == {VARS[0]: '/etc/my_profile.xml'}


def test_an_unwritable_folder_falls_back_to_the_packaged_profile(monkeypatch, tmp_path,
                                                                 capsys):
    def refuse(*_args, **_kwargs):
        raise PermissionError('read-only')
    monkeypatch.setattr(dds_profile, 'profile_with_segment', refuse)
    env = {}
    path = ensure_fastdds_profile(env, cwd=tmp_path, segment_bytes=1 << 25)
    assert path == packaged_profile_path() and env[VARS[0]] == path
    assert 'cannot write a profile' in capsys.readouterr().err
