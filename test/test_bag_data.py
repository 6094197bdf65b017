"""Tests for oossim_ros.wire.bag_reader (vectorised bag reading) and its benchmark tool."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import (AccelStamped, PoseStamped, TwistStamped, Vector3Stamped,
                               WrenchStamped)
from mcap.reader import make_reader
from oossim_interfaces.msg import DelayRecord, PlantRecord, SatelliteRecord, TdpaRecord
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from bag_io import read_topics, stamp_ns
from conftest import ROOT, next_domain_id, run_graph
from oossim_ros import loop
from oossim_ros.wire import topics
from oossim_ros.wire.bag_reader import FIXED_LAYOUT, BagError, read_bag
from oossim_ros.wire.bag_writer import BagWriter

T0 = 1_700_000_000_000_000_000
NS = 1_000_000_000


def _time(ns: int) -> Time:
    return Time(sec=int(ns // NS), nanosec=int(ns % NS))


def _vec(obj, v):
    obj.x, obj.y, obj.z = (float(x) for x in v)


def make_msg(type_name: str, stamp: int, frame: str, v: np.ndarray):
    """An rclpy message of a fixed-layout type holding ``v`` in BagData.values() order."""
    if type_name == 'rosgraph_msgs/msg/Clock':
        return Clock(clock=_time(stamp))
    cls = {'WrenchStamped': WrenchStamped, 'TwistStamped': TwistStamped,
           'AccelStamped': AccelStamped, 'Vector3Stamped': Vector3Stamped,
           'PoseStamped': PoseStamped, 'SatelliteRecord': SatelliteRecord,
           'DelayRecord': DelayRecord, 'TdpaRecord': TdpaRecord,
           'PlantRecord': PlantRecord}[type_name.split('/')[-1]]
    m = cls()
    m.header.stamp, m.header.frame_id = _time(stamp), frame
    if cls is WrenchStamped:
        _vec(m.wrench.force, v[:3]), _vec(m.wrench.torque, v[3:])
    elif cls is TwistStamped:
        _vec(m.twist.linear, v[:3]), _vec(m.twist.angular, v[3:])
    elif cls is AccelStamped:
        _vec(m.accel.linear, v[:3]), _vec(m.accel.angular, v[3:])
    elif cls is Vector3Stamped:
        _vec(m.vector, v)
    elif cls is SatelliteRecord:   # the records: their fields in message order
        (m.kinetic_energy, m.observed_energy, m.dissipated_energy, m.beta_translation,
         m.beta_rotation) = (float(x) for x in v)
    elif cls is DelayRecord:
        (m.requested_delay, m.command_delay, m.measurement_delay,
         m.transport_lag) = (float(x) for x in v)
    elif cls is TdpaRecord:
        m.observed, m.dissipated, m.passivity, m.channel, m.plant = (float(x) for x in v[:5])
        m.beta = [float(x) for x in v[5:11]]
    elif cls is PlantRecord:
        _vec(m.contact_wrench.force, v[:3]), _vec(m.contact_wrench.torque, v[3:6])
        m.joint_position = [float(x) for x in v[6:12]]
        m.joint_velocity = [float(x) for x in v[12:18]]
        m.command_age = float(v[18])
    else:
        _vec(m.pose.position, v[:3])
        q = m.pose.orientation
        q.w, q.x, q.y, q.z = (float(x) for x in v[3:])
    return m


FIXED_TOPICS = {   # topic -> (type, frame_id)
    '/wrench': ('geometry_msgs/msg/WrenchStamped', 'ft_sensor'),
    '/twist': ('geometry_msgs/msg/TwistStamped', 'world'),
    '/accel': ('geometry_msgs/msg/AccelStamped', 'a_rather_long_frame_name_x'),
    '/vector': ('geometry_msgs/msg/Vector3Stamped', ''),
    '/pose': ('geometry_msgs/msg/PoseStamped', 'satellite'),
    '/clock': ('rosgraph_msgs/msg/Clock', ''),
    '/sat_record': ('oossim_interfaces/msg/SatelliteRecord', 'satellite'),
    '/delay_record': ('oossim_interfaces/msg/DelayRecord', 'world'),
    '/tdpa_record': ('oossim_interfaces/msg/TdpaRecord', 'world'),
    '/plant_record': ('oossim_interfaces/msg/PlantRecord', ''),
}


def write_fixture_bag(bag_dir: Path, n: int = 700, *, compression: str = 'zstd',
                      chunk_size: int = 8192, seed: int = 0) -> dict:
    """A bag with every fixed-layout type plus String/JointState/DiagnosticArray.

    Log times interleave the topics; ``/twist`` is written partly out of log-time order
    (with ties) to check the sorting.  Returns the expected arrays per topic.
    """
    rng = np.random.default_rng(seed)
    exp: dict = {}
    with BagWriter(bag_dir, compression=compression, chunk_size=chunk_size,
                   flush_interval_s=1e9) as w:
        w.add_metadata('oossim', {'scenario': 'fixture', 'seed': str(seed)})
        chans = {t: w.add_topic(t, typ) for t, (typ, _) in FIXED_TOPICS.items()}
        for t, (typ, frame) in FIXED_TOPICS.items():
            k = len(FIXED_LAYOUT[typ])
            vals = rng.standard_normal((n, k)) * 10 ** rng.uniform(-3, 3, (n, k))
            stamps = rng.integers(-5 * NS, 2**31 * NS, n)
            stamps = np.sort(stamps) if t != '/clock' else np.arange(n) * 1_000_000
            logs = T0 + np.arange(n) * 1_000_000 + rng.integers(0, 900_000, n)
            if t == '/twist':
                logs[100:200] = logs[100:200][::-1]
                logs[300:310] = logs[300]
            exp[t] = dict(type=typ, frame=frame, values=vals, stamp=stamps, log=logs)
        s_ch = w.add_topic('/text', 'std_msgs/msg/String')
        j_ch = w.add_topic('/joints', 'sensor_msgs/msg/JointState')
        d_ch = w.add_topic('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray')
        w.add_topic('/empty', 'geometry_msgs/msg/WrenchStamped')
        texts, joints, diags = [], [], []
        for i in range(n):
            for t, e in exp.items():
                m = make_msg(e['type'], int(e['stamp'][i]), e['frame'], e['values'][i])
                w.write(chans[t], serialize_message(m), int(e['log'][i]), int(e['log'][i]))
            lt = T0 + i * 1_000_000 + 950_000
            if i % 7 == 0:
                texts.append(('x' * (i % 13)) + f'text {i} ü')
                w.write(s_ch, serialize_message(String(data=texts[-1])), lt, lt)
            if i % 3 == 0:
                js = JointState(name=['a', 'bb', 'ccc'][:1 + i % 3],
                                position=rng.standard_normal(1 + i % 3).tolist(),
                                velocity=[float(i)] * (1 + i % 3))
                js.header.stamp, js.header.frame_id = _time(i * 1000), 'world'
                joints.append((lt + 1, i * 1000, js))
                w.write(j_ch, serialize_message(js), lt + 1, lt + 1)
            if i % 50 == 0:
                d = DiagnosticArray(status=[DiagnosticStatus(
                    name=f'node{i}', message='ok', values=[KeyValue(key='k', value=str(i))])])
                d.header.stamp = _time(i)
                diags.append((lt + 2, i, d))
                w.write(d_ch, serialize_message(d), lt + 2, lt + 2)
    exp['texts'], exp['joints'], exp['diags'] = texts, joints, diags
    return exp


def _sorted(e: dict) -> dict:
    o = np.argsort(e['log'], kind='stable')
    return {k: (e[k][o] if isinstance(e[k], np.ndarray) else e[k]) for k in e}


@pytest.fixture(scope='module')
def fixture_bag(tmp_path_factory):
    d = tmp_path_factory.mktemp('fixture') / 'bag'
    return d, write_fixture_bag(d)


# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize('compression', ['zstd', 'lz4', 'none'])
def test_values_stamps_log_times_equal_what_was_written(tmp_path, compression):
    bag_dir = tmp_path / 'bag'
    exp = write_fixture_bag(bag_dir, n=400, compression=compression, seed=3)
    bag = read_bag(bag_dir)
    assert not bag.truncated and bag.notes == []
    assert bag.path == bag_dir
    for t, (typ, frame) in FIXED_TOPICS.items():
        e = _sorted(exp[t])
        assert bag.topics[t] == typ and bag.has(t)
        assert bag.count(t) == 400
        np.testing.assert_array_equal(bag.log_time(t), e['log'])
        np.testing.assert_array_equal(bag.stamp(t), e['stamp'])
        v = bag.values(t)
        assert v.dtype == np.float64 and v.shape == (400, len(FIXED_LAYOUT[typ]))
        np.testing.assert_array_equal(v, e['values'])   # bit-exact
        assert bag.frame_id(t) == frame
        assert bag.log_time(t).dtype == np.int64 and bag.stamp(t).dtype == np.int64
    assert bag.values('/clock').shape == (400, 0)
    assert np.all(np.diff(bag.log_time('/twist')) >= 0)


def test_fixed_layout_is_topics_layouts_with_the_pose_quaternion_w_first():
    """One table of layouts: every type of topics.LAYOUTS decodes on the fast path, its
    columns the CDR fields, except PoseStamped's quaternion (w first, as the analysis has
    it everywhere)."""
    assert set(FIXED_LAYOUT) == set(topics.LAYOUTS) | {'rosgraph_msgs/msg/Clock'}
    for typ, cdr in topics.LAYOUTS.items():
        if typ == 'geometry_msgs/msg/PoseStamped':
            assert FIXED_LAYOUT[typ] == ('x', 'y', 'z', 'qw', 'qx', 'qy', 'qz')
            assert cdr == ('x', 'y', 'z', 'qx', 'qy', 'qz', 'qw')
        else:
            assert FIXED_LAYOUT[typ] == cdr, typ
    for t in loop.PER_STEP:     # every per-step topic of the graph has a fixed layout
        assert t.type in FIXED_LAYOUT, t


def test_record_columns_by_name(tmp_path):
    v = np.arange(19, dtype=float) + 0.5
    with BagWriter(tmp_path / 'r') as w:
        ch = w.add_topic('/robot/record', topics.PLANT_RECORD.type)
        w.write(ch, serialize_message(make_msg(topics.PLANT_RECORD.type, 7, 'world', v)), T0, T0)
    bag = read_bag(tmp_path / 'r')
    assert bag.notes == []
    row = bag.values('robot/record')[0]
    assert row[bag.column('robot/record', 'fz')] == 2.5
    assert row[bag.column('robot/record', 'q1')] == 6.5
    assert row[bag.column('robot/record', 'qd6')] == 17.5
    assert row[bag.column('robot/record', 'command_age')] == 18.5
    with pytest.raises(KeyError, match='passivity'):
        bag.column('robot/record', 'passivity')


def test_pose_columns_are_xyz_then_wxyz(tmp_path):
    with BagWriter(tmp_path / 'p') as w:
        ch = w.add_topic('/p', 'geometry_msgs/msg/PoseStamped')
        m = PoseStamped()
        m.pose.position.x, m.pose.position.y, m.pose.position.z = 1.0, 2.0, 3.0
        q = m.pose.orientation
        q.x, q.y, q.z, q.w = 0.1, 0.2, 0.3, 0.9
        w.write(ch, serialize_message(m), T0, T0)
    np.testing.assert_array_equal(read_bag(tmp_path / 'p').values('/p'),
                                  [[1, 2, 3, 0.9, 0.1, 0.2, 0.3]])


def test_other_types_messages_metadata_and_lookup(fixture_bag):
    bag_dir, exp = fixture_bag
    bag = read_bag(bag_dir)
    assert [m.data for m in bag.messages('/text')] == exp['texts']
    assert bag.count('/text') == len(exp['texts'])
    js = bag.messages('/joints')
    assert len(js) == len(exp['joints']) == bag.count('/joints')
    for got, (lt, st, want) in zip(js, exp['joints']):
        assert list(got.name) == list(want.name)
        assert list(got.position) == list(want.position)
        assert list(got.velocity) == list(want.velocity)
        assert got.header.frame_id == 'world'
    np.testing.assert_array_equal(bag.log_time('/joints'), [j[0] for j in exp['joints']])
    np.testing.assert_array_equal(bag.stamp('/joints'), [j[1] for j in exp['joints']])
    assert bag.frame_id('/joints') == 'world'
    diags = bag.messages('diagnostics')   # leading slash optional
    assert [d.status[0].name for d in diags] == [d.status[0].name for _, _, d in exp['diags']]
    assert [d.status[0].values[0].value for d in diags] == [str(i) for _, i, _ in exp['diags']]
    np.testing.assert_array_equal(bag.stamp('/diagnostics'), [i for _, i, _ in exp['diags']])
    wrench = bag.messages('/wrench')      # fixed-layout types decode too
    e = _sorted(exp['/wrench'])
    assert [m.wrench.torque.z for m in wrench] == e['values'][:, 5].tolist()
    # metadata records
    assert bag.metadata['oossim'] == {'scenario': 'fixture', 'seed': '0'}
    assert 'serialized_metadata' in bag.metadata['rosbag2']
    # a topic without messages
    assert bag.has('/empty') and bag.count('/empty') == 0
    assert bag.values('/empty').shape == (0, 6) and bag.frame_id('/empty') == ''
    # unknown topic: KeyError naming it and the topics present
    with pytest.raises(KeyError) as err:
        bag.values('/nope')
    assert "'/nope'" in str(err.value) and '/wrench' in str(err.value) and \
        '/joints' in str(err.value)
    assert not bag.has('/nope')
    with pytest.raises(TypeError, match='messages'):
        bag.values('/joints')
    with pytest.raises(TypeError, match='no header'):
        bag.stamp('/text')
    # read-only cached arrays
    with pytest.raises(ValueError):
        bag.values('/wrench')[0, 0] = 1.0


def test_bare_mcap_file_and_metadata_yaml_path(fixture_bag):
    bag_dir, exp = fixture_bag
    mcap = next(bag_dir.glob('*.mcap'))
    for p in (mcap, str(mcap), bag_dir / 'metadata.yaml'):
        bag = read_bag(p)
        np.testing.assert_array_equal(bag.values('/pose'), _sorted(exp['/pose'])['values'])


def test_split_bag_files_are_merged(tmp_path):
    a, b = tmp_path / 'a', tmp_path / 'b'
    for d, base in ((a, 0), (b, 1000)):
        with BagWriter(d) as w:
            ch = w.add_topic('/w', 'geometry_msgs/msg/Vector3Stamped')
            for i in range(base, base + 10):
                m = make_msg('geometry_msgs/msg/Vector3Stamped', i, 'f', np.array([i, 0, 0]))
                w.write(ch, serialize_message(m), T0 + i, T0 + i)
    both = tmp_path / 'split'
    both.mkdir()
    shutil.copy(next(a.glob('*.mcap')), both / 'split_0.mcap')
    shutil.copy(next(b.glob('*.mcap')), both / 'split_1.mcap')
    bag = read_bag(both)
    np.testing.assert_array_equal(bag.values('/w')[:, 0],
                                  list(range(10)) + list(range(1000, 1010)))


# ---------------------------------------------------------------------------------------------
@pytest.mark.graph
def test_real_graph_bag_equals_rosbags(tmp_path):
    """Every topic of a real run: values/stamps/log times as rosbags decodes them."""
    out = tmp_path / 'graph'
    env = dict(os.environ, OOSSIM_DOMAIN_ID=str(next_domain_id()))
    proc = run_graph(['--duration', '0.3', '--out', out], env, 240)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip().splitlines()[-1] == str(out)
    bag = read_bag(out)
    ref = read_topics(out)
    assert not bag.truncated and bag.notes == []
    assert set(ref) <= set(bag.topics)
    assert bag.count('/ft_sensor/wrench') > 250
    from oossim_ros.tools.bench_decode import FRAMES, fields, get_field
    for topic, rows in ref.items():
        rows = sorted(rows, key=lambda r: r[0])   # stable: rosbags yields in log-time order
        typ = bag.topics[topic]
        assert bag.count(topic) == len(rows), topic
        np.testing.assert_array_equal(bag.log_time(topic), [r[0] for r in rows])
        msgs = [r[1] for r in rows]
        if typ in FIXED_LAYOUT or hasattr(msgs[0], 'header'):
            np.testing.assert_array_equal(bag.stamp(topic), [stamp_ns(m) for m in msgs])
        if typ in FIXED_LAYOUT:
            want = [[get_field(m, f) for f in fields(typ)] for m in msgs]
            np.testing.assert_array_equal(bag.values(topic),
                                          np.array(want).reshape(len(msgs), -1))
        if hasattr(msgs[0], 'header'):
            assert bag.frame_id(topic) == msgs[0].header.frame_id, topic
            name = topic.lstrip('/')
            if typ in FIXED_LAYOUT:   # the benchmark synthesises the same frame_ids
                assert FRAMES.get(name, 'world') == msgs[0].header.frame_id, topic
    # messages() decodes through mcap_ros2 like rosbags decodes them (other types, and the
    # records: the plant's joint state)
    for topic in ('/robot/record', '/diagnostics', '/oossim/parameters'):
        got = bag.messages(topic)
        want = [r[1] for r in sorted(ref[topic], key=lambda r: r[0])]
        assert len(got) == len(want) > 0
        if topic == '/robot/record':
            assert [list(m.joint_position) for m in got] == \
                [list(m.joint_position) for m in want]
            assert [list(m.joint_velocity) for m in got] == \
                [list(m.joint_velocity) for m in want]
            assert [m.command_age for m in got] == [m.command_age for m in want]
        elif topic == '/diagnostics':
            assert [[s.name for s in m.status] for m in got] == \
                [[s.name for s in m.status] for m in want]
        else:
            assert [m.data for m in got] == [m.data for m in want]
    assert 'oossim' in bag.metadata and 'oossim_nodes' in bag.metadata


# ---------------------------------------------------------------------------------------------
@pytest.mark.graph
def test_sigkilled_writer_flushed_messages_are_read(tmp_path):
    bag_dir = tmp_path / 'killed'
    script = textwrap.dedent(f"""
        import os, signal, time
        from rclpy.serialization import serialize_message
        from geometry_msgs.msg import WrenchStamped
        from oossim_ros.wire.bag_writer import BagWriter
        w = BagWriter({str(bag_dir)!r}, flush_interval_s=0.02)
        cid = w.add_topic('/w', 'geometry_msgs/msg/WrenchStamped')
        w.add_metadata('oossim', {{'scenario': 'killed'}})
        n = 0
        def put():
            global n
            m = WrenchStamped()
            m.header.frame_id = 'world'
            m.header.stamp.sec, m.header.stamp.nanosec = n, 7
            m.wrench.force.x, m.wrench.torque.z = n * 0.5, -n * 0.25
            w.write(cid, serialize_message(m), {T0} + n * 1000, {T0} + n * 1000)
            n += 1
        t_end = time.monotonic() + 0.4
        while time.monotonic() < t_end:
            put()
            time.sleep(0.0005)
        time.sleep(0.05)
        put()  # more than flush_interval since the last flush: this write flushes
        flushed = n
        for _ in range(5):
            put()  # these stay in the open chunk and are lost
        print(flushed, n, flush=True)
        os.kill(os.getpid(), signal.SIGKILL)
    """)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(ROOT), os.environ.get('PYTHONPATH', '')]))
    proc = subprocess.run([sys.executable, '-c', script], capture_output=True, text=True,
                          env=env, timeout=60)
    assert proc.returncode == -signal.SIGKILL, proc.stderr
    flushed, total = map(int, proc.stdout.split())
    assert flushed > 50 and not (bag_dir / 'metadata.yaml').exists()

    bag = read_bag(bag_dir)
    assert bag.truncated
    n = bag.count('/w')
    assert flushed <= n < total
    np.testing.assert_array_equal(bag.stamp('/w'), np.arange(n) * NS + 7)
    np.testing.assert_array_equal(bag.values('/w')[:, 0], np.arange(n) * 0.5)
    np.testing.assert_array_equal(bag.values('/w')[:, 5], -np.arange(n) * 0.25)
    np.testing.assert_array_equal(bag.log_time('/w'), T0 + np.arange(n) * 1000)
    assert bag.metadata['oossim'] == {'scenario': 'killed'}
    note = ' '.join(bag.notes)
    assert 'file truncated' in note and 'complete chunks' in note and 'lost' in note, bag.notes
    last_t = (T0 + (n - 1) * 1000 - T0) / 1e9
    assert f't={last_t:.2f} s' in note


def _chunks(mcap: Path):
    with open(mcap, 'rb') as f:
        return make_reader(f).get_summary().chunk_indexes


@pytest.mark.parametrize('where', ['mid_chunk', 'chunk_header', 'mid_index', 'after_chunk',
                                   'after_indexes'])
def test_file_cut_at_an_arbitrary_byte(fixture_bag, tmp_path, where):
    bag_dir, exp = fixture_bag
    src = next(bag_dir.glob('*.mcap'))
    cis = _chunks(src)
    assert len(cis) > 10
    k = len(cis) // 2
    ci = cis[k]
    chunk_end = ci.chunk_start_offset + ci.chunk_length
    cut = {'mid_chunk': ci.chunk_start_offset + ci.chunk_length * 2 // 3,
           'chunk_header': ci.chunk_start_offset + 20,
           'mid_index': chunk_end + ci.message_index_length // 2 + 3,
           'after_chunk': chunk_end,    # complete chunk, no message index at all
           'after_indexes': chunk_end + ci.message_index_length}[where]
    data = src.read_bytes()[:cut]
    cut_file = tmp_path / 'cut.mcap'
    cut_file.write_bytes(data)
    bag = read_bag(cut_file)
    assert bag.truncated
    # messages of chunks 0..k-1 (and chunk k if it is complete) survive
    n_chunks = k if where in ('mid_chunk', 'chunk_header') else k + 1
    counts = _counts_in_first_chunks(src, n_chunks)
    good = 0
    for t in FIXED_TOPICS:
        e = exp[t]
        n = bag.count(t)
        assert n == counts[t] > 0, t
        # the writer wrote message i of every topic before message i + 1: a prefix survives
        s = _sorted({key: e[key][:n] for key in ('log', 'stamp', 'values')})
        np.testing.assert_array_equal(bag.values(t), s['values'])
        np.testing.assert_array_equal(bag.stamp(t), s['stamp'])
        np.testing.assert_array_equal(bag.log_time(t), s['log'])
        good += n
    assert bag.count('/joints') == counts['/joints']
    assert good > 0
    note = ' '.join(bag.notes)
    assert 'file truncated' in note, bag.notes
    assert f'read {n_chunks} complete chunks' in note
    if where not in ('after_chunk', 'after_indexes'):
        assert f'~{len(data) - _record_end(data, cut)} bytes' in note
    assert bag.messages('/text') == [] or bag.messages('/text')[0].data == exp['texts'][0]


def _counts_in_first_chunks(mcap: Path, n_chunks: int) -> dict[str, int]:
    """Messages per topic in the first ``n_chunks`` chunks, from mcap's own record reader."""
    from mcap.records import Chunk, MessageIndex
    from mcap.stream_reader import StreamReader
    counts: dict[int, int] = {}
    seen = 0
    with open(mcap, 'rb') as f:
        for rec in StreamReader(f, emit_chunks=True).records:
            if isinstance(rec, Chunk):
                seen += 1
                if seen > n_chunks:
                    break
            elif isinstance(rec, MessageIndex):
                counts[rec.channel_id] = counts.get(rec.channel_id, 0) + len(rec.records)
    with open(mcap, 'rb') as f:
        topic_of = {c.id: c.topic for c in make_reader(f).get_summary().channels.values()}
    return {topic_of[c]: n for c, n in counts.items()}


