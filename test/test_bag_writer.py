"""Tests for oossim_ros.bag_writer: rosbag2-compatible MCAP bags, read back by three readers."""

from __future__ import annotations

import array
import dataclasses
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import TwistStamped, WrenchStamped
from mcap.exceptions import EndOfFile
from mcap.reader import NonSeekingReader, make_reader
from mcap_ros2.reader import read_ros2_messages
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.highlevel import AnyReader
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from oossim_ros.bag_writer import BagWriter, default_qos, message_definition

T0 = 1_700_000_000_000_000_000


def plain(x):
    """Reduce an rclpy / rosbags / mcap_ros2 message to comparable builtin values."""
    if hasattr(x, 'get_fields_and_field_types'):  # rclpy
        return {f: plain(getattr(x, f)) for f in x.get_fields_and_field_types()}
    # rosbags dataclasses / mcap_ros2 slot classes; both also list constants (upper-case
    # names, while ROS field names are lower-case) and rosbags adds __msgtype__.
    if dataclasses.is_dataclass(x):
        names = [f.name for f in dataclasses.fields(x)]
    elif hasattr(x, '__slots__') and not isinstance(x, (str, bytes)):
        names = list(x.__slots__)
    else:
        names = None
    if names is not None:
        return {f: plain(getattr(x, f)) for f in names if f.islower() and f != '__msgtype__'}
    if isinstance(x, bytes):
        return x[0] if len(x) == 1 else list(x)
    if isinstance(x, (list, tuple, np.ndarray, array.array)):
        return [plain(e) for e in x]
    if isinstance(x, np.generic):
        return x.item()
    return x


def stamp(i: int) -> Time:
    return Time(sec=1_700_000_000 + i, nanosec=123_456_789 + i)


def make_messages() -> dict[str, tuple[str, list]]:
    """topic -> (type, [messages])."""
    wrench = []
    twist = []
    joints = []
    clocks = []
    strings = []
    diags = []
    for i in range(3):
        w = WrenchStamped()
        w.header.stamp = stamp(i)
        w.header.frame_id = f'ft_sensor_{i}'
        w.wrench.force.x, w.wrench.force.y, w.wrench.force.z = 1.5 + i, -2.25, 1e-300
        w.wrench.torque.x, w.wrench.torque.y, w.wrench.torque.z = 0.1, 0.2 * i, -3.0e12
        wrench.append(w)
        t = TwistStamped()
        t.header.stamp = stamp(i)
        t.header.frame_id = 'base'
        t.twist.linear.x = 0.333333333333 * i
        t.twist.angular.z = -1.0 / 7.0
        twist.append(t)
        j = JointState()
        j.header.stamp = stamp(i)
        j.name = ['j1', 'j2', 'j3']
        j.position = [0.1 * i, -0.2, 3.141592653589793]
        j.velocity = [1.0, 2.0, 3.0 + i]
        # NB: not empty: Fast CDR pads an empty trailing double sequence by 4 bytes, which
        # rosbags 0.11.9 rejects ("CDR message size mismatch"); mcap_ros2 accepts it.
        j.effort = [9.5, -9.5, float(i)]
        joints.append(j)
        clocks.append(Clock(clock=stamp(i)))
        strings.append(String(data=f'hello {i} — ünïcode'))
        d = DiagnosticArray()
        d.header.stamp = stamp(i)
        d.status = [
            DiagnosticStatus(level=DiagnosticStatus.WARN, name='sim', message='slow',
                             hardware_id='hw0',
                             values=[KeyValue(key='rtf', value=f'{0.5 + i}'),
                                     KeyValue(key='steps', value=str(i))]),
            DiagnosticStatus(level=DiagnosticStatus.OK, name='bridge', message='', values=[]),
        ]
        diags.append(d)
    return {
        '/wrench': ('geometry_msgs/msg/WrenchStamped', wrench),
        '/cmd_vel': ('geometry_msgs/msg/TwistStamped', twist),
        '/joint_states': ('sensor_msgs/msg/JointState', joints),
        '/clock': ('rosgraph_msgs/msg/Clock', clocks),
        '/chatter': ('std_msgs/msg/String', strings),
        '/diagnostics': ('diagnostic_msgs/msg/DiagnosticArray', diags),
    }


@pytest.fixture
def bag(tmp_path: Path):
    """A closed bag with every message of make_messages(); returns (bag_dir, messages, times)."""
    msgs = make_messages()
    bag_dir = tmp_path / 'run1'
    times: dict[tuple[str, int], int] = {}
    with BagWriter(bag_dir, chunk_size=512) as w:
        assert w.bag_dir == bag_dir
        assert w.mcap_path == bag_dir / 'run1_0.mcap'
        ids = {}
        for topic, (typ, _) in msgs.items():
            qos = [default_qos(reliability='best_effort', depth=5)] if topic == '/clock' else None
            ids[topic] = w.add_topic(topic, typ, qos)
            assert w.add_topic(topic, typ) == ids[topic]  # idempotent
        k = 0
        for i in range(3):
            for topic, (_, items) in msgs.items():
                log_t = T0 + k * 1_000_000
                times[(topic, i)] = log_t
                w.write(ids[topic], serialize_message(items[i]), log_t, log_t - 500)
                k += 1
        w.add_metadata('oossim', {'scenario': 'unit', 'seed': '42'})
        assert w.message_count == 18
    w.close()  # second close is a no-op
    assert w.closed
    return bag_dir, msgs, times


