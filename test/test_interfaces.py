"""oossim_interfaces: built by scripts/venv.sh into the venv and usable from it as is
(import, real middleware between processes, bags that rosbags and mcap_ros2 decode)."""

from __future__ import annotations

import inspect
import os
import re
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
from ament_index_python.packages import get_package_share_directory, get_resource
from mcap.reader import make_reader
from mcap_ros2.reader import read_ros2_messages
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.highlevel import AnyReader

import oossim_interfaces.msg as iface
from conftest import next_domain_id
from oossim_interfaces.msg import PlantRecord, TdpaRecord
from oossim_ros.wire.bag_writer import BagWriter, message_definition, type_hash
from test_bag_writer import plain

VENV = Path(sys.prefix)
TYPES = ['SatelliteRecord', 'DelayRecord', 'TdpaRecord', 'PlantRecord', 'ArmState', 'ArmCommand']
T0 = 1_700_000_000_000_000_000


def domain_id() -> int:
    """OOSSIM_DOMAIN_ID if set (to keep a session's runs on its own domains), else the
    tests' pid-based one (215-232, see conftest)."""
    return int(os.environ.get('OOSSIM_DOMAIN_ID') or next_domain_id())


def test_imports_from_the_venv():
    path = Path(iface.__file__).resolve()
    assert path.is_relative_to(VENV.resolve() / 'lib'), path
    found = sorted(n for n, c in vars(iface).items() if inspect.isclass(c))
    assert found == sorted(TYPES)
    for name in TYPES:
        cls = getattr(iface, name)
        type(cls).__import_type_support__()   # the C extension and the libraries it links
        assert type(cls)._TYPE_SUPPORT is not None, name
    # an ament package in the venv prefix (ros2 run / ros2 interface resolve it so)
    assert Path(get_package_share_directory('oossim_interfaces')) == VENV / 'share/oossim_interfaces'
    content, prefix = get_resource('rosidl_interfaces', 'oossim_interfaces')
    assert Path(prefix) == VENV
    assert {f'msg/{t}.msg' for t in TYPES} <= set(content.split())


