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
