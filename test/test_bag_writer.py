"""Tests for oossim_ros.wire.bag_writer: rosbag2-compatible MCAP bags, read back by three readers."""

from __future__ import annotations

import array
import dataclasses
import os
import signal
import struct
import subprocess
import sys
import textwrap
import time
import zlib
from pathlib import Path

import numpy as np
import pytest
import yaml
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import TwistStamped, Vector3Stamped, WrenchStamped
from mcap.exceptions import EndOfFile
from mcap.reader import NonSeekingReader, make_reader
from mcap_ros2.reader import read_ros2_messages
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.highlevel import AnyReader
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from oossim_ros.wire.bag_writer import BagWriter, default_qos, message_definition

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


@pytest.mark.graph
def test_sigkill_leaves_readable_prefix(tmp_path: Path):
    bag_dir = tmp_path / 'killed'
    script = textwrap.dedent(f"""
        import os, signal, sys, time
        from rclpy.serialization import serialize_message
        from std_msgs.msg import String
        from oossim_ros.wire.bag_writer import BagWriter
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


# -- the MCAP layout written by BagWriter itself ------------------------------------------------
def _decompress(compression: str, data: bytes) -> bytes:
    if compression == 'zstd':
        import zstandard
        return zstandard.ZstdDecompressor().decompress(data)
    if compression == 'lz4':
        import lz4.frame
        return lz4.frame.decompress(data)
    assert compression == ''
    return bytes(data)


def _top_records(data: bytes, complete: bool = True) -> list[tuple[int, int, int]]:
    """(offset, opcode, record length) of the top-level records after the magic."""
    assert data[:8] == b'\x89MCAP0\r\n'
    out, pos = [], 8
    while pos + 9 <= len(data):
        op, ln = struct.unpack_from('<BQ', data, pos)
        if pos + 9 + ln > len(data):
            break
        out.append((pos, op, ln))
        pos += 9 + ln
        if op == 0x02:
            break
    if complete:
        assert out[-1][1] == 0x02 and data[pos:] == b'\x89MCAP0\r\n'
    return out


def _string(buf, p: int) -> tuple[str, int]:
    (n,) = struct.unpack_from('<I', buf, p)
    return bytes(buf[p + 4:p + 4 + n]).decode(), p + 4 + n


def check_structure(mcap: Path) -> list[dict]:
    """Every invariant of the chunks, message indexes, chunk indexes, statistics and summary
    (offsets, lengths, CRCs, time ranges, counts) checked byte by byte; returns the chunks:
    [{'start', 'end', 'size', 'messages': [(offset, channel, sequence, log_time)]}]."""
    data = mcap.read_bytes()
    recs = _top_records(data)
    chunks: list[dict] = []
    for i, (pos, op, ln) in enumerate(recs):
        if op != 0x06:
            continue
        body = pos + 9
        start, end, usize, crc = struct.unpack_from('<QQQI', data, body)
        compression, p = _string(data, body + 28)
        (clen,) = struct.unpack_from('<Q', data, p)
        assert p + 8 + clen == body + ln
        raw = _decompress(compression, data[p + 8:p + 8 + clen])
        assert len(raw) == usize and zlib.crc32(raw) == crc
        msgs, q = [], 0
        while q < len(raw):
            rop, rln = struct.unpack_from('<BQ', raw, q)
            assert rop == 0x05           # only messages inside the chunks
            cid, seq, log, _pub = struct.unpack_from('<HIQQ', raw, q + 9)
            msgs.append((q, cid, seq, log))
            q += 9 + rln
        assert q == len(raw) and msgs
        assert start == min(m[3] for m in msgs) and end == max(m[3] for m in msgs)
        # the message indexes right after the chunk: one per channel present, id order
        want: dict[int, list] = {}
        for off, cid, _seq, log in msgs:
            want.setdefault(cid, []).extend((log, off))
        got, mi_offsets, j = {}, {}, i + 1
        while j < len(recs) and recs[j][1] == 0x07:
            mpos, _, mln = recs[j]
            cid, alen = struct.unpack_from('<HI', data, mpos + 9)
            assert 6 + alen == mln
            got[cid] = list(struct.unpack_from(f'<{alen // 8}Q', data, mpos + 15))
            mi_offsets[cid] = mpos
            j += 1
        assert list(got) == sorted(want) and got == want
        mi_end = recs[j][0] if j < len(recs) else len(data)
        chunks.append(dict(pos=pos, length=9 + ln, start=start, end=end, size=usize,
                           compression=compression, compressed=clen, messages=msgs,
                           mi_offsets=mi_offsets, mi_length=mi_end - (pos + 9 + ln)))
    # summary: footer, CRC, summary offsets, chunk indexes, statistics
    fpos, fop, _ = recs[-1]
    assert fop == 0x02
    summary_start, offsets_start, summary_crc = struct.unpack_from('<QQI', data, fpos + 9)
    assert zlib.crc32(data[summary_start:fpos + 9 + 16]) == summary_crc
    assert recs[[r[0] for r in recs].index(summary_start) - 1][1] == 0x0F   # Data End
    summary = [r for r in recs if summary_start <= r[0] < fpos]
    groups = [r for r in summary if r[0] >= offsets_start]
    assert groups and all(r[1] == 0x0E for r in groups)
    for gpos, _, _ in groups:
        gop, gstart, glen = struct.unpack_from('<BQQ', data, gpos + 9)
        members = [r for r in summary if gstart <= r[0] < gstart + glen]
        assert members and all(r[1] == gop for r in members)
        assert members[-1][0] + 9 + members[-1][2] == gstart + glen
    indexes = [r for r in summary if r[1] == 0x08]
    assert len(indexes) == len(chunks)
    for (ipos, _, iln), ck in zip(indexes, chunks):
        b = ipos + 9
        start, end, cpos, clen, mlen = struct.unpack_from('<QQQQI', data, b)
        assert (start, end, cpos, clen) == (ck['start'], ck['end'], ck['pos'], ck['length'])
        offs = dict(struct.iter_unpack('<HQ', data[b + 36:b + 36 + mlen]))
        assert offs == ck['mi_offsets']
        (mi_len,) = struct.unpack_from('<Q', data, b + 36 + mlen)
        assert mi_len == ck['mi_length']
        compression, p = _string(data, b + 44 + mlen)
        assert compression == ck['compression']
        assert struct.unpack_from('<QQ', data, p) == (ck['compressed'], ck['size'])
        assert p + 16 == b + iln
    (spos, _, _), = [r for r in summary if r[1] == 0x0B]
    n, _schemas, _channels, _att, _meta, n_chunks, t0, t1 = struct.unpack_from(
        '<QHIIIIQQ', data, spos + 9)
    all_msgs = [m for ck in chunks for m in ck['messages']]
    assert n == len(all_msgs) and n_chunks == len(chunks)
    assert (t0, t1) == ((min(m[3] for m in all_msgs), max(m[3] for m in all_msgs))
                        if all_msgs else (0, 0))
    # sequence numbers: 0, 1, 2, ... per channel in file order
    seqs: dict[int, int] = {}
    for _off, cid, seq, _log in all_msgs:
        assert seq == seqs.get(cid, 0)
        seqs[cid] = seq + 1
    return chunks


_TYPES = ['std_msgs/msg/String', 'geometry_msgs/msg/Vector3Stamped',
          'geometry_msgs/msg/WrenchStamped', 'sensor_msgs/msg/JointState',
          'rosgraph_msgs/msg/Clock', 'geometry_msgs/msg/TwistStamped']


def _random_message(rng, typ: str, topic: str):
    if typ == 'std_msgs/msg/String':
        return String(data='ü' * int(rng.integers(0, 5)) + 'x' * int(rng.integers(0, 300)))
    if typ == 'geometry_msgs/msg/Vector3Stamped':
        m = Vector3Stamped()
        m.vector.x, m.vector.y, m.vector.z = (float(v) for v in rng.standard_normal(3))
    elif typ == 'geometry_msgs/msg/WrenchStamped':
        m = WrenchStamped()
        m.wrench.force.x, m.wrench.torque.z = (float(v) for v in rng.standard_normal(2))
    elif typ == 'geometry_msgs/msg/TwistStamped':
        m = TwistStamped()
        m.twist.linear.y, m.twist.angular.x = (float(v) for v in rng.standard_normal(2))
    elif typ == 'sensor_msgs/msg/JointState':
        k = int(rng.integers(1, 7))
        m = JointState(name=[f'j{i}' for i in range(k)],
                       position=rng.standard_normal(k).tolist(),
                       velocity=rng.standard_normal(k).tolist(),
                       effort=rng.standard_normal(k).tolist())
    else:
        return Clock(clock=stamp(int(rng.integers(0, 1000))))
    m.header.stamp = stamp(int(rng.integers(0, 1000)))
    m.header.frame_id = 'frame' + topic[-2:]       # one frame_id per topic
    return m


@pytest.mark.parametrize('compression', ['zstd', 'lz4', 'none'])
def test_many_chunks_and_channels_read_back_identically(tmp_path, compression):
    """24 channels (one never written), ~90 chunks, log times out of order: every reader
    returns exactly what was written."""
    from oossim_ros.wire.bag_reader import FIXED_LAYOUT, read_bag
    rng = np.random.default_rng(11)
    bag_dir = tmp_path / 'many'
    topics = {f'/c{i:02d}': _TYPES[i % len(_TYPES)] for i in range(24)}
    truth = []   # (topic, sequence, log, publish, data, message), in write order
    seq: dict[str, int] = {}
    with BagWriter(bag_dir, chunk_size=4096, compression=compression,
                   flush_interval_s=1e9) as w:
        ids = {t: w.add_topic(t, typ) for t, typ in topics.items()}
        w.add_metadata('oossim', {'scenario': 'many'})
        weights = rng.uniform(0.2, 3, 23)
        for k in range(3000):
            topic = f'/c{int(rng.choice(23, p=weights / weights.sum())):02d}'
            msg = _random_message(rng, topics[topic], topic)
            data = serialize_message(msg)
            log = T0 + k * 1000 + int(rng.integers(-20_000, 20_000))
            pub = log - int(rng.integers(0, 500))
            w.write(ids[topic], data, log, pub)
            truth.append((topic, seq.get(topic, 0), log, pub, data, msg))
            seq[topic] = seq.get(topic, 0) + 1
            if k == 1500:
                w.flush()
    mcap = bag_dir / 'many_0.mcap'
    chunks = check_structure(mcap)
    assert len(chunks) > 60
    rows = [t[:5] for t in truth]

    def rec(channel, m):
        return (channel.topic, m.sequence, m.log_time, m.publish_time, bytes(m.data))

    with open(mcap, 'rb') as f:
        reader = make_reader(f, validate_crcs=True)
        assert [rec(c, m) for _, c, m in reader.iter_messages(log_time_order=False)] == rows
        by_time = sorted(rows, key=lambda r: r[2])   # stable: ties in write order
        assert [rec(c, m) for _, c, m in reader.iter_messages()] == by_time
        lo, hi = T0 + 500_000, T0 + 2_500_000
        want = [r for r in rows if r[0] in ('/c03', '/c10') and lo <= r[2] < hi]
        got = [rec(c, m) for _, c, m in reader.iter_messages(
            topics=['/c03', '/c10'], starting_at=lo, ending_before=hi, log_time_order=False)]
        assert got == want and len(want) > 50
        s = reader.get_summary()
        assert s.statistics.message_count == 3000
        assert s.statistics.channel_message_counts == {ids[t]: n for t, n in seq.items()}
        assert s.statistics.chunk_count == len(s.chunk_indexes) == len(chunks)
        assert s.statistics.channel_count == 24 and s.statistics.schema_count == 6
        assert s.statistics.metadata_count == 2
        assert s.statistics.message_start_time == min(r[2] for r in rows)
        assert s.statistics.message_end_time == max(r[2] for r in rows)
        assert {c.topic for c in s.channels.values()} == set(topics)
    with open(mcap, 'rb') as f:
        got = [rec(c, m) for _, c, m in
               NonSeekingReader(f, validate_crcs=True).iter_messages(log_time_order=False)]
    assert got == rows
    got = list(read_ros2_messages(str(mcap), log_time_order=False))
    assert [(m.channel.topic, m.sequence_count, m.log_time_ns, m.publish_time_ns)
            for m in got] == [r[:4] for r in rows]
    assert [plain(m.ros_msg) for m in got] == [plain(t[5]) for t in truth]
    with AnyReader([bag_dir]) as reader:
        assert reader.message_count == 3000
        assert {c.topic: c.msgcount for c in reader.connections} == {
            t: seq.get(t, 0) for t in topics}
        got = sorted((c.topic, ts, bytes(raw), c.msgtype) for c, ts, raw in reader.messages())
        want = sorted(((t[0], t[2], t[4], t[5]) for t in truth), key=lambda r: r[:3])
        assert [g[:3] for g in got] == [x[:3] for x in want]
        for g, x in zip(got, want):
            assert plain(reader.deserialize(g[2], g[3])) == plain(x[3])
    bag = read_bag(bag_dir)
    assert not bag.truncated and bag.notes == []
    assert bag.count('/c23') == 0
    for topic, typ in topics.items():
        mine = sorted((t for t in truth if t[0] == topic), key=lambda t: t[2])
        assert bag.count(topic) == len(mine)
        np.testing.assert_array_equal(bag.log_time(topic), [t[2] for t in mine])
        if typ in FIXED_LAYOUT and mine:
            np.testing.assert_array_equal(bag.values(topic), np.array(
                [_fixed_values(t[5]) for t in mine]).reshape(len(mine), -1))
            if typ != 'rosgraph_msgs/msg/Clock':
                np.testing.assert_array_equal(bag.stamp(topic), [
                    t[5].header.stamp.sec * 10**9 + t[5].header.stamp.nanosec for t in mine])
        elif mine:
            assert [plain(m) for m in bag.messages(topic)] == [plain(t[5]) for t in mine]


def _fixed_values(msg) -> list[float]:
    """The float64s of a fixed-layout message in bag_reader's values() order."""
    if isinstance(msg, Clock):
        return []
    if isinstance(msg, WrenchStamped):
        parts = (msg.wrench.force, msg.wrench.torque)
    elif isinstance(msg, TwistStamped):
        parts = (msg.twist.linear, msg.twist.angular)
    else:
        parts = (msg.vector,)
    return [getattr(v, a) for v in parts for a in 'xyz']


@pytest.mark.parametrize('compression', ['zstd', 'none'])
@pytest.mark.parametrize('extra, per_chunk', [(0, 5), (1, 6), (-1, 5)])
def test_chunk_boundaries_at_chunk_size(tmp_path, compression, extra, per_chunk):
    """A chunk is finished as soon as its records reach chunk_size bytes."""
    data = serialize_message(String(data='y' * 61))
    size = 9 + 22 + len(data)                  # one Message record
    chunk_size = 5 * size + extra
    bag_dir = tmp_path / 'edge'
    with BagWriter(bag_dir, chunk_size=chunk_size, compression=compression,
                   flush_interval_s=1e9) as w:
        cid = w.add_topic('/e', 'std_msgs/msg/String')
        for i in range(16):
            w.write(cid, data, T0 + i, T0 + i)
    chunks = check_structure(bag_dir / 'edge_0.mcap')
    counts = [len(c['messages']) for c in chunks]
    assert counts == [per_chunk] * (16 // per_chunk) + ([16 % per_chunk] if 16 % per_chunk
                                                         else [])
    assert [c['size'] for c in chunks] == [n * size for n in counts]
    assert all(c['size'] >= chunk_size for c in chunks[:-1])
    assert all(c['size'] - size < chunk_size for c in chunks)
    with open(bag_dir / 'edge_0.mcap', 'rb') as f:
        msgs = [m for _, _, m in make_reader(f).iter_messages(log_time_order=False)]
    assert [m.sequence for m in msgs] == list(range(16))
    assert [m.log_time for m in msgs] == [T0 + i for i in range(16)]


def test_empty_channels(tmp_path):
    """A channel without messages is in the summary and metadata.yaml with count 0 and in no
    chunk; a bag whose channels are all empty has no chunk at all."""
    from oossim_ros.wire.bag_reader import read_bag
    with BagWriter(tmp_path / 'some', chunk_size=256) as w:
        a = w.add_topic('/a', 'std_msgs/msg/String')
        b = w.add_topic('/b', 'geometry_msgs/msg/WrenchStamped')
        for i in range(10):
            w.write(a, serialize_message(String(data=str(i) * 40)), T0 + i, T0 + i)
    with BagWriter(tmp_path / 'none') as w:
        w.add_topic('/b', 'geometry_msgs/msg/WrenchStamped')
        w.add_metadata('oossim', {'k': 'v'})
        w.flush()
    chunks = check_structure(tmp_path / 'some' / 'some_0.mcap')
    assert len(chunks) > 1 and all(set(c['mi_offsets']) == {a} for c in chunks)
    assert check_structure(tmp_path / 'none' / 'none_0.mcap') == []
    for name, counts in (('some', {'/a': 10, '/b': 0}), ('none', {'/b': 0})):
        bag_dir = tmp_path / name
        info = yaml.safe_load((bag_dir / 'metadata.yaml').read_text())
        info = info['rosbag2_bagfile_information']
        assert {t['topic_metadata']['name']: t['message_count']
                for t in info['topics_with_message_count']} == counts
        assert info['message_count'] == sum(counts.values())
        with open(bag_dir / f'{name}_0.mcap', 'rb') as f:
            s = make_reader(f).get_summary()
        assert {c.topic for c in s.channels.values()} == set(counts)
        assert s.statistics.message_count == sum(counts.values())
        assert sum(s.statistics.channel_message_counts.values()) == sum(counts.values())
        with AnyReader([bag_dir]) as reader:
            assert {c.topic: c.msgcount for c in reader.connections} == counts
            assert sum(1 for _ in reader.messages()) == sum(counts.values())
        bag = read_bag(bag_dir)
        assert not bag.truncated and bag.notes == []
        assert {t: bag.count(t) for t in counts} == counts
        assert bag.values('/b').shape == (0, 6)
        with open(bag_dir / f'{name}_0.mcap', 'rb') as f:
            assert len(list(NonSeekingReader(f).iter_messages())) == sum(counts.values())
    assert info['starting_time'] == {'nanoseconds_since_epoch': 0}
    assert info['duration'] == {'nanoseconds': 0}


def test_flush_without_new_messages_writes_no_chunk(tmp_path):
    bag_dir = tmp_path / 'fl'
    mcap = bag_dir / 'fl_0.mcap'
    w = BagWriter(bag_dir, flush_interval_s=1e9)
    cid = w.add_topic('/a', 'std_msgs/msg/String')
    w.flush()                        # no message yet: the records so far reach the disk
    size0 = mcap.stat().st_size
    assert [op for _, op, _ in _top_records(mcap.read_bytes(), False)] == [0x01, 0x03, 0x04]
    w.flush()
    assert mcap.stat().st_size == size0
    for i in range(3):
        w.write(cid, serialize_message(String(data=str(i))), T0 + i, T0 + i)
    assert mcap.stat().st_size == size0          # still in the open chunk
    w.flush()
    ops = [op for _, op, _ in _top_records(mcap.read_bytes(), False)]
    assert ops == [0x01, 0x03, 0x04, 0x06, 0x07]
    size1 = mcap.stat().st_size
    w.flush()
    w.flush()
    assert mcap.stat().st_size == size1
    w.add_metadata('late', {'a': 'b'})
    w.flush()
    ops = [op for _, op, _ in _top_records(mcap.read_bytes(), False)]
    assert ops == [0x01, 0x03, 0x04, 0x06, 0x07, 0x0C]
    w.close()
    w.flush()                        # a no-op once closed
    chunks = check_structure(mcap)
    assert [len(c['messages']) for c in chunks] == [3]
    with open(mcap, 'rb') as f:
        reader = make_reader(f)
        assert reader.get_summary().statistics.chunk_count == 1
        assert {m.name for m in reader.iter_metadata()} == {'late', 'rosbag2'}


def test_concurrent_writers_and_timer_flushes(tmp_path):
    """Three threads write while a fourth flushes every millisecond: every message is there,
    with its channel's sequence numbers 0, 1, 2, ... in file order."""
    import threading
    bag_dir = tmp_path / 'mt'
    w = BagWriter(bag_dir, chunk_size=2048, compression='lz4', flush_interval_s=0.002)
    ids = [w.add_topic(f'/t{i}', 'std_msgs/msg/String') for i in range(6)]
    stop = threading.Event()

    def flusher():
        while not stop.is_set():
            w.flush()
            time.sleep(0.001)

    def writer(k):
        for i in range(1500):
            cid = ids[2 * k + i % 2]
            w.write(cid, serialize_message(String(data=f'{k}:{i}')), T0 + i, T0 + i)

    threads = [threading.Thread(target=writer, args=(k,)) for k in range(3)]
    flush_thread = threading.Thread(target=flusher)
    flush_thread.start()
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    stop.set()
    flush_thread.join()
    w.close()
    assert w.message_count == 4500
    chunks = check_structure(bag_dir / 'mt_0.mcap')
    assert len(chunks) > 10
    with open(bag_dir / 'mt_0.mcap', 'rb') as f:
        got: dict[str, list[str]] = {}
        for _, ch, m in make_reader(f).iter_messages(log_time_order=False):
            got.setdefault(ch.topic, []).append(deserialize_message(m.data, String).data)
    for k in range(3):
        for j in range(2):
            assert got[f'/t{2 * k + j}'] == [f'{k}:{i}' for i in range(j, 1500, 2)]


@pytest.mark.graph
def test_sigkill_at_an_arbitrary_moment_leaves_a_readable_prefix(tmp_path):
    """The writer is SIGKILLed by another process while it writes (and a timer thread
    flushes): everything up to its last completed flush is read back, in order, by mcap's
    NonSeekingReader and by wire.bag_reader; what follows is at most lost."""
    from oossim_ros.wire.bag_reader import read_bag
    bag_dir = tmp_path / 'cut'
    script = textwrap.dedent(f"""
        import threading, time
        from rclpy.serialization import serialize_message
        from std_msgs.msg import String
        from oossim_ros.wire.bag_writer import BagWriter
        w = BagWriter({str(bag_dir)!r}, chunk_size=3000, flush_interval_s=0.005)
        ids = [w.add_topic(f'/t{{i}}', 'std_msgs/msg/String') for i in range(6)]
        def timer():
            while True:
                w.flush()
                time.sleep(0.003)
        threading.Thread(target=timer, daemon=True).start()
        n = 0
        t_end = time.monotonic() + 60
        while time.monotonic() < t_end:
            w.write(ids[n % 6], serialize_message(String(data=f'{{n}}' + 'z' * (n % 97))),
                    {T0} + n * 1000, {T0} + n * 1000 - 7)
            n += 1
            if n % 250 == 0:
                w.flush()
                print(n, flush=True)
    """)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(Path(__file__).resolve().parents[1]), os.environ.get('PYTHONPATH', '')]))
    proc = subprocess.Popen([sys.executable, '-c', script], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env)
    try:
        lines = []
        t_end = time.monotonic() + 50
        while len(lines) < 20 and time.monotonic() < t_end:
            line = proc.stdout.readline()
            if not line:
                break
            lines.append(line)
        time.sleep(0.0123)
        os.kill(proc.pid, signal.SIGKILL)
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            os.kill(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == -signal.SIGKILL, err
    flushed = int((lines + out.splitlines())[-1])
    assert flushed >= 20 * 250
    assert not (bag_dir / 'metadata.yaml').exists()

    def expected(n):
        return (f'/t{n % 6}', n // 6, T0 + n * 1000, T0 + n * 1000 - 7,
                f'{n}' + 'z' * (n % 97))

    got = []
    with open(bag_dir / 'cut_0.mcap', 'rb') as f:
        try:
            for _, ch, m in NonSeekingReader(f).iter_messages(log_time_order=False):
                got.append((ch.topic, m.sequence, m.log_time, m.publish_time,
                            deserialize_message(m.data, String).data))
        except Exception:   # noqa: BLE001 - whatever the cut tail makes the reader raise
            pass
    assert len(got) >= flushed
    assert got == [expected(n) for n in range(len(got))]
    bag = read_bag(bag_dir)
    assert bag.truncated
    total = sum(bag.count(f'/t{i}') for i in range(6))
    assert total >= flushed
    for i in range(6):
        n = bag.count(f'/t{i}')
        np.testing.assert_array_equal(bag.log_time(f'/t{i}'),
                                      [T0 + (6 * k + i) * 1000 for k in range(n)])
        assert [m.data for m in bag.messages(f'/t{i}')] == [
            expected(6 * k + i)[4] for k in range(n)]


def test_close_from_a_handler_that_interrupted_flush_runs_after_it(tmp_path, monkeypatch):
    """close() called while flush() is in the middle of its fsync (as a signal handler
    would) waits until the flush is done."""
    import oossim_ros.wire.bag_writer as bag_writer
    w = BagWriter(tmp_path / 'h', flush_interval_s=1e9)
    cid = w.add_topic('/a', 'std_msgs/msg/String')
    for i in range(5):
        w.write(cid, serialize_message(String(data=str(i))), T0 + i, T0 + i)
    real, calls = os.fsync, []

    def fsync(fd):
        real(fd)
        if not calls:
            calls.append(fd)
            w.close()
            assert not w.closed     # deferred until flush() returns
    monkeypatch.setattr(bag_writer.os, 'fsync', fsync)
    w.flush()
    assert calls and w.closed
    assert [len(c['messages']) for c in check_structure(w.mcap_path)] == [5]
    with AnyReader([tmp_path / 'h']) as reader:
        assert reader.message_count == 5


@pytest.mark.graph
def test_bench_writer_cli_runs():
    proc = subprocess.run([sys.executable, '-m', 'oossim_ros.tools.bench_writer', '--messages',
                           '3000', '--repeat', '1', '--chunk-size', '65536'],
                          capture_output=True, text=True, timeout=120,
                          cwd=Path(__file__).resolve().parents[1])
    assert proc.returncode == 0, proc.stderr
    assert 'µs/message' in proc.stdout and '3000 messages over 15 channels' in proc.stdout
