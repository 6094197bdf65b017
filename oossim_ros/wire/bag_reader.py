"""The reader of the project's rosbag2 MCAP bags (``bag_writer`` writes them), for the
analysis and the tools: every topic as numpy arrays.

``read_bag(path)`` parses the MCAP file(s) at record level, no Python object per message
(``mcap``'s ``StreamReader`` makes one per record: walking the records alone takes ~3x as
long as all of ``read_bag``):

* a sequential walk over the top-level records (magic, then ``opcode u8, length u64,
  content``) collects Schema, Channel, Chunk, Message Index and Metadata records; it needs
  no summary, so a footer-less file (recorder SIGKILLed) reads up to its last complete record;
* each chunk is decompressed (zstd / lz4 / none); the message indexes that follow it give the
  message record offsets; whatever they do not cover (schemas and channels written inside
  the chunk, messages of a missing or cut-off index) is found by scanning the gaps;
* consecutive chunks are decompressed by two worker threads into one buffer per batch
  (~32 MiB; the next batch while the current one is decoded);
* for the fixed-layout types (:data:`FIXED_LAYOUT`, from ``topics.LAYOUTS``: the stamped
  geometry_msgs types, Clock and the graph's ``oossim_interfaces`` records, a header and
  float64s only) the records of one channel in one batch
  are gathered in one numpy fancy-indexing step (offset = message index entry) and viewed
  through a structured dtype (record header, CDR encapsulation, ``header.stamp``,
  ``frame_id``, float64s; CDR alignment relative to the byte after the 4-byte encapsulation
  header), then written straight into result arrays preallocated from the index counts.
  That needs every message of the topic to have the same size and frame_id (true for this
  project; verified per batch); otherwise those messages are decoded one by one (correct,
  slower) and a note says so.

Other types (JointState, DiagnosticArray, String, ...) keep only their log times (and header
stamps, if the header is the first field); :meth:`BagData.messages` decodes them on demand
with ``mcap_ros2`` (re-reading only the chunks that hold the topic, located as above).

Arrays are sorted by log time (stable: ties keep the recorded order) and read-only (they are
the cached data; ``.copy()`` them to modify in place).  Topic names may be given with or
without the leading ``/`` (``'ft_sensor/wrench'`` finds ``'/ft_sensor/wrench'``).

No ROS imports (``mcap_ros2`` only for :meth:`BagData.messages`).
"""

from __future__ import annotations

import mmap
import re
import struct
import threading
import zlib
from collections import deque
from functools import lru_cache
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from oossim_ros.wire import topics as _topics

__all__ = ['BagData', 'BagError', 'FIXED_LAYOUT', 'read_bag']

MAGIC = b'\x89MCAP0\r\n'

# MCAP opcodes
_HEADER, _FOOTER, _SCHEMA, _CHANNEL, _MESSAGE, _CHUNK, _MESSAGE_INDEX = 1, 2, 3, 4, 5, 6, 7
_METADATA, _DATA_END = 0x0C, 0x0F

_REC = struct.Struct('<BQ')          # opcode, record length
_U16, _U32, _U64 = struct.Struct('<H'), struct.Struct('<I'), struct.Struct('<Q')
_CHUNK_HEAD = struct.Struct('<QQQI')  # message start/end time, uncompressed size, crc
_MSG_HEAD = 9 + 2 + 4 + 8 + 8        # record header + channel, sequence, log/publish time
_LOG_AT = 9 + 2 + 4                   # log_time offset within a message record
_NS = 1_000_000_000
_CDR_LE, _CDR_BE = b'\x00\x01', b'\x00\x00'
_BATCH_BYTES = 32 << 20    # decode chunks in batches of about this many (uncompressed) bytes
_AHEAD_BYTES = 64 << 20    # decompress at most this much ahead
_WORKERS = 2               # decompression threads (zstd/lz4/crc32 release the GIL)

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


class BagError(Exception):
    """A path that is not a readable bag (missing, no .mcap, not an MCAP file)."""


class _ChunkError(Exception):
    """A chunk that cannot be decompressed or parsed."""


# ---------------------------------------------------------------------------------------------
# small helpers
def _type_name(name: str) -> str:
    """``pkg/Type`` -> ``pkg/msg/Type``; other names unchanged."""
    parts = name.split('/')
    return f'{parts[0]}/msg/{parts[1]}' if len(parts) == 2 else name


def _string(buf, pos: int, end: int) -> tuple[str, int]:
    (n,) = _U32.unpack_from(buf, pos)
    if pos + 4 + n > end:
        raise ValueError('string runs past its record')
    return bytes(buf[pos + 4:pos + 4 + n]).decode('utf-8', 'replace'), pos + 4 + n


def _string_map(buf, pos: int, end: int) -> dict[str, str]:
    (n,) = _U32.unpack_from(buf, pos)
    pos += 4
    stop = pos + n
    if stop > end:
        raise ValueError('map runs past its record')
    out = {}
    while pos < stop:
        k, pos = _string(buf, pos, stop)
        v, pos = _string(buf, pos, stop)
        out[k] = v
    return out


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


_local = threading.local()   # one zstd decompressor per thread (they are not shareable)


def _zstd_into(src, dest: memoryview) -> int:
    """Decompress one zstd frame sequence ``src`` into ``dest``; returns the bytes written."""
    try:
        import zstandard
    except ImportError:
        zstandard = None
    if zstandard is not None:
        dctx = getattr(_local, 'dctx', None)
        if dctx is None:
            dctx = _local.dctx = zstandard.ZstdDecompressor()
        reader = dctx.stream_reader(src, read_across_frames=True)
        n = 0
        while n < len(dest):
            k = reader.readinto(dest[n:])
            if not k:
                break
            n += k
        if n == len(dest) and reader.read(1):
            raise _ChunkError('decompresses to more bytes than the header says')
        return n
    try:
        from compression import zstd as z  # Python >= 3.14
    except ImportError:
        try:
            from backports import zstd as z
        except ImportError:
            raise _ChunkError('zstd chunk, but neither zstandard nor backports.zstd is '
                              'installed') from None
    return _copy_into(z.decompress(src), dest)


