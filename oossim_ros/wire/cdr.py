"""CDR (XCDR1, little endian, as Fast DDS writes ROS 2 messages) of the loop's fixed-layout
messages, without building Python message objects. Pure (struct only).

A stamped geometry message (WrenchStamped, TwistStamped, AccelStamped, Vector3Stamped,
PoseStamped) is, after the 4-byte encapsulation header, ``int32 sec, uint32 nanosec,
uint32 len, frame_id + NUL`` (the header), zero padding to a multiple of 8 (alignment
counts from the byte after the encapsulation), then its float64 fields in message order
(PoseStamped: position x, y, z, orientation x, y, z, w). rclpy publishes such bytes as
is and hands them over raw (``raw=True``): this saves creating ~6 Python objects per
message each way. ``test_cdr`` checks the encodings against rclpy (byte for byte but
for the padding, which rclpy leaves uninitialised) and rosbags.
"""

from __future__ import annotations

import struct
from functools import lru_cache
from typing import NamedTuple, Sequence

import numpy as np

ENCAPSULATION_LE = b'\x00\x01\x00\x00'     # CDR_LE, options 0
_NS = 1_000_000_000


class CdrError(ValueError):
    """Bytes that are not a message of the expected layout."""


class Stamped(NamedTuple):
    stamp_ns: int
    frame_id: str
    values: np.ndarray                        # the float64 fields, message order


def _pad8(n: int) -> int:
    return -n % 8


@lru_cache(maxsize=256)
def _stamped_struct(frame_bytes: int, n_values: int, endian: str = '<') -> struct.Struct:
    # frame_bytes includes the NUL; after the encapsulation: 12 + frame_bytes, then pad
    return struct.Struct(f'{endian}4xiII{frame_bytes}s{_pad8(12 + frame_bytes)}x{n_values}d')


def encode_stamped(stamp_ns: int, frame_id: str, values: Sequence[float]) -> bytes:
    sec, nsec = divmod(int(stamp_ns), _NS)
    frame = frame_id.encode() + b'\0'
    st = _stamped_struct(len(frame), len(values))
    buf = bytearray(st.size)
    st.pack_into(buf, 0, sec, nsec, len(frame), frame, *values)
    buf[:4] = ENCAPSULATION_LE
    return bytes(buf)


def decode_stamped(data: bytes, n_values: int) -> Stamped:
    """The stamp, frame_id and ``n_values`` float64s of a stamped message; CdrError if
    the bytes do not hold exactly that."""
    if len(data) < 16 or data[0] != 0 or data[1] not in (0, 1):
        raise CdrError('not a CDR message')
    endian = '<' if data[1] == 1 else '>'
    sec, nsec, flen = struct.unpack_from(endian + 'iII', data, 4)
    st = _stamped_struct(flen, n_values, endian) if 0 < flen < 256 else None
    if st is None or len(data) < st.size:
        raise CdrError(f'{len(data)} bytes do not hold a header and {n_values} float64s')
    fields = st.unpack_from(data, 0)
    frame = fields[3]
    if frame[-1:] != b'\0':
        raise CdrError('frame_id is not NUL-terminated')
    return Stamped(sec * _NS + nsec, frame[:-1].decode('utf-8', 'replace'),
                   np.array(fields[4:], dtype=float))


def stamp_of(data: bytes) -> int:
    """The stamp (ns) of a message that starts with a header or a time (Clock)."""
    if len(data) < 12 or data[0] != 0 or data[1] not in (0, 1):
        raise CdrError('not a CDR message with a stamp')
    sec, nsec = struct.unpack_from('<iI' if data[1] == 1 else '>iI', data, 4)
    return sec * _NS + nsec


def encode_clock(stamp_ns: int) -> bytes:
    """rosgraph_msgs/Clock."""
    sec, nsec = divmod(int(stamp_ns), _NS)
    return ENCAPSULATION_LE + struct.pack('<iI', sec, nsec)


