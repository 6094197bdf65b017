"""MCAP at record level, no Python object per record (``mcap``'s ``StreamReader`` makes one:
walking the records alone takes ~3x as long as all of ``read_bag``).

:meth:`McapFile.scan` walks the top-level records (magic, then ``opcode u8, length u64,
content``) and keeps the Schema, Channel, Chunk, Message Index and Metadata records; it needs
no summary, so a footer-less file (recorder SIGKILLed) reads up to its last complete record.
:meth:`McapFile.locate` finds the message records in a decompressed chunk from the message
indexes that follow it, and scans what they do not cover (schemas and channels written
inside the chunk, messages of a missing or cut-off index).
"""

from __future__ import annotations

import mmap
import struct
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

MAGIC = b'\x89MCAP0\r\n'

# opcodes
_FOOTER, _SCHEMA, _CHANNEL, _MESSAGE, _CHUNK, _MESSAGE_INDEX = 2, 3, 4, 5, 6, 7
_METADATA, _DATA_END = 0x0C, 0x0F

_REC = struct.Struct('<BQ')          # opcode, record length
_U16 = struct.Struct('<H')
U32, U64 = struct.Struct('<I'), struct.Struct('<Q')
_CHUNK_HEAD = struct.Struct('<QQQI')  # message start/end time, uncompressed size, crc
MSG_HEAD = 9 + 2 + 4 + 8 + 8         # record header + channel, sequence, log/publish time
LOG_AT = 9 + 2 + 4                    # log_time offset within a message record

_INDEX_DT = np.dtype({'names': ['op', 'len', 'chan'], 'formats': ['u1', '<u8', '<u2'],
                      'offsets': [0, 1, 9], 'itemsize': 11})


class BagError(Exception):
    """A path that is not a readable bag (missing, no .mcap, not an MCAP file)."""


@dataclass
class Chunk:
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
class Channel:
    id: int
    topic: str
    type: str
    encoding: str
    schema_id: int


def _type_name(name: str) -> str:
    """``pkg/Type`` -> ``pkg/msg/Type``; other names unchanged."""
    parts = name.split('/')
    return f'{parts[0]}/msg/{parts[1]}' if len(parts) == 2 else name


def _string(buf, pos: int, end: int) -> tuple[str, int]:
    (n,) = U32.unpack_from(buf, pos)
    if pos + 4 + n > end:
        raise ValueError('string runs past its record')
    return bytes(buf[pos + 4:pos + 4 + n]).decode('utf-8', 'replace'), pos + 4 + n


def _string_map(buf, pos: int, end: int) -> dict[str, str]:
    (n,) = U32.unpack_from(buf, pos)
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


class _Gather:
    def __init__(self, buf: np.ndarray, dtype: np.dtype):
        self.dtype = dtype
        void = np.dtype(f'V{dtype.itemsize}')
        n = len(buf) - dtype.itemsize + 1
        self.view = (np.ndarray((n,), dtype=void, buffer=buf, offset=0, strides=(1,))
                     if n > 0 else np.empty(0, void))

    def __getitem__(self, offsets: np.ndarray) -> np.ndarray:
        return self.view[offsets].view(self.dtype)


def records_view(buf: np.ndarray, dtype: np.dtype) -> _Gather:
    """Every byte position of ``buf`` as the start of one ``dtype`` element (stride 1).

    Index it with an array of record offsets to gather those records: the gather runs on a
    plain void dtype of the same size (several times faster than on the structured one) and
    the result is viewed as ``dtype``.
    """
    return _Gather(buf, dtype)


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


def close(mm: mmap.mmap) -> None:
    """Close a mapping from :meth:`McapFile.open` (later, if a numpy view still holds it)."""
    try:
        mm.close()
    except BufferError:  # a numpy view still exists; the mapping closes when it is freed
        pass


class McapFile:
    """One .mcap file: its records (schemas, channels, chunks, metadata), as walked."""

    def __init__(self, path: Path):
        self.path = path
        self.schemas: dict[int, tuple[str, str, bytes]] = {}   # id -> (name, encoding, data)
        self.channels: dict[int, Channel] = {}
        self.chunks: list[Chunk] = []
        self.loose: list[tuple[int, int]] = []   # (channel id, file offset) of top-level messages
        self.metadata: dict[str, dict[str, str]] = {}
        self.notes: list[str] = []
        self.indexed: dict[int, int] = {}   # channel id -> messages its indexes announce
        # channel id -> numbers of the chunks (-1: loose) its decoded messages came from
        # (filled by the decoding pass)
        self.chunks_of: dict[int, set[int]] = {}
        self.truncated = False       # no footer (or nothing valid after it)
        self.data_complete = False   # a Data End record was seen
        self.tail = 0                # bytes of an incomplete record at the end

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

    # -- top-level records ------------------------------------------------------------------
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
        self.tail = tail
        self.data_complete = saw_data_end

    def _chunk_record(self, mm, pos: int, body: int, end: int) -> None:
        start, stop, usize, crc = _CHUNK_HEAD.unpack_from(mm, body)
        compression, p = _string(mm, body + 28, end)
        (rlen,) = U64.unpack_from(mm, p)
        if p + 8 + rlen > end:
            raise ValueError('chunk records run past the chunk')
        self.chunks.append(Chunk(pos, start, stop, usize, crc, compression, p + 8, rlen))

    def _definition(self, op: int, buf, body: int, end: int) -> None:
        if op == _SCHEMA:
            (sid,) = _U16.unpack_from(buf, body)
            name, p = _string(buf, body + 2, end)
            enc, p = _string(buf, p, end)
            (n,) = U32.unpack_from(buf, p)
            if p + 4 + n > end:
                raise ValueError('schema data runs past its record')
            self.schemas.setdefault(sid, (name, enc, bytes(buf[p + 4:p + 4 + n])))
        else:
            cid, sid = struct.unpack_from('<HH', buf, body)
            topic, p = _string(buf, body + 4, end)
            enc, p = _string(buf, p, end)
            if cid not in self.channels:
                name = _type_name(self.schemas[sid][0]) if sid in self.schemas else ''
                self.channels[cid] = Channel(cid, topic, name, enc, sid)

    def channel_type(self, ch: Channel) -> str:
        """The channel's message type (``pkg/msg/Type``; '' while its schema is unknown)."""
        if not ch.type and ch.schema_id in self.schemas:  # schema seen after the channel
            ch.type = _type_name(self.schemas[ch.schema_id][0])
        return ch.type

    # -- message records --------------------------------------------------------------------
    def locate(self, mm, ck: Chunk | None, raw, buf: np.ndarray):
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
        hdr = records_view(buf, _INDEX_DT)[off]
        rlen = hdr['len'].astype(np.int64)
        chan = np.repeat(np.array(cids, np.int64), counts)
        if not (np.all(hdr['op'] == _MESSAGE) and np.all(hdr['chan'] == chan)
                and np.all(hdr['len'] >= MSG_HEAD - 9) and np.all(hdr['len'] < n)):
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
                    if ln < MSG_HEAD - 9:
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
        rlen = records_view(buf, _INDEX_DT)[off]['len'].astype(np.int64)
        return _group(off, chan, rlen)