def _copy_into(data, dest: memoryview) -> int:
    if len(data) != len(dest):
        return len(data)
    dest[:] = data
    return len(data)


def _decompress_into(compression: str, src, dest: memoryview) -> None:
    """Chunk records into ``dest`` (exactly the uncompressed size) or raise _ChunkError."""
    try:
        if compression in ('', 'none'):
            n = _copy_into(src, dest)
        elif compression == 'zstd':
            n = _zstd_into(src, dest)
        elif compression == 'lz4':
            import lz4.frame
            n = _copy_into(lz4.frame.decompress(src), dest)
        else:
            raise _ChunkError(f'unsupported compression {compression!r}')
    except _ChunkError:
        raise
    except Exception as exc:  # noqa: BLE001 - any codec error makes the chunk unreadable
        raise _ChunkError(f'{compression or "uncompressed"} data unreadable: {exc}') from None
    if n != len(dest):
        raise _ChunkError(f'decompressed to {n} bytes, the chunk header says {len(dest)}')


def _align8(n: int) -> int:
    return (n + 7) & ~7


def _records_view(buf: np.ndarray, dtype: np.dtype) -> np.ndarray:
    """Every byte position of ``buf`` as the start of one ``dtype`` element (stride 1).

    Index it with an array of record offsets to gather those records: the gather runs on a
    plain void dtype of the same size (several times faster than on the structured one) and
    the result is viewed as ``dtype``.
    """
    return _Gather(buf, dtype)


class _Gather:
    def __init__(self, buf: np.ndarray, dtype: np.dtype):
        self.dtype = dtype
        void = np.dtype(f'V{dtype.itemsize}')
        n = len(buf) - dtype.itemsize + 1
        self.view = (np.ndarray((n,), dtype=void, buffer=buf, offset=0, strides=(1,))
                     if n > 0 else np.empty(0, void))

    def __getitem__(self, offsets: np.ndarray) -> np.ndarray:
        return self.view[offsets].view(self.dtype)


_INDEX_DT = np.dtype({'names': ['op', 'len', 'chan'], 'formats': ['u1', '<u8', '<u2'],
                      'offsets': [0, 1, 9], 'itemsize': 11})
_LOG_DT = np.dtype({'names': ['log'], 'formats': ['<u8'], 'offsets': [_LOG_AT],
                    'itemsize': _LOG_AT + 8})
_STAMP_DT = np.dtype({'names': ['log', 'e0', 'e1', 'sec', 'nsec'],
                      'formats': ['<u8', 'u1', 'u1', '<i4', '<u4'],
                      'offsets': [_LOG_AT, _MSG_HEAD, _MSG_HEAD + 1, _MSG_HEAD + 4,
                                  _MSG_HEAD + 8], 'itemsize': _MSG_HEAD + 12})


@lru_cache(maxsize=256)
def _fixed_dtype(n_values: int, header: bool, slen: int, reclen: int) -> np.dtype:
    """Structured view of one whole message record of a fixed-layout type."""
    base = _MSG_HEAD + 4  # CDR alignment is relative to the byte after the encapsulation
    names = ['log', 'e0', 'e1', 'sec', 'nsec']
    formats: list[Any] = ['<u8', 'u1', 'u1', '<i4', '<u4']
    offsets = [_LOG_AT, _MSG_HEAD, _MSG_HEAD + 1, base, base + 4]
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


# ---------------------------------------------------------------------------------------------
@dataclass
class _Chunk:
    rec_off: int          # file offset of the chunk record
    start: int            # message_start_time
    end: int              # message_end_time
    size: int             # uncompressed size
    crc: int
    compression: str
    data_off: int         # file offset of the (compressed) records
    data_len: int
    indexes: list = field(default_factory=list)   # (file offset, length) of Message Index records


@dataclass
class _Channel:
    id: int
    topic: str
    type: str
    encoding: str
    schema_id: int


@dataclass
class _Acc:
    """Per-topic accumulator while reading."""
    type: str
    fixed: bool
    header: bool
    log: list = field(default_factory=list)
    stamp: list = field(default_factory=list)
    values: list = field(default_factory=list)
    first: tuple | None = None     # (log time, frame_id) of the earliest message seen
    slow: int = 0                  # messages decoded one by one
    slow_frames: set = field(default_factory=set)
    slow_sizes: set = field(default_factory=set)
    bad: int = 0                   # messages that could not be decoded
    bad_reason: str = ''
    # Preallocated result arrays for the messages the indexes announce (``cap``), filled in
    # file order up to ``pos``; what does not fit (or comes after a piece that did not)
    # goes to the lists above and is concatenated at the end.
    cap: int = 0
    pos: int = 0
    spill: bool = False
    a_log: Any = None
    a_stamp: Any = None
    a_values: Any = None

    def see_first(self, log: int, frame: str) -> None:
        if self.first is None or log < self.first[0]:
            self.first = (log, frame)

    def room(self, m: int) -> slice | None:
        """A slice of the preallocated arrays for ``m`` more messages, or None."""
        if self.spill or self.pos + m > self.cap:
            self.spill = self.spill or m > 0
            return None
        if self.a_log is None:
            self.a_log = np.empty(self.cap, np.int64)
            if self.fixed or self.header:
                self.a_stamp = np.empty(self.cap, np.int64)
            if self.fixed:
                self.a_values = np.empty((self.cap, len(FIXED_LAYOUT[self.type])))
        s = slice(self.pos, self.pos + m)
        self.pos += m
        return s

    def put(self, log: np.ndarray, stamp: np.ndarray | None, values: np.ndarray | None):
        s = self.room(len(log))
        if s is None:
            self.log.append(log)
            if stamp is not None:
                self.stamp.append(stamp)
            if values is not None:
                self.values.append(values)
            return
        self.a_log[s] = log
        if stamp is not None:
            self.a_stamp[s] = stamp
        if values is not None:
            self.a_values[s] = values

    def result(self, name: str, empty: np.ndarray) -> np.ndarray:
        arena = {'log': self.a_log, 'stamp': self.a_stamp, 'values': self.a_values}[name]
        parts = ([arena[:self.pos]] if arena is not None and self.pos else []) + \
            getattr(self, name)
        if not parts:
            return empty
        return parts[0] if len(parts) == 1 else np.concatenate(parts)