def encode_joint_state(stamp_ns: int, frame_id: str, names: Sequence[str],
                       position: Sequence[float], velocity: Sequence[float],
                       effort: Sequence[float] = ()) -> bytes:
    """sensor_msgs/JointState: header, string[] name, float64[] position, velocity,
    effort (sequences: uint32 count, 4-aligned; float64 elements 8-aligned)."""
    sec, nsec = divmod(int(stamp_ns), _NS)
    out = bytearray()

    def align(n: int) -> None:
        out.extend(b'\0' * (-len(out) % n))

    def string(s: str) -> None:
        b = s.encode() + b'\0'
        align(4)
        out.extend(struct.pack('<I', len(b)))
        out.extend(b)

    out.extend(struct.pack('<iI', sec, nsec))
    string(frame_id)
    align(4)
    out.extend(struct.pack('<I', len(names)))
    for n in names:
        string(n)
    for seq in (position, velocity, effort):
        align(4)
        out.extend(struct.pack('<I', len(seq)))
        if len(seq):                  # (as on the wire: no alignment for no elements)
            align(8)
            out.extend(struct.pack(f'<{len(seq)}d', *seq))
    return ENCAPSULATION_LE + bytes(out)


class _Writer:
    """XCDR1 little endian after the encapsulation header: each primitive aligned to its
    size, counted from the byte after the header; strings uint32 length (with the NUL) +
    bytes; sequences uint32 count + elements (no alignment for no elements)."""

    def __init__(self):
        self.out = bytearray()

    def align(self, n: int) -> None:
        self.out.extend(b'\0' * (-len(self.out) % n))

    def pack(self, fmt: str, *values, align: int) -> None:
        self.align(align)
        self.out.extend(struct.pack('<' + fmt, *values))

    def string(self, s: str) -> None:
        b = s.encode() + b'\0'
        self.pack('I', len(b), align=4)
        self.out.extend(b)

    def time(self, ns: int) -> None:
        sec, nsec = divmod(int(ns), _NS)
        self.pack('iI', sec, nsec, align=4)


# visualization_msgs/Marker types (the kinds of ``display.scene.Shape``)
MARKER_TYPES = {'arrow': 0, 'cube': 1, 'sphere': 2, 'cylinder': 3, 'line_strip': 4,
                'line_list': 5, 'text': 9}


def encode_marker_array(stamp_ns: int, frame_id: str, markers) -> bytes:
    """visualization_msgs/MarkerArray (Jazzy: Marker with texture, uv_coordinates and
    mesh_file, all left empty) of ``markers``: objects with ns, id, kind (a key of
    MARKER_TYPES), position, quaternion (w, x, y, z), scale, color (r, g, b, a), points
    and text (``display.scene.Shape``); action ADD, lifetime 0 (until replaced), not
    frame-locked, every marker stamped ``stamp_ns`` in ``frame_id``."""
    w = _Writer()
    w.pack('I', len(markers), align=4)
    for m in markers:
        w.time(stamp_ns)
        w.string(frame_id)
        w.string(m.ns)
        w.pack('iii', int(m.id), MARKER_TYPES[m.kind], 0, align=4)
        q = m.quaternion
        w.pack('7d', *m.position, q[1], q[2], q[3], q[0], align=8)      # pose: x y z w
        w.pack('3d', *m.scale, align=8)
        w.pack('4f', *m.color, align=4)
        w.pack('iI', 0, 0, align=4)                 # lifetime
        w.pack('?', False, align=1)                 # frame_locked
        w.pack('I', len(m.points), align=4)
        if len(m.points):
            w.pack(f'{3 * len(m.points)}d', *(c for p in m.points for c in p), align=8)
        w.pack('I', 0, align=4)                     # colors
        w.string('')                                # texture_resource
        w.time(0)                                   # texture: header, format, data
        w.string('')
        w.string('')
        w.pack('I', 0, align=4)
        w.pack('I', 0, align=4)                     # uv_coordinates
        w.string(m.text)
        w.string('')                                # mesh_resource
        w.string('')                                # mesh_file: filename, data
        w.pack('I', 0, align=4)
        w.pack('?', False, align=1)                 # mesh_use_embedded_materials
    return ENCAPSULATION_LE + bytes(w.out)


def encode_string(text: str) -> bytes:
    """std_msgs/String."""
    w = _Writer()
    w.string(text)
    return ENCAPSULATION_LE + bytes(w.out)