def _record_end(data: bytes, limit: int) -> int:
    """Offset just after the last complete top-level record before ``limit``."""
    import struct
    pos = 8
    while pos + 9 <= limit:
        op, ln = struct.unpack_from('<BQ', data, pos)
        if pos + 9 + ln > limit:
            break
        pos += 9 + ln
    return pos


def _all_arrays(bag, topics):
    return {t: (bag.log_time(t).copy(), bag.stamp(t).copy(), bag.values(t).copy()) for t in topics}


def _assert_same(a, b):
    assert a.keys() == b.keys()
    for t in a:
        for x, y in zip(a[t], b[t]):
            np.testing.assert_array_equal(x, y, err_msg=t)


def test_wrong_message_index_falls_back_to_a_scan(fixture_bag, tmp_path):
    import struct
    bag_dir, _ = fixture_bag
    src = next(bag_dir.glob('*.mcap'))
    ref = _all_arrays(read_bag(src), FIXED_TOPICS)
    ci = _chunks(src)[2]
    data = bytearray(src.read_bytes())
    at = min(ci.message_index_offsets.values()) + 9 + 2 + 4 + 8   # first entry's offset
    (off,) = struct.unpack_from('<Q', data, at)
    struct.pack_into('<Q', data, at, off + 1)
    bad = tmp_path / 'bad_index.mcap'
    bad.write_bytes(bytes(data))
    bag = read_bag(bad)
    assert not bag.truncated and bag.notes == []
    _assert_same(_all_arrays(bag, FIXED_TOPICS), ref)


