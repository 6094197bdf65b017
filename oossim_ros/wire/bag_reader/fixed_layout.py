"""Message records to columns: log time, ``header.stamp`` and, for the fixed-layout types
(:data:`FIXED_LAYOUT`, from ``topics.LAYOUTS``: the stamped geometry_msgs types, Clock and
the graph's ``oossim_interfaces`` records, a header and float64s only), the float64s.

Fast path: the records of one channel in one batch are gathered in one numpy fancy-indexing
step (offset = message index entry) and viewed through a structured dtype (record header,
CDR encapsulation, ``header.stamp``, ``frame_id``, float64s; CDR alignment relative to the
byte after the 4-byte encapsulation header), then written straight into the result arrays.
That needs the messages to have the same size and frame_id (checked per batch); otherwise
the slow path decodes them one by one.  Other types keep only log times (and header stamps,
if the header is the first field).
"""

from __future__ import annotations

import struct
from functools import lru_cache
from typing import Any

import numpy as np

from oossim_ros.wire import topics as _topics
from oossim_ros.wire.bag_reader.columns import Columns
from oossim_ros.wire.bag_reader.records import LOG_AT, MSG_HEAD, U32, U64, records_view

_NS = 1_000_000_000
_CDR_LE, _CDR_BE = b'\x00\x01', b'\x00\x00'

# Analysis-facing column order of values() where it differs from the CDR order of
# topics.LAYOUTS (the one table of message layouts): a pose's quaternion comes w first, as
# everywhere in the analysis (rotation.py, energy.rotation_matrices, fidelity); the CDR has
# x y z w.
_COLUMNS: dict[str, tuple[str, ...]] = {
    'geometry_msgs/msg/PoseStamped': ('x', 'y', 'z', 'qw', 'qx', 'qy', 'qz'),
}


def _layouts() -> tuple[dict[str, tuple[str, ...]], dict[str, list[int]]]:
    layout: dict[str, tuple[str, ...]] = {}
    reorder: dict[str, list[int]] = {}
    for typ, cdr in _topics.LAYOUTS.items():
        cols = _COLUMNS.get(typ, cdr)
        if sorted(cols) != sorted(cdr):
            raise AssertionError(f'{typ}: columns {cols} are not a permutation of the CDR '
                                 f'fields {cdr}')
        layout[typ] = tuple(cols)
        if tuple(cols) != tuple(cdr):
            reorder[typ] = [cdr.index(c) for c in cols]   # column j = CDR value reorder[j]
    layout['rosgraph_msgs/msg/Clock'] = ()
    return layout, reorder


# type -> column names of values(): topics.LAYOUTS, reordered as _COLUMNS says (_REORDER:
# the CDR index of each column).
FIXED_LAYOUT, _REORDER = _layouts()
_NO_HEADER = frozenset({'rosgraph_msgs/msg/Clock'})  # clock: builtin_interfaces/Time first


def _header_first(schema_text: str) -> bool:
    """Whether the first field of a ros2msg definition is a std_msgs/Header."""
    own = schema_text.split('\n' + '=' * 80, 1)[0]
    for line in own.splitlines():
        line = line.split('#', 1)[0].strip()
        if not line:
            continue
        tokens = line.split()
        if len(tokens) >= 2 and '=' in tokens[1]:
            continue  # a constant
        return tokens[0] in ('Header', 'std_msgs/Header', 'std_msgs/msg/Header')
    return False


def _has_header(typ: str, schema: tuple[str, str, bytes] | None, encoding: str) -> bool:
    """Whether CDR messages of ``typ`` start with a std_msgs/Header (Clock: its
    builtin_interfaces/Time is read as the stamp)."""
    if typ in FIXED_LAYOUT:
        val = typ not in _NO_HEADER
    else:
        val = bool(schema) and schema[1] == 'ros2msg' and \
            _header_first(schema[2].decode('utf-8', 'replace'))
    return val and encoding == 'cdr'


def new_columns(typ: str, schema: tuple[str, str, bytes] | None, encoding: str) -> Columns:
    """Empty columns for a topic of ``typ`` (``schema``: (name, encoding, data) or None):
    values if it is a fixed-layout CDR type, stamps if its messages start with a header."""
    fixed = typ in FIXED_LAYOUT and encoding == 'cdr'
    return Columns(typ, fixed, _has_header(typ, schema, encoding),
                   len(FIXED_LAYOUT[typ]) if fixed else 0)


