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


ENCAPSULATION_LE = b'\x00\x01\x00\x00'     # CDR_LE, options 0
_NS = 1_000_000_000


class CdrError(ValueError):
    """Bytes that are not a message of the expected layout."""


class Stamped(NamedTuple):
    stamp_ns: int
    frame_id: str
    values: tuple[float, ...]                 # the float64 fields, message order


def _pad8(n: int) -> int:
    return -n % 8


@lru_cache(maxsize=256)
def _stamped_struct(frame_bytes: int, n_values: int, endian: str = '<') -> struct.Struct:
    # frame_bytes includes the NUL; after the encapsulation: 12 + frame_bytes, then pad
    return struct.Struct(f'{endian}4xiII{frame_bytes}s{_pad8(12 + frame_bytes)}x{n_values}d')


@lru_cache(maxsize=256)
def _encoder(frame_id: str, n_values: int):
    """(struct with the encapsulation header, frame bytes) of one frame and field count."""
    frame = frame_id.encode() + b'\0'
    return (struct.Struct(f'<4siII{len(frame)}s{_pad8(12 + len(frame))}x{n_values}d'), frame)


def encode_stamped(stamp_ns: int, frame_id: str, values: Sequence[float]) -> bytes:
    sec, nsec = divmod(int(stamp_ns), _NS)
    st, frame = _encoder(frame_id, len(values))
    return st.pack(ENCAPSULATION_LE, sec, nsec, len(frame), frame, *values)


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
    return Stamped(sec * _NS + nsec, frame[:-1].decode('utf-8', 'replace'), fields[4:])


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


# visualization_msgs/Marker types (the kinds of ``display.scene.Shape``)
MARKER_TYPES = {'arrow': 0, 'cube': 1, 'sphere': 2, 'cylinder': 3, 'line_strip': 4,
                'line_list': 5, 'text': 9}


def _cdr_string(text: str) -> bytes:
    """A string's CDR bytes (length with the NUL, bytes, NUL), to be written 4-aligned."""
    b = text.encode() + b'\0'
    return struct.pack('<I', len(b)) + b


_EMPTY = _cdr_string('')
# A marker's fields from ``colors`` to ``uv_coordinates``, all left empty: colors [],
# texture_resource '', texture (header stamp 0, frame_id '', format '', data []), uv [].
# Written 4-aligned; every piece is a multiple of 4 bytes long but the 5-byte strings,
# hence the pads (3 bytes after each '').
_MIDDLE = (struct.pack('<I', 0) + _EMPTY + b'\0' * 3 + struct.pack('<iI', 0, 0) + _EMPTY +
           b'\0' * 3 + _EMPTY + b'\0' * 3 + struct.pack('<II', 0, 0))
_POSE = struct.Struct('<10d4fiI?')       # pose (x y z, qx qy qz qw), scale, color, lifetime,
#                                          frame_locked


def encode_marker_array(stamp_ns: int, frame_id: str, markers) -> bytes:
    """visualization_msgs/MarkerArray (Jazzy: Marker with texture, uv_coordinates and
    mesh_file, all left empty) of ``markers``: objects with ns, id, kind (a key of
    MARKER_TYPES), position, quaternion (w, x, y, z), scale, color (r, g, b, a), points
    and text (``display.scene.Shape``); action ADD, lifetime 0 (until replaced), not
    frame-locked, every marker stamped ``stamp_ns`` in ``frame_id``."""
    sec, nsec = divmod(int(stamp_ns), _NS)
    header = struct.pack('<iI', sec, nsec) + _cdr_string(frame_id)
    out = bytearray(struct.pack('<I', len(markers)))

    def pad(n: int) -> None:
        out.extend(b'\0' * (-len(out) % n))

    for m in markers:
        pad(4)
        out += header
        pad(4)
        out += _cdr_string(m.ns)
        pad(4)
        out += struct.pack('<iii', int(m.id), MARKER_TYPES[m.kind], 0)
        pad(8)
        q = m.quaternion
        out += _POSE.pack(*m.position, q[1], q[2], q[3], q[0], *m.scale, *m.color, 0, 0,
                          False)
        pad(4)
        out += struct.pack('<I', len(m.points))
        if len(m.points):
            pad(8)
            out += struct.pack(f'<{3 * len(m.points)}d', *(c for p in m.points for c in p))
        out += _MIDDLE
        out += _cdr_string(m.text)
        pad(4)
        out += _EMPTY                                   # mesh_resource
        pad(4)
        out += _EMPTY                                   # mesh_file: filename, data []
        pad(4)
        out += b'\0\0\0\0\0'                          # (data count), mesh_use_embedded_materials
    return ENCAPSULATION_LE + bytes(out)

