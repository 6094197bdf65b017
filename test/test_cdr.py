"""The hand-written CDR of the loop's messages equals rclpy's, both ways: byte for byte
but for the alignment padding, which rclpy leaves uninitialised and we write as zeros."""

import math

import numpy as np
import pytest
from geometry_msgs.msg import (AccelStamped, PoseStamped, TwistStamped, Vector3Stamped,
                               WrenchStamped)
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.typesys import Stores, get_typestore
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from oossim_ros.wire import cdr

ROSBAGS = get_typestore(Stores.ROS2_JAZZY)

STAMP = 12 * 1_000_000_000 + 345_678_901


def _stamped(cls, frame, values):
    m = cls()
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(STAMP, 1_000_000_000)
    m.header.frame_id = frame
    if cls is PoseStamped:
        p, q = m.pose.position, m.pose.orientation
        p.x, p.y, p.z, q.x, q.y, q.z, q.w = values
    elif cls is Vector3Stamped:
        m.vector.x, m.vector.y, m.vector.z = values
    else:
        body = {WrenchStamped: ('wrench', 'force', 'torque'),
                TwistStamped: ('twist', 'linear', 'angular'),
                AccelStamped: ('accel', 'linear', 'angular')}[cls]
        outer = getattr(m, body[0])
        a, b = getattr(outer, body[1]), getattr(outer, body[2])
        a.x, a.y, a.z, b.x, b.y, b.z = values
    return m


@pytest.mark.parametrize('cls,n', [(WrenchStamped, 6), (TwistStamped, 6), (AccelStamped, 6),
                                   (Vector3Stamped, 3), (PoseStamped, 7)])
@pytest.mark.parametrize('frame', ['', 'w', 'world', 'ft_sensor', 'satellite', 'a' * 13])
def test_stamped_messages_match_rclpy(cls, n, frame):
    values = [0.1 * (i + 1) * (-1) ** i for i in range(n)]
    values[0] = math.pi
    ref = serialize_message(_stamped(cls, frame, values))
    ours = cdr.encode_stamped(STAMP, frame, values)
    pad0 = 4 + 12 + len(frame) + 1
    pad1 = pad0 + (-(12 + len(frame) + 1)) % 8
    assert len(ours) == len(ref)
    assert ours[:pad0] == ref[:pad0] and ours[pad1:] == ref[pad1:]
    assert ours[pad0:pad1] == bytes(pad1 - pad0)
    back = cdr.decode_stamped(ref, n)
    assert back.stamp_ns == STAMP and back.frame_id == frame
    np.testing.assert_array_equal(back.values, values)
    # what rclpy makes of our bytes
    msg = deserialize_message(ours, cls)
    assert msg.header.frame_id == frame and msg.header.stamp.nanosec == 345_678_901


def test_decode_rejects_bytes_of_another_layout():
    twist = cdr.encode_stamped(STAMP, 'world', [1.0] * 6)
    with pytest.raises(cdr.CdrError):
        cdr.decode_stamped(twist[:-8], 6)                    # truncated
    with pytest.raises(cdr.CdrError):
        cdr.decode_stamped(b'\x07' + twist[1:], 6)           # not CDR
    with pytest.raises(cdr.CdrError):
        cdr.decode_stamped(twist[:12] + b'\xff\xff\x00\x00' + twist[16:], 6)  # frame length
    assert len(cdr.decode_stamped(twist, 3).values) == 3     # a prefix is still readable


def test_clock_and_joint_state_match_rclpy():
    c = Clock()
    c.clock.sec, c.clock.nanosec = divmod(STAMP, 1_000_000_000)
    assert cdr.encode_clock(STAMP) == serialize_message(c)
    for names in ([], ['a1'], ['a1', 'a2', 'a3', 'a4', 'a5', 'a6'], ['x', 'slide_y_long']):
        js = JointState()
        js.header.stamp.sec, js.header.stamp.nanosec = divmod(STAMP, 1_000_000_000)
        js.header.frame_id = 'world'
        js.name = names
        js.position = [0.5 * i for i in range(len(names))]
        js.velocity = [-0.25 * i for i in range(len(names))]
        ours = cdr.encode_joint_state(STAMP, 'world', names, js.position, js.velocity)
        # rosbags (an independent implementation) writes the same bytes; rclpy's
        # serialize_message pads the empty effort sequence, which the wire does not
        ref = ROSBAGS.serialize_cdr(ROSBAGS.types['sensor_msgs/msg/JointState'](
            header=ROSBAGS.types['std_msgs/msg/Header'](
                stamp=ROSBAGS.types['builtin_interfaces/msg/Time'](sec=12, nanosec=345_678_901),
                frame_id='world'),
            name=names, position=np.array(js.position, float),
            velocity=np.array(js.velocity, float), effort=np.zeros(0)),
            'sensor_msgs/msg/JointState')
        assert ours == bytes(ref), names
        back = deserialize_message(ours, JointState)
        assert back.header.frame_id == 'world' and back.header.stamp.sec == 12
        assert list(back.name) == names and list(back.position) == list(js.position)
        assert list(back.velocity) == list(js.velocity) and len(back.effort) == 0


def test_stamp_of_reads_headers_and_clocks():
    c = Clock()
    c.clock.sec, c.clock.nanosec = divmod(STAMP, 1_000_000_000)
    assert cdr.stamp_of(serialize_message(c)) == STAMP
    js = JointState()
    js.header.stamp.sec, js.header.stamp.nanosec = 7, 5
    assert cdr.stamp_of(serialize_message(js)) == 7_000_000_005
    assert cdr.stamp_of(cdr.encode_stamped(STAMP, 'world', [1.0] * 6)) == STAMP
    with pytest.raises(cdr.CdrError):
        cdr.stamp_of(b'\x00\x01\x00\x00\x01')


@pytest.mark.parametrize('type_name', ['SatelliteRecord', 'DelayRecord', 'TdpaRecord',
                                       'PlantRecord'])
def test_records_match_rclpy(type_name):
    """The records are a header and float64s: encode_stamped writes them as rclpy does, in
    the order topics.LAYOUTS names their fields."""
    import oossim_interfaces.msg as records
    from oossim_ros.wire import topics
    names = topics.LAYOUTS[f'oossim_interfaces/msg/{type_name}']
    values = [0.5 * (i + 1) * (-1) ** i for i in range(len(names))]
    m = getattr(records, type_name)()
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(STAMP, 1_000_000_000)
    m.header.frame_id = 'world'
    flat = []

    def fill(msg):
        for field in msg.get_fields_and_field_types():
            if field == 'header':
                continue
            v = getattr(msg, field)
            if hasattr(v, 'get_fields_and_field_types'):
                fill(v)
            elif hasattr(v, '__len__'):
                setattr(msg, field, values[len(flat):len(flat) + len(v)])
                flat.extend(values[len(flat):len(flat) + len(v)])
            else:
                setattr(msg, field, values[len(flat)])
                flat.append(values[len(flat)])
    fill(m)
    assert flat == values                   # the layout has exactly the message's fields
    ref = serialize_message(m)
    ours = cdr.encode_stamped(STAMP, 'world', values)
    pad0, pad1 = 4 + 12 + 6, 4 + 24            # header 'world', padding to 8
    assert len(ours) == len(ref) and ours[:pad0] == ref[:pad0] and ours[pad1:] == ref[pad1:]
    assert deserialize_message(ours, type(m)) == m