def _align8(n: int) -> int:
    return (n + 7) & ~7


_LOG_DT = np.dtype({'names': ['log'], 'formats': ['<u8'], 'offsets': [LOG_AT],
                    'itemsize': LOG_AT + 8})
_STAMP_DT = np.dtype({'names': ['log', 'e0', 'e1', 'sec', 'nsec'],
                      'formats': ['<u8', 'u1', 'u1', '<i4', '<u4'],
                      'offsets': [LOG_AT, MSG_HEAD, MSG_HEAD + 1, MSG_HEAD + 4,
                                  MSG_HEAD + 8], 'itemsize': MSG_HEAD + 12})


@lru_cache(maxsize=256)
def _fixed_dtype(n_values: int, header: bool, slen: int, reclen: int) -> np.dtype:
    """Structured view of one whole message record of a fixed-layout type."""
    base = MSG_HEAD + 4  # CDR alignment is relative to the byte after the encapsulation
    names = ['log', 'e0', 'e1', 'sec', 'nsec']
    formats: list[Any] = ['<u8', 'u1', 'u1', '<i4', '<u4']
    offsets = [LOG_AT, MSG_HEAD, MSG_HEAD + 1, base, base + 4]
    vals = base + 8
    if header:
        names.append('slen')
        formats.append('<u4')
        offsets.append(base + 8)
        if slen:
            names.append('frame')
            formats.append(('u1', (slen,)))
            offsets.append(base + 12)
        vals = base + _align8(12 + slen)
    if n_values:
        names.append('v')
        formats.append(('<f8', (n_values,)))
        offsets.append(vals)
    return np.dtype({'names': names, 'formats': formats, 'offsets': offsets,
                     'itemsize': 9 + reclen})


def _decode_header(raw, d0: int, d1: int, header: bool):
    """(endian, sec, nanosec, frame_id, offset of the next 8-aligned field) of one CDR message."""
    enc = bytes(raw[d0:d0 + 2])
    if enc == _CDR_LE:
        e = '<'
    elif enc == _CDR_BE:
        e = '>'
    else:
        raise ValueError(f'unsupported CDR encapsulation {enc.hex()}')
    base = d0 + 4
    if base + 8 > d1:
        raise ValueError('message too short')
    sec, nsec = struct.unpack_from(e + 'iI', raw, base)
    if not header:
        return e, sec, nsec, '', base + 8
    if base + 12 > d1:
        raise ValueError('message too short')
    (slen,) = struct.unpack_from(e + 'I', raw, base + 8)
    if base + 12 + slen > d1:
        raise ValueError('frame_id runs past the message')
    frame = bytes(raw[base + 12:base + 12 + slen]).split(b'\x00', 1)[0]
    return e, sec, nsec, frame.decode('utf-8', 'replace'), base + _align8(12 + slen)


def decode_records(acc: Columns, raw, buf, offs, rlen) -> None:
    """Append the message records at ``offs`` (lengths ``rlen``) of ``raw`` (``buf``: the same
    bytes as a uint8 array) to the topic's columns."""
    if acc.fixed:
        if not _fixed_fast(acc, raw, buf, offs, rlen):
            _fixed_slow(acc, raw, offs, rlen)
    else:
        _other(acc, raw, buf, offs, rlen)