def test_chunk_without_message_indexes_in_the_middle(fixture_bag, tmp_path):
    bag_dir, _ = fixture_bag
    src = next(bag_dir.glob('*.mcap'))
    ref = _all_arrays(read_bag(src), FIXED_TOPICS)
    data = src.read_bytes()
    cis = _chunks(src)
    for k in (5, 1):   # drop the index records of two chunks (the later one first)
        start = cis[k].chunk_start_offset + cis[k].chunk_length
        data = data[:start] + data[start + cis[k].message_index_length:]
    (tmp_path / 'x.mcap').write_bytes(data)
    bag = read_bag(tmp_path / 'x.mcap')
    assert not bag.truncated
    _assert_same(_all_arrays(bag, FIXED_TOPICS), ref)


def test_corrupt_chunk_is_skipped_with_a_note(fixture_bag, tmp_path):
    bag_dir, exp = fixture_bag
    src = next(bag_dir.glob('*.mcap'))
    ci = _chunks(src)[3]
    data = bytearray(src.read_bytes())
    mid = ci.chunk_start_offset + ci.chunk_length // 2
    data[mid:mid + 64] = bytes(64)
    bad = tmp_path / 'bad.mcap'
    bad.write_bytes(bytes(data))
    bag = read_bag(bad)
    assert not bag.truncated
    assert any('unreadable' in n and 'chunk 3' in n for n in bag.notes), bag.notes
    total = sum(bag.count(t) for t in FIXED_TOPICS)
    assert 0 < total < len(FIXED_TOPICS) * 700