class _McapFile:
    """One .mcap file: record-level structure and the decoding pass."""

    def __init__(self, path: Path):
        self.path = path
        self.schemas: dict[int, tuple[str, str, bytes]] = {}   # id -> (name, encoding, data)
        self.channels: dict[int, _Channel] = {}
        self.chunks: list[_Chunk] = []
        self.loose: list[tuple[int, int]] = []   # (channel id, file offset) of top-level messages
        self.metadata: dict[str, dict[str, str]] = {}
        self.notes: list[str] = []
        self.truncated = False
        self.chunks_of: dict[int, set[int]] = {}   # channel id -> chunk numbers (-1: loose)
        self._header_of: dict[int, bool] = {}
        self.unknown_channel_msgs = 0
        self.indexed: dict[int, int] = {}   # channel id -> messages its indexes announce

    # -- structure --------------------------------------------------------------------------
    def open(self) -> mmap.mmap:
        try:
            with open(self.path, 'rb') as f:
                size = f.seek(0, 2)
                if size == 0:
                    raise BagError(f'{self.path} is empty, not an MCAP file')
                mm = mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ)
        except OSError as exc:
            raise BagError(f'cannot read {self.path}: {exc.strerror or exc}') from None
        if mm[:8] != MAGIC:
            mm.close()
            raise BagError(f'{self.path} is not an MCAP file (it does not start with the '
                           'MCAP magic bytes)')
        return mm

    def scan(self, mm: mmap.mmap) -> None:
        """Walk the top-level records; no summary needed."""
        size = len(mm)
        pos = 8
        prev = None
        saw_data_end = saw_footer = False
        tail = 0
        while pos < size:
            if pos + 9 > size:
                tail = size - pos
                break
            op, ln = _REC.unpack_from(mm, pos)
            end = pos + 9 + ln
            if op == 0 or end > size:
                tail = size - pos
                break
            body = pos + 9
            try:
                if op == _CHUNK:
                    self._chunk_record(mm, pos, body, end)
                elif op == _MESSAGE_INDEX:
                    if prev in (_CHUNK, _MESSAGE_INDEX) and self.chunks:
                        self.chunks[-1].indexes.append((body, ln))
                        cid, alen = struct.unpack_from('<HI', mm, body)
                        self.indexed[cid] = self.indexed.get(cid, 0) + alen // 16
                elif op in (_SCHEMA, _CHANNEL):
                    self._definition(op, mm, body, end)
                elif op == _MESSAGE:
                    (cid,) = _U16.unpack_from(mm, body)
                    self.loose.append((cid, pos))
                elif op == _METADATA:
                    name, p = _string(mm, body, end)
                    self.metadata[name] = _string_map(mm, p, end)
                elif op == _DATA_END:
                    saw_data_end = True
                elif op == _FOOTER:
                    saw_footer = True
            except (ValueError, struct.error) as exc:
                self.notes.append(f'{self.path.name}: malformed record (opcode {op:#04x}) at '
                                  f'byte {pos} skipped: {exc}')
                op = None   # message indexes after a broken chunk belong to no chunk
            prev = op
            pos = end
            if saw_footer:
                break
        self.truncated = not saw_footer or mm[pos:pos + 8] != MAGIC
        self._tail = tail
        self._data_complete = saw_data_end

    def _chunk_record(self, mm, pos: int, body: int, end: int) -> None:
        start, stop, usize, crc = _CHUNK_HEAD.unpack_from(mm, body)
        compression, p = _string(mm, body + 28, end)
        (rlen,) = _U64.unpack_from(mm, p)
        if p + 8 + rlen > end:
            raise ValueError('chunk records run past the chunk')
        self.chunks.append(_Chunk(pos, start, stop, usize, crc, compression, p + 8, rlen))

    def _definition(self, op: int, buf, body: int, end: int) -> None:
        if op == _SCHEMA:
            (sid,) = _U16.unpack_from(buf, body)
            name, p = _string(buf, body + 2, end)
            enc, p = _string(buf, p, end)
            (n,) = _U32.unpack_from(buf, p)
            if p + 4 + n > end:
                raise ValueError('schema data runs past its record')
            self.schemas.setdefault(sid, (name, enc, bytes(buf[p + 4:p + 4 + n])))
        else:
            cid, sid = struct.unpack_from('<HH', buf, body)
            topic, p = _string(buf, body + 4, end)
            enc, p = _string(buf, p, end)
            if cid not in self.channels:
                name = _type_name(self.schemas[sid][0]) if sid in self.schemas else ''
                self.channels[cid] = _Channel(cid, topic, name, enc, sid)

    def _channel_type(self, ch: _Channel) -> str:
        if not ch.type and ch.schema_id in self.schemas:  # schema seen after the channel
            ch.type = _type_name(self.schemas[ch.schema_id][0])
        return ch.type

    def header_first(self, ch: _Channel) -> bool:
        if ch.id not in self._header_of:
            typ = self._channel_type(ch)
            if typ in FIXED_LAYOUT:
                val = typ not in _NO_HEADER
            else:
                schema = self.schemas.get(ch.schema_id)
                val = bool(schema) and schema[1] == 'ros2msg' and \
                    _header_first(schema[2].decode('utf-8', 'replace'))
            self._header_of[ch.id] = val and ch.encoding == 'cdr'
        return self._header_of[ch.id]

    # -- chunks -----------------------------------------------------------------------------
    def chunk_into(self, mm, ck: _Chunk, dest: memoryview, check_crc: bool = True) -> None:
        """Decompress a chunk's records into ``dest`` (len = uncompressed size)."""
        # (no explicit release: a codec may still hold the view while its error propagates;
        # the mapping is closed, or freed, once the last view is gone)
        _decompress_into(ck.compression, memoryview(mm)[ck.data_off:ck.data_off + ck.data_len],
                         dest)
        if check_crc and ck.crc and zlib.crc32(dest) != ck.crc:
            raise _ChunkError('CRC mismatch')

    def chunk_data(self, mm, ck: _Chunk, check_crc: bool = True) -> np.ndarray:
        out = np.empty(ck.size, np.uint8)
        self.chunk_into(mm, ck, memoryview(out), check_crc)
        return out

    def locate(self, mm, ck: _Chunk | None, raw, buf: np.ndarray):
        """Message records of one chunk: {channel id: (offsets, record lengths)}, by offset.

        Uses the chunk's message indexes and scans whatever they do not cover; without
        usable indexes the whole chunk is scanned record by record.
        """
        n = len(buf)
        cids, offs = [], []
        for body, ln in (ck.indexes if ck is not None else []):
            cid, alen = struct.unpack_from('<HI', mm, body)
            if 6 + alen > ln or alen % 16:
                continue
            e = np.frombuffer(mm, '<u8', count=alen // 8, offset=body + 6)
            cids.append(cid)
            offs.append(e[1::2].astype(np.int64))
            del e
        if not offs:
            return self._scan_all(raw, 0, n, ck)
        off = np.concatenate(offs) if len(offs) > 1 else offs[0]
        counts = [len(o) for o in offs]
        if len(off) and (off.min() < 0 or off.max() > n - _INDEX_DT.itemsize):
            return self._scan_all(raw, 0, n, ck)
        hdr = _records_view(buf, _INDEX_DT)[off]
        rlen = hdr['len'].astype(np.int64)
        chan = np.repeat(np.array(cids, np.int64), counts)
        if not (np.all(hdr['op'] == _MESSAGE) and np.all(hdr['chan'] == chan)
                and np.all(hdr['len'] >= _MSG_HEAD - 9) and np.all(hdr['len'] < n)):
            return self._scan_all(raw, 0, n, ck)   # the index does not match the chunk
        # Common case: one index per channel, each in offset order, and the messages fill the
        # chunk exactly: no gaps to scan, no sorting needed.
        if (len(set(cids)) == len(cids) and int(rlen.sum()) + 9 * len(off) == n
                and all(len(o) < 2 or bool(np.all(o[1:] > o[:-1])) for o in offs)):
            out, at = {}, 0
            for cid, o, c in zip(cids, offs, counts):
                out[cid] = (o, rlen[at:at + c])
                at += c
            return out
        order = np.argsort(off, kind='stable')
        off, chan, rlen = off[order], chan[order], rlen[order]
        ends = off + 9 + rlen
        if not (np.all(ends <= n) and np.all(off[1:] >= ends[:-1])):
            return self._scan_all(raw, 0, n, ck)   # overlapping records: not a valid index
        gap_s = np.concatenate(([0], ends))
        gap_e = np.concatenate((off, [n]))
        gaps = np.nonzero(gap_e > gap_s)[0]
        if len(gaps):
            extra = [self._scan_range(raw, int(gap_s[g]), int(gap_e[g]), ck) for g in gaps]
            extra = [x for x in extra if x[0]]
            if extra:
                off = np.concatenate([off] + [np.array(x[0], np.int64) for x in extra])
                chan = np.concatenate([chan] + [np.array(x[1], np.int64) for x in extra])
                rlen = np.concatenate([rlen] + [np.array(x[2], np.int64) for x in extra])
                order = np.argsort(off, kind='stable')
                off, chan, rlen = off[order], chan[order], rlen[order]
        return _group(off, chan, rlen)

    def _scan_all(self, raw, s, e, ck):
        off, chan, rlen = self._scan_range(raw, s, e, ck)
        return _group(np.array(off, np.int64), np.array(chan, np.int64),
                      np.array(rlen, np.int64))

    def _scan_range(self, raw, s: int, e: int, ck):
        """Records in ``raw[s:e]`` one by one: registers schemas/channels, returns messages."""
        off, chan, rlen = [], [], []
        while s < e:
            if s + 9 > e:
                self._malformed(ck, s, e)
                break
            op, ln = _REC.unpack_from(raw, s)
            end = s + 9 + ln
            if op == 0 or end > e:
                self._malformed(ck, s, e)
                break
            try:
                if op == _MESSAGE:
                    if ln < _MSG_HEAD - 9:
                        raise ValueError('message record too short')
                    off.append(s)
                    chan.append(_U16.unpack_from(raw, s + 9)[0])
                    rlen.append(ln)
                elif op in (_SCHEMA, _CHANNEL):
                    self._definition(op, raw, s + 9, end)
            except (ValueError, struct.error) as exc:
                self.notes.append(f'malformed record in chunk at byte '
                                  f'{ck.rec_off if ck else 0}: {exc}')
            s = end
        return off, chan, rlen

    def _malformed(self, ck, s, e):
        where = f'chunk at byte {ck.rec_off}' if ck is not None else 'file'
        self.notes.append(f'{self.path.name}: {where}: malformed records at offset {s}; '
                          f'{e - s} bytes skipped')

    def loose_records(self, buf: np.ndarray) -> dict:
        """Top-level (unchunked) message records of the file ``buf``: {channel id: (offsets,
        record lengths)}, by offset."""
        loose = sorted(self.loose, key=lambda x: x[1])
        off = np.array([x[1] for x in loose], np.int64)
        chan = np.array([x[0] for x in loose], np.int64)
        rlen = _records_view(buf, _INDEX_DT)[off]['len'].astype(np.int64)
        return _group(off, chan, rlen)

    def records_of(self, mm, no: int) -> tuple[Any, dict]:
        """(buffer, {channel id: (offsets, record lengths)}) of chunk ``no`` (-1: the
        top-level messages, in the file itself); the chunk's CRC is not checked."""
        if no < 0:
            return mm, self.loose_records(np.frombuffer(mm, np.uint8))
        ck = self.chunks[no]
        raw = self.chunk_data(mm, ck, check_crc=False)
        return raw, self.locate(mm, ck, raw, raw)

    # -- decoding pass ----------------------------------------------------------------------
    def decode(self, mm, accs: dict[str, _Acc]) -> None:
        """Decode every chunk (and top-level messages) into the per-topic accumulators.

        Consecutive chunks form batches of about ``_BATCH_BYTES`` (uncompressed), each
        decompressed by worker threads into one buffer (the next batch while this one is
        decoded), so that the per-channel numpy work runs once per batch, not per chunk.
        """
        self._first_log = None
        self._last_log = None
        self._good_chunks = 0
        for nos, buf, errors in self._batches(mm):
            batch = _Batch(buf)
            base = 0
            for no in nos:
                ck = self.chunks[no]
                if errors[no] is not None:
                    self.notes.append(f'{self.path.name}: chunk {no} at byte {ck.rec_off} '
                                      f'unreadable ({errors[no]}); its messages (log time '
                                      f'{ck.start}..{ck.end} ns) are skipped')
                else:
                    self._good_chunks += 1
                    self._span(ck.start, ck.end)
                    part = buf[base:base + ck.size]
                    batch.add(no, base, self.locate(mm, ck, part, part))
                base += ck.size
            self._decode_batch(batch, accs)
        if self.loose:
            buf = np.frombuffer(mm, np.uint8)
            for cid, (offs, rl) in self.loose_records(buf).items():
                self._decode_channel({-1}, cid, mm, buf, offs, rl, accs)
            del buf
        if self.unknown_channel_msgs:
            self.notes.append(f'{self.path.name}: {self.unknown_channel_msgs} messages on '
                              'channels without a Channel record were skipped')

    def _batches(self, mm):
        """(chunk numbers, buffer, {chunk: error or None}) per batch, decompressed ahead."""
        from concurrent.futures import ThreadPoolExecutor
        plan: list[list[int]] = []
        size = 0
        for no, ck in enumerate(self.chunks):
            if not plan or size + ck.size > _BATCH_BYTES:
                plan.append([])
                size = 0
            plan[-1].append(no)
            size += ck.size

        def work(ck, dest):
            try:
                self.chunk_into(mm, ck, dest)
                return None
            except _ChunkError as exc:
                return exc

        pool: list[np.ndarray] = []   # batch buffers are reused (fresh memory is slow)

        def submit(ex, nos):
            size = sum(self.chunks[n].size for n in nos)
            big = next((b for b in pool if len(b) >= size), None)
            if big is None:
                big = np.empty(max(size, _BATCH_BYTES), np.uint8)
            else:
                pool.remove(big)
            buf = big[:size]
            mv = memoryview(buf)
            futs, base = [], 0
            for n in nos:
                ck = self.chunks[n]
                futs.append((n, ex.submit(work, ck, mv[base:base + ck.size])))
                base += ck.size
            return nos, buf, futs, big

        with ThreadPoolExecutor(max_workers=_WORKERS) as ex:
            ahead: deque = deque()
            i = 0
            while i < len(plan) or ahead:
                while i < len(plan) and len(ahead) < 2:   # this batch and the next
                    ahead.append(submit(ex, plan[i]))
                    i += 1
                nos0, buf0, futs, big = ahead.popleft()
                errors = {n: f.result() for n, f in futs}
                yield nos0, buf0, errors
                del buf0
                pool.append(big)   # the caller is done with it

    def _decode_batch(self, batch: _Batch, accs: dict[str, _Acc]) -> None:
        buf = batch.buf
        for cid, parts in batch.groups.items():
            offs = parts[0][0] if len(parts) == 1 else np.concatenate([p[0] for p in parts])
            rlen = parts[0][1] if len(parts) == 1 else np.concatenate([p[1] for p in parts])
            self._decode_channel(batch.chunks[cid], cid, buf, buf, offs, rlen, accs)

    def _span(self, a: int, b: int) -> None:
        self._first_log = a if self._first_log is None else min(self._first_log, a)
        self._last_log = b if self._last_log is None else max(self._last_log, b)

    def acc_for(self, ch: _Channel, accs: dict[str, _Acc]) -> _Acc | None:
        typ = self._channel_type(ch)
        acc = accs.get(ch.topic)
        if acc is None:
            fixed = typ in FIXED_LAYOUT and ch.encoding == 'cdr'
            acc = accs[ch.topic] = _Acc(typ, fixed, self.header_first(ch))
        elif acc.type != typ:
            return None
        return acc

    def _decode_channel(self, nos: set, cid, raw, buf, offs, rlen, accs) -> None:
        ch = self.channels.get(cid)
        if ch is None:
            self.unknown_channel_msgs += len(offs)
            return
        acc = self.acc_for(ch, accs)
        if acc is None:
            self.notes.append(f'{self.path.name}: topic {ch.topic}: channel {cid} has type '
                              f'{ch.type}, not {accs[ch.topic].type}; its {len(offs)} '
                              'messages were skipped')
            return
        self.chunks_of.setdefault(cid, set()).update(nos)
        if acc.fixed:
            if not self._fixed_fast(acc, raw, buf, offs, rlen):
                self._fixed_slow(acc, raw, offs, rlen)
        else:
            self._other(acc, raw, buf, offs, rlen)

    def _fixed_fast(self, acc: _Acc, raw, buf, offs, rlen) -> bool:
        """All messages of the channel in this chunk in one gather; False if not uniform."""
        reclen = int(rlen[0])
        if np.any(rlen != reclen):
            return False
        k = len(FIXED_LAYOUT[acc.type])
        dlen = reclen - (_MSG_HEAD - 9)
        slen = 0
        if acc.header:
            if dlen < 16:
                return False
            o0 = int(offs[0])
            if bytes(raw[o0 + _MSG_HEAD:o0 + _MSG_HEAD + 2]) != _CDR_LE:
                return False
            (slen,) = _U32.unpack_from(raw, o0 + _MSG_HEAD + 12)
            if 4 + _align8(12 + slen) + 8 * k > dlen:
                return False
        elif 4 + 8 > dlen:
            return False
        dt = _fixed_dtype(k, acc.header, slen, reclen)
        rec = _records_view(buf, dt)[offs]   # (np.take would copy the strided view)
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

    def _fixed_slow(self, acc: _Acc, raw, offs, rlen) -> None:
        """One message at a time (frame_id or size not constant, or unusual encoding)."""
        k = len(FIXED_LAYOUT[acc.type])
        order = _REORDER.get(acc.type)
        logs, stamps, vals = [], [], []
        for o, ln in zip(offs.tolist(), rlen.tolist()):
            d0, d1 = o + _MSG_HEAD, o + 9 + ln
            (log,) = _U64.unpack_from(raw, o + _LOG_AT)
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
                acc.slow_sizes.add(ln - (_MSG_HEAD - 9))
        acc.slow += len(logs)
        v = np.array(vals, np.float64).reshape(len(vals), k)
        acc.put(np.array(logs, np.uint64).astype(np.int64), np.array(stamps, np.int64),
                v[:, order] if order else v)

    def _other(self, acc: _Acc, raw, buf, offs, rlen) -> None:
        """Log times (and header stamps) only; messages() decodes these on demand."""
        if acc.header and np.all(rlen >= _STAMP_DT.itemsize - 9):
            rec = _records_view(buf, _STAMP_DT)[offs]
            log = rec['log'].astype(np.int64)
            stamp = rec['sec'].astype(np.int64) * _NS + rec['nsec']
            odd = np.nonzero((rec['e0'] != 0) | (rec['e1'] != 1))[0]
            for i in odd.tolist():   # not little-endian CDR: one by one
                o = int(offs[i])
                try:
                    _, sec, nsec, _, _ = _decode_header(raw, o + _MSG_HEAD, o + 9 + int(rlen[i]),
                                                        True)
                    stamp[i] = sec * _NS + nsec
                except (ValueError, struct.error):
                    stamp[i] = 0
        else:
            log = _records_view(buf, _LOG_DT)[offs]['log'].astype(np.int64)
            stamp = None
            if acc.header:
                stamp = np.zeros(len(offs), np.int64)
                for i, (o, ln) in enumerate(zip(offs.tolist(), rlen.tolist())):
                    try:
                        _, sec, nsec, _, _ = _decode_header(raw, o + _MSG_HEAD, o + 9 + ln, True)
                        stamp[i] = sec * _NS + nsec
                    except (ValueError, struct.error):
                        pass
        acc.put(log, stamp, None)
        if acc.header and len(offs):
            i = int(np.argmin(log))
            o = int(offs[i])
            try:
                frame = _decode_header(raw, o + _MSG_HEAD, o + 9 + int(rlen[i]), True)[3]
            except (ValueError, struct.error):
                frame = ''
            acc.see_first(int(log[i]), frame)

    # -- notes --------------------------------------------------------------------------------
    def truncation_note(self, t0: int | None) -> str | None:
        if not self.truncated:
            return None
        if self._data_complete:
            return (f'{self.path.name}: summary section incomplete (file cut after the data '
                    'section); all messages were read')
        t = ''
        if self._last_log is not None and t0 is not None:
            t = f' up to t={(self._last_log - t0) / 1e9:.2f} s'
        lost = (f'the rest is lost (~{self._tail} bytes of an incomplete record at the end, '
                'plus whatever the writer had not yet flushed)' if self._tail else
                'the file ends without a summary (writer killed?); whatever the writer had '
                'not yet flushed is lost')
        return (f'file truncated: read {self._good_chunks} complete chunks{t}; {lost} '
                f'[{self.path.name}]')


class _Batch:
    """Decompressed chunks (one buffer) waiting to be decoded together."""

    def __init__(self, buf: np.ndarray):
        self.buf = buf
        self.groups: dict[int, list] = {}   # channel id -> [(offsets in buf, lengths)]
        self.chunks: dict[int, set] = {}    # channel id -> chunk numbers

    def add(self, no: int, base: int, groups: dict) -> None:
        for cid, (offs, rlen) in groups.items():
            self.groups.setdefault(cid, []).append((offs + base if base else offs, rlen))
            self.chunks.setdefault(cid, set()).add(no)


def _group(off: np.ndarray, chan: np.ndarray, rlen: np.ndarray) -> dict:
    """{channel id: (offsets, record lengths)}, each in offset order."""
    if not len(off):
        return {}
    first = chan[0]
    if np.all(chan == first):
        return {int(first): (off, rlen)}
    order = np.argsort(chan, kind='stable')
    chan_s = chan[order]
    cuts = np.nonzero(np.diff(chan_s))[0] + 1
    out = {}
    for idx in np.split(order, cuts):
        out[int(chan[idx[0]])] = (off[idx], rlen[idx])
    return out


def _readonly(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a


# ---------------------------------------------------------------------------------------------
class BagData:
    """Every topic of a bag as numpy arrays (see the module docstring)."""

    path: Path
    topics: dict[str, str]
    metadata: dict[str, dict[str, str]]
    notes: list[str]
    truncated: bool

    def __init__(self, path: Path, files: list[_McapFile], accs: dict[str, _Acc],
                 notes: list[str], truncated: bool):
        self.path = path
        self._files = files
        self.topics = {}
        for f in files:
            for ch in f.channels.values():
                self.topics.setdefault(ch.topic, f._channel_type(ch))
        self.metadata = {}
        for f in files:
            self.metadata.update(f.metadata)
        self.notes = notes
        self.truncated = truncated
        self._data: dict[str, dict[str, Any]] = {}
        for f in files:   # topics without messages get (empty) accumulators too
            for ch in f.channels.values():
                f.acc_for(ch, accs)
        for topic in self.topics:
            self._data[topic] = self._finish(topic, accs[topic])

    def _finish(self, topic: str, acc: _Acc) -> dict[str, Any]:
        log = acc.result('log', np.empty(0, np.int64))
        order = None
        if len(log) > 1 and np.any(log[1:] < log[:-1]):
            order = np.argsort(log, kind='stable')
            log = log[order]
        d: dict[str, Any] = {'type': acc.type, 'fixed': acc.fixed, 'header': acc.header,
                             'log': _readonly(log),
                             'frame': acc.first[1] if acc.first else ''}
        if acc.fixed or acc.header:
            stamp = acc.result('stamp', np.empty(0, np.int64))
            d['stamp'] = _readonly(stamp[order] if order is not None else stamp)
        if acc.fixed:
            k = len(FIXED_LAYOUT[acc.type])
            vals = acc.result('values', np.empty((0, k)))
            d['values'] = _readonly(vals[order] if order is not None else vals)
        if acc.slow:
            frames = ', '.join(repr(f) for f in sorted(acc.slow_frames))
            sizes = ', '.join(str(s) for s in sorted(acc.slow_sizes))
            self.notes.append(f'{topic}: messages differ in size or frame_id (frame_ids '
                              f'{frames}; sizes {sizes} bytes): {acc.slow} messages decoded '
                              'one by one (slow path); values are correct')
        if acc.bad:
            self.notes.append(f'{topic}: {acc.bad} messages could not be decoded and are '
                              f'left out ({acc.bad_reason})')
        return d

    # -- queries -------------------------------------------------------------------------------
    def _resolve(self, topic: str) -> str:
        if topic in self._data:
            return topic
        alt = topic[1:] if topic.startswith('/') else '/' + topic
        if alt in self._data:
            return alt
        present = ', '.join(sorted(self._data)) or '(none)'
        raise KeyError(f'topic {topic!r} is not in the bag {self.path}; topics present: '
                       f'{present}')

    def _get(self, topic: str) -> dict[str, Any]:
        return self._data[self._resolve(topic)]

    def has(self, topic: str) -> bool:
        """Whether the bag has the topic (it may still hold no messages)."""
        try:
            self._resolve(topic)
            return True
        except KeyError:
            return False

    def count(self, topic: str) -> int:
        """Number of messages read for the topic."""
        return len(self._get(topic)['log'])

    def log_time(self, topic: str) -> np.ndarray:
        """int64 ns: the message log (receive) times, ascending."""
        return self._get(topic)['log']

    def stamp(self, topic: str) -> np.ndarray:
        """int64 ns: ``header.stamp`` (``rosgraph_msgs/Clock``: ``clock``), in log-time order."""
        d = self._get(topic)
        if 'stamp' not in d:
            raise TypeError(f'{self._resolve(topic)} ({d["type"]}) has no header stamp')
        return d['stamp']

    def values(self, topic: str) -> np.ndarray:
        """float64 (n, k) for the fixed-layout types, columns as in :data:`FIXED_LAYOUT`.

        WrenchStamped fx fy fz tx ty tz; TwistStamped / AccelStamped linear xyz, angular
        xyz; Vector3Stamped x y z; PoseStamped x y z qw qx qy qz; the oossim_interfaces
        records their fields in message order (``topics.LAYOUTS``); Clock: shape (n, 0).
        :meth:`column` gives a column's index by name.
        """
        d = self._get(topic)
        if not d['fixed']:
            raise TypeError(f'values() needs a fixed-layout type ({", ".join(FIXED_LAYOUT)}); '
                            f'{self._resolve(topic)} is {d["type"]}: use messages()')
        return d['values']

    def column(self, topic: str, name: str) -> int:
        """Index of the column ``name`` of :meth:`values` (e.g. ``'passivity'``)."""
        d = self._get(topic)
        cols = FIXED_LAYOUT.get(d['type'], ())
        if name not in cols:
            raise KeyError(f'{self._resolve(topic)} ({d["type"]}) has no column {name!r}; '
                           f'columns: {", ".join(cols) or "(none)"}')
        return cols.index(name)

    def frame_id(self, topic: str) -> str:
        """``header.frame_id`` of the first message (by log time); '' if none or no header."""
        return self._get(topic)['frame']

    def messages(self, topic: str) -> list:
        """Decoded messages (``mcap_ros2`` objects) in log-time order, for any type.

        Slow path: re-reads the chunks that hold the topic and decodes message by message.
        """
        name = self._resolve(topic)
        from mcap.records import Schema
        from mcap_ros2.decoder import DecoderFactory
        logs: list[int] = []
        items: list[tuple[Any, bytes]] = []
        for f in self._files:
            cids = [c for c, ch in f.channels.items() if ch.topic == name]
            if not cids:
                continue
            factory = DecoderFactory()
            decoders = {}
            for cid in cids:
                ch = f.channels[cid]
                sc = f.schemas.get(ch.schema_id)
                if sc is None:
                    raise TypeError(f'{name}: no schema to decode it with')
                dec = factory.decoder_for(ch.encoding, Schema(id=ch.schema_id, name=sc[0],
                                                              encoding=sc[1], data=sc[2]))
                if dec is None:
                    raise TypeError(f'{name}: mcap_ros2 cannot decode encoding '
                                    f'{ch.encoding!r} / schema encoding {sc[1]!r}')
                decoders[cid] = dec
            wanted = set().union(*(f.chunks_of.get(c, set()) for c in cids))
            if not wanted:
                continue
            mm = f.open()
            try:
                for no in sorted(wanted):
                    raw, groups = f.records_of(mm, no)
                    for cid in cids:
                        if cid not in groups:
                            continue
                        offs, rlen = groups[cid]
                        for o, ln in zip(offs.tolist(), rlen.tolist()):
                            logs.append(_U64.unpack_from(raw, o + _LOG_AT)[0])
                            items.append((decoders[cid], bytes(raw[o + _MSG_HEAD:o + 9 + ln])))
                    del raw
            finally:
                _close(mm)
        order = np.argsort(np.array(logs, np.uint64), kind='stable')
        return [items[i][0](items[i][1]) for i in order.tolist()]

    def __repr__(self) -> str:
        n = sum(len(d['log']) for d in self._data.values())
        return (f'<BagData {self.path}: {len(self.topics)} topics, {n} messages'
                f'{", truncated" if self.truncated else ""}>')


def _close(mm: mmap.mmap) -> None:
    try:
        mm.close()
    except BufferError:  # a numpy view still exists; the mapping closes when it is freed
        pass


_NUM = re.compile(r'(\d+)')


def _natural(p: Path):
    return [int(t) if t.isdigit() else t for t in _NUM.split(p.name)]


def _mcap_files(path: Path) -> list[Path]:
    if not path.exists():
        raise BagError(f'bag not found: {path} does not exist')
    if path.is_file():
        if path.name == 'metadata.yaml':
            return _mcap_files(path.parent)
        return [path]
    if not path.is_dir():
        raise BagError(f'{path} is neither a bag directory nor an .mcap file')
    files = sorted((p for p in path.glob('*.mcap') if p.is_file()), key=_natural)
    meta = path / 'metadata.yaml'
    if files and meta.is_file():   # prefer the order the bag's metadata gives
        try:
            import yaml
            info = yaml.safe_load(meta.read_text(encoding='utf-8'))['rosbag2_bagfile_information']
            listed = [path / p for p in info.get('relative_file_paths', [])]
            listed = [p for p in listed if p.is_file() and p.suffix == '.mcap']
            if listed:
                files = listed + [p for p in files if p not in listed]
        except Exception:  # noqa: BLE001 - a broken metadata.yaml does not stop the reading
            pass
    if not files:
        db3 = list(path.glob('*.db3'))
        hint = (' (it holds a sqlite3 bag, *.db3: only MCAP bags are supported)' if db3 else
                ' (a bag directory holds metadata.yaml and <name>_0.mcap)')
        raise BagError(f'no .mcap file in {path}{hint}')
    return files


def read_bag(path: str | Path) -> BagData:
    """Read a bag directory (metadata.yaml + *.mcap) or a bare .mcap file.

    Raises :class:`BagError` for a missing path, a directory without .mcap or a file that is
    not MCAP.  A truncated file (no summary, e.g. the recorder was SIGKILLed) is read up to its
    last complete chunk; ``truncated`` and ``notes`` then say what was lost.
    """
    path = Path(path)
    files = [_McapFile(p) for p in _mcap_files(path)]
    maps = []
    try:
        for f in files:
            maps.append(f.open())
            f.scan(maps[-1])
        accs: dict[str, _Acc] = {}
        for f in files:   # room for what the message indexes announce
            for ch in f.channels.values():
                acc = f.acc_for(ch, accs)
                if acc is not None:
                    acc.cap += f.indexed.get(ch.id, 0)
        for f, mm in zip(files, maps):
            f.decode(mm, accs)
    finally:
        for mm in maps:
            _close(mm)
    firsts = [f._first_log for f in files if f._first_log is not None]
    t0 = min(firsts) if firsts else None
    notes: list[str] = []
    for f in files:
        note = f.truncation_note(t0)
        if note:
            notes.append(note)
        notes.extend(f.notes)
    return BagData(path, files, accs, notes, any(f.truncated for f in files))