@pytest.mark.graph
def test_usable_with_nothing_set():
    """The venv's interpreter (as the node executables and `ros2 run` start it) finds the
    package and its libraries without activation, AMENT_PREFIX_PATH or LD_LIBRARY_PATH:
    the wheels' .pth bootstrap adds VENV/lib, where the build installed them."""
    code = textwrap.dedent("""
        import os, sys
        from oossim_interfaces.msg import TdpaRecord
        from rclpy.serialization import serialize_message
        m = TdpaRecord(observed=1.5)
        m.beta[5] = -2.0
        print(len(serialize_message(m)), os.environ.get('LD_LIBRARY_PATH', ''))
    """)
    env = {'PATH': '/usr/bin:/bin', 'HOME': os.environ.get('HOME', '/tmp')}
    proc = subprocess.run([str(VENV / 'bin/python'), '-c', code], env=env, capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    size, ld = proc.stdout.strip().split(maxsplit=1)
    assert int(size) > 0
    assert str(VENV / 'lib') in ld.split(os.pathsep)


def tdpa_sample() -> TdpaRecord:
    m = TdpaRecord()
    m.header.stamp.sec, m.header.stamp.nanosec = 1_700_000_123, 456_789
    m.header.frame_id = 'world'
    m.observed, m.dissipated, m.passivity = -0.25, 0.375, 0.125
    m.channel, m.plant = -1e-9, 3.0e12
    m.beta = [0.0, 0.5, 1.0, 1.5, 2.0, -2.5]
    return m


PUBLISHER = """
import sys, time
import rclpy
from rclpy.qos import QoSProfile
from rclpy.serialization import deserialize_message
from oossim_interfaces.msg import PlantRecord, TdpaRecord
rclpy.init()
node = rclpy.create_node('iface_pub')
out = []
for typ, topic, data in ((TdpaRecord, 'iface_test/tdpa', sys.argv[1]),
                         (PlantRecord, 'iface_test/plant', sys.argv[2])):
    out.append((node.create_publisher(typ, topic, QoSProfile(depth=10)),
                deserialize_message(bytes.fromhex(data), typ)))
n, t_end = 0, time.monotonic() + 60
try:
    while time.monotonic() < t_end:   # until stopped (SIGINT), at most 60 s
        for pub, msg in out:
            pub.publish(msg)
        n += 1
        time.sleep(0.05)
except KeyboardInterrupt:
    pass
print(n, flush=True)
node.destroy_node()
rclpy.try_shutdown()
"""

SUBSCRIBER = """
import time
import rclpy
from rclpy.qos import QoSProfile
from oossim_interfaces.msg import PlantRecord, TdpaRecord
rclpy.init()
node = rclpy.create_node('iface_sub')
got = {}
for typ, topic in ((TdpaRecord, 'iface_test/tdpa'), (PlantRecord, 'iface_test/plant')):
    node.create_subscription(typ, topic, lambda raw, t=topic: got.setdefault(t, raw),
                             QoSProfile(depth=10), raw=True)
t_end = time.monotonic() + 45
while len(got) < 2 and time.monotonic() < t_end:
    rclpy.spin_once(node, timeout_sec=0.1)
for topic in ('iface_test/tdpa', 'iface_test/plant'):
    print(got[topic].hex() if topic in got else 'none', flush=True)
node.destroy_node()
rclpy.try_shutdown()
"""


def sent_plant() -> PlantRecord:
    m = PlantRecord()
    m.header.stamp.sec, m.header.stamp.nanosec = 1_700_000_100, 7
    m.header.frame_id = 'world_2'
    m.contact_wrench.force.x, m.contact_wrench.torque.y = 25.0, 5.25
    m.joint_position = [0.1 * j for j in range(6)]
    m.joint_velocity = [-0.5 * j for j in range(6)]
    m.command_age = 0.003
    return m


@pytest.fixture(scope='module')
def wire():
    """{'tdpa', 'plant'}: raw CDR that a subscription in one process received from an
    rclpy publisher in another (Fast DDS, own domain, localhost), and the publisher's count."""
    from oossim_ros.ros.middleware import shm_clean
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id()),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    since = time.time() - 1
    sub = subprocess.Popen([sys.executable, '-c', SUBSCRIBER], env=env, text=True,
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    pub = subprocess.Popen([sys.executable, '-c', PUBLISHER, serialize_message(tdpa_sample()).hex(),
                            serialize_message(sent_plant()).hex()],
                           env=env, text=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        sub_out, sub_err = sub.communicate(timeout=60)
    finally:
        for p in (sub, pub):
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        try:
            pub_out, pub_err = pub.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            pub.kill()
            pub_out, pub_err = pub.communicate()
        if sub.poll() is None:
            sub.kill()
            sub.communicate()
        shm_clean.clean(since)   # port files a stopped participant may leave
    assert sub.returncode == 0, sub_err
    assert pub.returncode == 0, pub_err
    assert int(pub_out.split()[-1]) >= 1
    tdpa, plant = sub_out.split()[-2:]        # (the middleware may log lines before)
    assert 'none' not in (tdpa, plant), sub_out   # nothing arrived in 45 s
    return {'tdpa': bytes.fromhex(tdpa), 'plant': bytes.fromhex(plant)}


@pytest.mark.graph
def test_tdpa_record_between_processes(wire):
    """An rclpy publisher and a raw subscription, each its own process: same fields (the
    bytes themselves differ in the alignment padding, which is not initialised)."""
    sent = tdpa_sample()
    assert len(wire['tdpa']) == len(serialize_message(sent))
    assert plain(deserialize_message(wire['tdpa'], TdpaRecord)) == plain(sent)


def plant_samples() -> list[PlantRecord]:
    out = []
    for i in range(3):
        m = PlantRecord()
        m.header.stamp.sec, m.header.stamp.nanosec = 1_700_000_000 + i, 1000 * i
        m.header.frame_id = f'world_{i}'
        m.joint_position = [0.1 * j - i for j in range(6)]
        m.joint_velocity = [-1.0 / (j + 1) for j in range(6)]
        m.contact_wrench.force.x, m.contact_wrench.force.z = 12.5 * i, -1e-300
        m.contact_wrench.torque.y = 3.25 + i
        m.command_age = 0.001 * (i + 1)
        out.append(m)
    return out


def write_plant_bag(bag: Path, raw: list[bytes]) -> None:
    with BagWriter(bag) as w:
        cid = w.add_topic('/robot/record', 'oossim_interfaces/msg/PlantRecord')
        for i, data in enumerate(raw):
            w.write(cid, data, T0 + i * 1000, T0 + i * 1000)


def read_plant_bag(bag: Path) -> tuple[list, list]:
    """(rosbags' messages, mcap_ros2's messages); rosbags' AnyReader registers the types
    from the bag's schema, and refuses the bag if its own RIHS01 of them differs from the
    recorded hash."""
    with AnyReader([bag]) as reader:
        (conn,) = reader.connections
        assert conn.msgtype == 'oossim_interfaces/msg/PlantRecord'
        assert conn.digest == type_hash(conn.msgtype)
        assert reader.typestore.hash_rihs01(conn.msgtype) == conn.digest
        by_rosbags = [reader.deserialize(raw, conn.msgtype) for _, _, raw in reader.messages()]
    by_mcap_ros2 = [m.ros_msg for m in read_ros2_messages(str(next(bag.glob('*.mcap'))))]
    return by_rosbags, by_mcap_ros2


def test_bag_with_plant_record_decodes(tmp_path):
    """Bag schema and type hash of a custom type: rosbags and mcap_ros2 both decode every
    field."""
    type_name = 'oossim_interfaces/msg/PlantRecord'
    msgs = plant_samples()
    bag = tmp_path / 'plant'
    write_plant_bag(bag, [serialize_message(m) for m in msgs])

    definition = message_definition(type_name)
    assert definition.startswith((VENV / 'share/oossim_interfaces/msg/PlantRecord.msg')
                                 .read_text())
    for dep in ('std_msgs/Header', 'builtin_interfaces/Time', 'geometry_msgs/Wrench',
                'geometry_msgs/Vector3'):
        assert f'\nMSG: {dep}\n' in definition, dep
    digest = type_hash(type_name)
    assert re.fullmatch(r'RIHS01_[0-9a-f]{64}', digest)
    with open(bag / 'plant_0.mcap', 'rb') as f:
        summary = make_reader(f).get_summary()
    (schema,) = summary.schemas.values()
    assert schema.name == type_name and schema.encoding == 'ros2msg'
    assert schema.data.decode() == definition
    (channel,) = summary.channels.values()
    assert channel.metadata['topic_type_hash'] == digest

    by_rosbags, decoded = read_plant_bag(bag)
    assert [plain(m) for m in by_rosbags] == [plain(m) for m in msgs]
    assert [plain(m) for m in decoded] == [plain(m) for m in msgs]
    assert all(isinstance(plain(m)['command_age'], float) for m in decoded)


@pytest.mark.graph
def test_bag_of_a_received_plant_record(tmp_path, wire):
    """What the recorder writes: the bytes as received from another process."""
    bag = tmp_path / 'received'
    write_plant_bag(bag, [wire['plant']])
    by_rosbags, by_mcap_ros2 = read_plant_bag(bag)
    want = plain(sent_plant())
    assert [plain(m) for m in by_rosbags] == [plain(m) for m in by_mcap_ros2] == [want]


@pytest.mark.parametrize('name', TYPES)
def test_every_type_has_schema_and_hash(name):
    """The bag writer's schema text and RIHS01 (from the installed .json) for each type
    agree: rosbags' own hash of the types parsed from that text is the same."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore
    full = f'oossim_interfaces/msg/{name}'
    definition = message_definition(full)
    assert '\nMSG: std_msgs/Header\n' in definition
    store = get_typestore(Stores.EMPTY)
    store.register(get_types_from_msg(definition, full))
    assert type_hash(full) == store.hash_rihs01(full)


def test_cmake_exports_name_no_build_machine_paths():
    """scripts/fix_ros_cmake_paths.py (run by the set-up) left no path of the wheels'
    build machine in the venv's CMake files, and the include dirs they name exist."""
    files = sorted(VENV.glob('share/*/cmake/*.cmake'))
    py_exports = [f for f in files if f.name.endswith('__rosidl_generator_pyExport.cmake')]
    assert len(py_exports) >= 15, py_exports   # std_msgs, geometry_msgs, ... and ours
    assert [str(f) for f in files if '/opt/python/' in f.read_text()] == []
    for f in py_exports:
        for m in re.finditer(r'INTERFACE_INCLUDE_DIRECTORIES "([^"]*)"', f.read_text()):
            for d in m.group(1).split(';'):
                if '${' not in d:
                    assert Path(d).is_dir(), (f.name, d)