def test_anyreader_dir_and_file_roundtrip(bag):
    bag_dir, msgs, times = bag
    for path in (bag_dir, bag_dir / 'run1_0.mcap'):
        with AnyReader([path]) as reader:
            assert {c.topic: c.msgtype for c in reader.connections} == {
                t: typ for t, (typ, _) in msgs.items()}
            seen: dict[str, list] = {t: [] for t in msgs}
            for conn, timestamp, raw in reader.messages():
                n = len(seen[conn.topic])
                assert timestamp == times[(conn.topic, n)]
                seen[conn.topic].append(reader.deserialize(raw, conn.msgtype))
            assert reader.message_count == 18
            for topic, (_, items) in msgs.items():
                assert [plain(m) for m in seen[topic]] == [plain(m) for m in items], topic


def test_mcap_ros2_reader_roundtrip(bag):
    bag_dir, msgs, times = bag
    got: dict[str, list] = {t: [] for t in msgs}
    for m in read_ros2_messages(str(bag_dir / 'run1_0.mcap')):
        i = len(got[m.channel.topic])
        assert m.log_time_ns == times[(m.channel.topic, i)]
        assert m.publish_time_ns == m.log_time_ns - 500
        assert m.sequence_count == i
        got[m.channel.topic].append(m.ros_msg)
    for topic, (typ, items) in msgs.items():
        assert [plain(m) for m in got[topic]] == [plain(m) for m in items], topic


def test_mcap_records(bag):
    bag_dir, msgs, _ = bag
    with open(bag_dir / 'run1_0.mcap', 'rb') as f:
        reader = make_reader(f)
        header = reader.get_header()
        assert header.profile == 'ros2'
        assert 'oossim_ros' in header.library
        summary = reader.get_summary()
        assert summary.statistics.message_count == 18
        assert set(summary.statistics.channel_message_counts.values()) == {3}
        schemas = {s.name: s for s in summary.schemas.values()}
        assert set(schemas) == {typ for typ, _ in msgs.values()}
        for s in schemas.values():
            assert s.encoding == 'ros2msg'
        text = schemas['geometry_msgs/msg/WrenchStamped'].data.decode()
        assert text.startswith('# A wrench with reference coordinate frame and timestamp')
        for dep in ('std_msgs/Header', 'builtin_interfaces/Time', 'geometry_msgs/Wrench',
                    'geometry_msgs/Vector3'):
            assert text.count(f'\nMSG: {dep}\n') == 1, dep
            assert f'{"=" * 80}\nMSG: {dep}\n' in text
        assert text.count('MSG: ') == 4
        assert text == message_definition('geometry_msgs/msg/WrenchStamped')
        for ch in summary.channels.values():
            assert ch.message_encoding == 'cdr'
            assert ch.metadata['topic_type_hash'].startswith('RIHS01_')
            qos = yaml.safe_load(ch.metadata['offered_qos_profiles'])
            assert isinstance(qos, list) and len(qos) == 1
            assert list(qos[0]) == ['history', 'depth', 'reliability', 'durability', 'deadline',
                                    'lifespan', 'liveliness', 'liveliness_lease_duration',
                                    'avoid_ros_namespace_conventions']
            want = 'best_effort' if ch.topic == '/clock' else 'reliable'
            assert qos[0]['reliability'] == want
        records = {m.name: m.metadata for m in reader.iter_metadata()}
        assert records['oossim'] == {'scenario': 'unit', 'seed': '42'}
        serialized = yaml.safe_load(records['rosbag2']['serialized_metadata'])
    on_disk = yaml.safe_load((bag_dir / 'metadata.yaml').read_text())
    assert serialized == on_disk['rosbag2_bagfile_information']