def _fixed_fast(acc: Columns, raw, buf, offs, rlen) -> bool:
    """All messages of the channel in this batch in one gather; False if not uniform."""
    reclen = int(rlen[0])
    if np.any(rlen != reclen):
        return False
    k = acc.width
    dlen = reclen - (MSG_HEAD - 9)
    slen = 0
    if acc.header:
        if dlen < 16:
            return False
        o0 = int(offs[0])
        if bytes(raw[o0 + MSG_HEAD:o0 + MSG_HEAD + 2]) != _CDR_LE:
            return False
        (slen,) = U32.unpack_from(raw, o0 + MSG_HEAD + 12)
        if 4 + _align8(12 + slen) + 8 * k > dlen:
            return False
    elif 4 + 8 > dlen:
        return False
    dt = _fixed_dtype(k, acc.header, slen, reclen)
    rec = records_view(buf, dt)[offs]   # (np.take would copy the strided view)
    if not (np.all(rec['e0'] == 0) and np.all(rec['e1'] == 1)):
        return False
    frame = ''
    if acc.header:
        if np.any(rec['slen'] != slen):
            return False
        if slen:
            fr = rec['frame']
            if np.any(fr != fr[0]):
                return False
            frame = bytes(fr[0]).split(b'\x00', 1)[0].decode('utf-8', 'replace')
    m = len(offs)
    order = _REORDER.get(acc.type)
    s = acc.room(m)
    if s is None:   # more messages than the indexes announced: a separate piece
        stamp = rec['sec'].astype(np.int64)
        stamp *= _NS
        stamp += rec['nsec']
        acc.put(rec['log'].astype(np.int64), stamp,
                (rec['v'][:, order] if order else np.array(rec['v'])) if k else
                np.empty((m, 0)))
    else:           # straight into the result arrays
        np.copyto(acc.a_log[s], rec['log'], casting='unsafe')
        stamp = acc.a_stamp[s]
        np.multiply(rec['sec'], _NS, out=stamp, dtype=np.int64)
        np.add(stamp, rec['nsec'], out=stamp)
        if k and order:
            np.take(rec['v'], order, axis=1, out=acc.a_values[s])
        elif k:
            acc.a_values[s] = rec['v']
    acc.see_first(int(rec['log'].min()), frame)
    return True


def _fixed_slow(acc: Columns, raw, offs, rlen) -> None:
    """One message at a time (frame_id or size not constant, or unusual encoding)."""
    k = acc.width
    order = _REORDER.get(acc.type)
    logs, stamps, vals = [], [], []
    for o, ln in zip(offs.tolist(), rlen.tolist()):
        d0, d1 = o + MSG_HEAD, o + 9 + ln
        (log,) = U64.unpack_from(raw, o + LOG_AT)
        try:
            e, sec, nsec, frame, p = _decode_header(raw, d0, d1, acc.header)
            if p + 8 * k > d1:
                raise ValueError('message too short for its type')
            v = struct.unpack_from(f'{e}{k}d', raw, p)
        except (ValueError, struct.error) as exc:
            acc.bad += 1
            acc.bad_reason = str(exc)
            continue
        logs.append(log)
        stamps.append(sec * _NS + nsec)
        vals.append(v)
        acc.see_first(log, frame)
        if len(acc.slow_frames) < 8:
            acc.slow_frames.add(frame)
        if len(acc.slow_sizes) < 8:
            acc.slow_sizes.add(ln - (MSG_HEAD - 9))
    acc.slow += len(logs)
    v = np.array(vals, np.float64).reshape(len(vals), k)
    acc.put(np.array(logs, np.uint64).astype(np.int64), np.array(stamps, np.int64),
            v[:, order] if order else v)


def _other(acc: Columns, raw, buf, offs, rlen) -> None:
    """Log times (and header stamps) only; BagData.messages() decodes these on demand."""
    if acc.header and np.all(rlen >= _STAMP_DT.itemsize - 9):
        rec = records_view(buf, _STAMP_DT)[offs]
        log = rec['log'].astype(np.int64)
        stamp = rec['sec'].astype(np.int64) * _NS + rec['nsec']
        odd = np.nonzero((rec['e0'] != 0) | (rec['e1'] != 1))[0]
        for i in odd.tolist():   # not little-endian CDR: one by one
            o = int(offs[i])
            try:
                _, sec, nsec, _, _ = _decode_header(raw, o + MSG_HEAD, o + 9 + int(rlen[i]),
                                                    True)
                stamp[i] = sec * _NS + nsec
            except (ValueError, struct.error):
                stamp[i] = 0
    else:
        log = records_view(buf, _LOG_DT)[offs]['log'].astype(np.int64)
        stamp = None
        if acc.header:
            stamp = np.zeros(len(offs), np.int64)
            for i, (o, ln) in enumerate(zip(offs.tolist(), rlen.tolist())):
                try:
                    _, sec, nsec, _, _ = _decode_header(raw, o + MSG_HEAD, o + 9 + ln, True)
                    stamp[i] = sec * _NS + nsec
                except (ValueError, struct.error):
                    pass
    acc.put(log, stamp, None)
    if acc.header and len(offs):
        i = int(np.argmin(log))
        o = int(offs[i])
        try:
            frame = _decode_header(raw, o + MSG_HEAD, o + 9 + int(rlen[i]), True)[3]
        except (ValueError, struct.error):
            frame = ''
        acc.see_first(int(log[i]), frame)