# ---------------------------------------------------------------------------------------------
def test_user_mistakes_raise_bag_error(tmp_path):
    with pytest.raises(BagError, match='not found'):
        read_bag(tmp_path / 'missing')
    empty = tmp_path / 'empty_dir'
    empty.mkdir()
    with pytest.raises(BagError, match=r'no \.mcap file in .*empty_dir'):
        read_bag(empty)
    (empty / 'metadata.yaml').write_text('rosbag2_bagfile_information: {}\n')
    with pytest.raises(BagError, match=r'no \.mcap file'):
        read_bag(empty)
    sqlite = tmp_path / 'old'
    sqlite.mkdir()
    (sqlite / 'old_0.db3').write_bytes(b'SQLite format 3\0')
    with pytest.raises(BagError, match='sqlite3'):
        read_bag(sqlite)
    text = tmp_path / 'notes.txt'
    text.write_text('hello, not a bag\n' * 10)
    with pytest.raises(BagError, match='not an MCAP file'):
        read_bag(text)
    zero = tmp_path / 'zero.mcap'
    zero.write_bytes(b'')
    with pytest.raises(BagError, match='empty'):
        read_bag(zero)
    assert issubclass(BagError, Exception) and not issubclass(BagError, KeyError)


def test_mixed_frame_id_lengths_fall_back_with_a_note(tmp_path):
    frames = ['world', 'a_much_longer_frame', 'b', 'xyzzy', '']
    rng = np.random.default_rng(5)
    n = 300
    vals = rng.standard_normal((n, 6))
    with BagWriter(tmp_path / 'mixed', chunk_size=2048) as w:
        ch = w.add_topic('/mixed', 'geometry_msgs/msg/TwistStamped')
        same = w.add_topic('/same_len', 'geometry_msgs/msg/Vector3Stamped')
        for i in range(n):
            # long runs of one frame (whole chunks uniform) and chunks that mix
            f = frames[(i // 50) % len(frames)] if i < 150 else frames[i % len(frames)]
            m = make_msg('geometry_msgs/msg/TwistStamped', i * 10, f, vals[i])
            w.write(ch, serialize_message(m), T0 + i, T0 + i)
            m = make_msg('geometry_msgs/msg/Vector3Stamped', i, 'abc' if i % 2 else 'xyz',
                         vals[i, :3])
            w.write(same, serialize_message(m), T0 + i, T0 + i)
    bag = read_bag(tmp_path / 'mixed')
    np.testing.assert_array_equal(bag.values('/mixed'), vals)
    np.testing.assert_array_equal(bag.stamp('/mixed'), np.arange(n) * 10)
    np.testing.assert_array_equal(bag.values('/same_len'), vals[:, :3])
    assert bag.frame_id('/mixed') == 'world' and bag.frame_id('/same_len') == 'xyz'
    assert any('/mixed' in note and 'one by one' in note for note in bag.notes), bag.notes
    assert any('/same_len' in note and 'one by one' in note for note in bag.notes), bag.notes
    assert not bag.truncated


# ---------------------------------------------------------------------------------------------
def test_benchmark_bag_is_real_cdr_and_reads_back(tmp_path):
    """The synthetic benchmark bag: rclpy deserializes every message to what was meant."""
    from oossim_ros.wire import topics
    from oossim_ros.tools.bench_decode import same_but_padding, synthesize
    gen = synthesize(tmp_path / 'bench', minutes=0.01, rate=1000, seed=4, flush_steps=100,
                     collect=True)
    exp = gen['expected']
    assert set(exp) == {'/' + t.name.lstrip('/') for t in loop.PER_STEP}
    by_topic = {tp.topic: tp for tp in gen['templates']}
    seen = {t: 0 for t in exp}
    with open(next((tmp_path / 'bench').glob('*.mcap')), 'rb') as f:
        for _, ch, m in make_reader(f).iter_messages(log_time_order=False):
            if ch.topic not in exp:
                continue
            tp, e, i = by_topic[ch.topic], exp[ch.topic], seen[ch.topic]
            msg = deserialize_message(m.data, tp.cls)
            stamp, vals = tp.expected(msg)
            assert stamp == e['stamp'][i] and m.log_time == e['log'][i]
            assert vals == e['values'][i].tolist()
            assert same_but_padding(serialize_message(msg), m.data, tp.padding)
            if tp.frame is not None:
                assert msg.header.frame_id == tp.frame
            seen[ch.topic] += 1
    assert all(v == 600 for v in seen.values()), seen
    bag = read_bag(tmp_path / 'bench')
    assert bag.notes == []
    for t, e in exp.items():
        np.testing.assert_array_equal(bag.log_time(t), e['log'])
        np.testing.assert_array_equal(bag.stamp(t), e['stamp'])
        if bag.topics[t] in FIXED_LAYOUT:
            np.testing.assert_array_equal(bag.values(t), e['values'].reshape(600, -1))
    assert bag.count('/diagnostics') == 5 and bag.count('/oossim/parameters') == 6
    assert {'oossim', 'oossim_bench', 'oossim_nodes', 'rosbag2'} <= set(bag.metadata)


@pytest.mark.graph
def test_benchmark_cli_runs(tmp_path):
    keep = tmp_path / 'kept'
    proc = subprocess.run([sys.executable, '-m', 'oossim_ros.tools.bench_decode', '--minutes',
                           '0.02', '--mcap-ros2-limit', '2000', '--keep', str(keep)],
                          capture_output=True, text=True, cwd=ROOT, timeout=300)
    out = proc.stdout
    # exit status 1 only if the (here: extrapolated) goal is missed
    assert proc.returncode in (0, 1), out + proc.stderr
    assert 'bag_reader: read_bag + values()' in out and 'mcap_ros2' in out
    assert 'goal: 10-min 1 kHz bag analysed in < 30 s: ' in out
    assert '0 mismatches' in out and 'CDR check' in out
    assert read_bag(keep).count('/clock') == 1200


def test_reader_modules_import_no_ros_nor_each_others_private_names():
    """The reader package's layering: no ROS imports, and no module reaches a private name
    (``_x``) of another: imports and attribute access other than on ``self``."""
    import ast
    ros = ('rclpy', 'rosbag2_py', 'rosidl_runtime_py', 'geometry_msgs', 'std_msgs',
           'diagnostic_msgs', 'sensor_msgs', 'rosgraph_msgs', 'builtin_interfaces')
    modules = sorted((ROOT / 'oossim_ros' / 'wire' / 'bag_reader').glob('*.py'))
    assert {p.stem for p in modules} >= {'records', 'chunks', 'fixed_layout', 'bag_data'}
    for path in modules:
        for node in ast.walk(ast.parse(path.read_text(encoding='utf-8'))):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                names = [a.name for a in node.names]
                top = [node.module] if isinstance(node, ast.ImportFrom) else names
                assert not any((m or '').split('.')[0] in ros for m in top), (path.name, top)
                if isinstance(node, ast.ImportFrom):
                    assert not any(n.startswith('_') for n in names), (path.name, names)
            elif (isinstance(node, ast.Attribute) and node.attr.startswith('_')
                  and not node.attr.startswith('__')):
                assert isinstance(node.value, ast.Name) and node.value.id == 'self', \
                    (path.name, node.lineno, node.attr)