def test_metadata_yaml(bag):
    bag_dir, msgs, times = bag
    meta = yaml.safe_load((bag_dir / 'metadata.yaml').read_text())
    info = meta['rosbag2_bagfile_information']
    assert info['version'] == 9
    assert info['storage_identifier'] == 'mcap'
    assert info['message_count'] == 18
    start, end = min(times.values()), max(times.values())
    assert info['starting_time'] == {'nanoseconds_since_epoch': start}
    assert info['duration'] == {'nanoseconds': end - start}
    assert info['relative_file_paths'] == ['run1_0.mcap']
    assert info['files'] == [{'path': 'run1_0.mcap',
                              'starting_time': {'nanoseconds_since_epoch': start},
                              'duration': {'nanoseconds': end - start}, 'message_count': 18}]
    assert info['compression_format'] == '' and info['compression_mode'] == ''
    assert info['custom_data'] == {}
    assert info['ros_distro'] == 'jazzy'
    topics = {t['topic_metadata']['name']: t for t in info['topics_with_message_count']}
    assert set(topics) == set(msgs)
    for name, t in topics.items():
        md = t['topic_metadata']
        assert t['message_count'] == 3
        assert md['type'] == msgs[name][0]
        assert md['serialization_format'] == 'cdr'
        assert md['type_description_hash'].startswith('RIHS01_')
        qos = md['offered_qos_profiles']  # v9: a YAML list (not a string as in v4..v8)
        assert isinstance(qos, list) and qos[0]['history'] == 'keep_last'
        assert qos[0]['deadline'] == {'sec': 9223372036, 'nsec': 854775807}
    assert topics['/clock']['topic_metadata']['offered_qos_profiles'][0]['depth'] == 5
    assert topics['/wrench']['topic_metadata']['offered_qos_profiles'][0]['depth'] == 10


def test_existing_bag_dir_raises(tmp_path: Path):
    target = tmp_path / 'exists'
    target.mkdir()
    with pytest.raises(FileExistsError, match='exists'):
        BagWriter(target)
    assert list(target.iterdir()) == []


def test_write_after_close_and_unknown_channel(tmp_path: Path):
    w = BagWriter(tmp_path / 'b', compression='none')
    with pytest.raises(KeyError):
        w.write(99, b'', 0, 0)
    w.close()
    with pytest.raises(ValueError):
        w.add_topic('/x', 'std_msgs/msg/String')
    with AnyReader([tmp_path / 'b']) as reader:  # an empty bag is still valid
        assert reader.message_count == 0


def test_close_from_signal_handler_mid_write(tmp_path: Path):
    """A SIGALRM handler calling close() while write() runs must leave a valid bag."""
    w = BagWriter(tmp_path / 'sig', chunk_size=4096, compression='lz4')
    cid = w.add_topic('/chatter', 'std_msgs/msg/String')
    data = serialize_message(String(data='x' * 100))
    old = signal.signal(signal.SIGALRM, lambda *_: w.close())
    try:
        signal.setitimer(signal.ITIMER_REAL, 0.05)
        deadline = time.monotonic() + 10
        n = 0
        while not w.closed and time.monotonic() < deadline:
            try:
                w.write(cid, data, T0 + n, T0 + n)
                n += 1
            except ValueError:  # closed between the check and the call
                break
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
    assert w.closed and n > 0
    with AnyReader([tmp_path / 'sig']) as reader:
        assert reader.message_count == w.message_count == n
        assert sum(1 for _ in reader.messages()) == n


def test_sigkill_leaves_readable_prefix(tmp_path: Path):
    bag_dir = tmp_path / 'killed'
    script = textwrap.dedent(f"""
        import os, signal, sys, time
        from rclpy.serialization import serialize_message
        from std_msgs.msg import String
        from oossim_ros.bag_writer import BagWriter
        w = BagWriter({str(bag_dir)!r}, flush_interval_s=0.05)
        cid = w.add_topic('/chatter', 'std_msgs/msg/String')
        n = 0
        def put():
            global n
            w.write(cid, serialize_message(String(data=str(n))), {T0} + n, {T0} + n)
            n += 1
        t_end = time.monotonic() + 0.5
        while time.monotonic() < t_end:
            put()
            time.sleep(0.001)
        time.sleep(0.2)
        put()  # more than flush_interval since the last flush: this write flushes
        flushed = n
        for _ in range(5):
            put()  # these stay in the open chunk
        print(flushed, n, flush=True)
        os.kill(os.getpid(), signal.SIGKILL)
    """)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(Path(__file__).resolve().parents[1]), os.environ.get('PYTHONPATH', '')]))
    proc = subprocess.run([sys.executable, '-c', script], capture_output=True, text=True,
                          env=env, timeout=60)
    assert proc.returncode == -signal.SIGKILL, proc.stderr
    flushed, total = map(int, proc.stdout.split())
    assert flushed > 50
    assert not (bag_dir / 'metadata.yaml').exists()

    got = []
    with open(bag_dir / 'killed_0.mcap', 'rb') as f:
        reader = NonSeekingReader(f)
        try:
            for _schema, channel, message in reader.iter_messages(log_time_order=False):
                assert channel.topic == '/chatter'
                got.append(message)
        except EndOfFile:  # no DataEnd/footer: the stream just stops
            pass
    assert flushed <= len(got) <= total
    for i, m in enumerate(got):
        assert m.log_time == T0 + i and m.sequence == i
        assert deserialize_message(m.data, String).data == str(i)
