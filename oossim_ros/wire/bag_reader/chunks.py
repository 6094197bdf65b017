"""Chunk decompression (zstd / lz4 / none, CRC checked) and the batches: consecutive chunks
decompressed by worker threads into one buffer per batch (~32 MiB; the next batch while the
current one is decoded), so that the per-channel numpy work runs once per batch."""

from __future__ import annotations

import threading
import zlib
from collections import deque
from typing import Any

import numpy as np

from oossim_ros.wire.bag_reader.records import Chunk, McapFile

BATCH_BYTES = 32 << 20   # decode chunks in batches of about this many (uncompressed) bytes
WORKERS = 2              # decompression threads (zstd/lz4/crc32 release the GIL)


class ChunkError(Exception):
    """A chunk that cannot be decompressed or parsed."""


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
            raise ChunkError('decompresses to more bytes than the header says')
        return n
    try:
        from compression import zstd as z  # Python >= 3.14
    except ImportError:
        try:
            from backports import zstd as z
        except ImportError:
            raise ChunkError('zstd chunk, but neither zstandard nor backports.zstd is '
                             'installed') from None
    return _copy_into(z.decompress(src), dest)


def _copy_into(data, dest: memoryview) -> int:
    if len(data) != len(dest):
        return len(data)
    dest[:] = data
    return len(data)


def _decompress_into(compression: str, src, dest: memoryview) -> None:
    """Chunk records into ``dest`` (exactly the uncompressed size) or raise ChunkError."""
    try:
        if compression in ('', 'none'):
            n = _copy_into(src, dest)
        elif compression == 'zstd':
            n = _zstd_into(src, dest)
        elif compression == 'lz4':
            import lz4.frame
            n = _copy_into(lz4.frame.decompress(src), dest)
        else:
            raise ChunkError(f'unsupported compression {compression!r}')
    except ChunkError:
        raise
    except Exception as exc:  # noqa: BLE001 - any codec error makes the chunk unreadable
        raise ChunkError(f'{compression or "uncompressed"} data unreadable: {exc}') from None
    if n != len(dest):
        raise ChunkError(f'decompressed to {n} bytes, the chunk header says {len(dest)}')


def chunk_into(mm, ck: Chunk, dest: memoryview, check_crc: bool = True) -> None:
    """Decompress a chunk's records into ``dest`` (len = uncompressed size)."""
    # (no explicit release: a codec may still hold the view while its error propagates;
    # the mapping is closed, or freed, once the last view is gone)
    _decompress_into(ck.compression, memoryview(mm)[ck.data_off:ck.data_off + ck.data_len],
                     dest)
    if check_crc and ck.crc and zlib.crc32(dest) != ck.crc:
        raise ChunkError('CRC mismatch')


def records_of(f: McapFile, mm, no: int) -> tuple[Any, dict]:
    """(buffer, {channel id: (offsets, record lengths)}) of chunk ``no`` of ``f`` (-1: the
    top-level messages, in the file itself); the chunk's CRC is not checked."""
    if no < 0:
        return mm, f.loose_records(np.frombuffer(mm, np.uint8))
    ck = f.chunks[no]
    raw = np.empty(ck.size, np.uint8)
    chunk_into(mm, ck, memoryview(raw), check_crc=False)
    return raw, f.locate(mm, ck, raw, raw)


class Batch:
    """Decompressed chunks (one buffer) waiting to be decoded together."""

    def __init__(self, buf: np.ndarray):
        self.buf = buf
        self.groups: dict[int, list] = {}   # channel id -> [(offsets in buf, lengths)]
        self.chunks: dict[int, set] = {}    # channel id -> chunk numbers

    def add(self, no: int, base: int, groups: dict) -> None:
        for cid, (offs, rlen) in groups.items():
            self.groups.setdefault(cid, []).append((offs + base if base else offs, rlen))
            self.chunks.setdefault(cid, set()).add(no)


def batches(mm, chunks: list[Chunk]):
    """(chunk numbers, buffer, {chunk: ChunkError or None}) per batch, decompressed ahead."""
    from concurrent.futures import ThreadPoolExecutor
    plan: list[list[int]] = []
    size = 0
    for no, ck in enumerate(chunks):
        if not plan or size + ck.size > BATCH_BYTES:
            plan.append([])
            size = 0
        plan[-1].append(no)
        size += ck.size

    def work(ck, dest):
        try:
            chunk_into(mm, ck, dest)
            return None
        except ChunkError as exc:
            return exc

    pool: list[np.ndarray] = []   # batch buffers are reused (fresh memory is slow)

    def submit(ex, nos):
        size = sum(chunks[n].size for n in nos)
        big = next((b for b in pool if len(b) >= size), None)
        if big is None:
            big = np.empty(max(size, BATCH_BYTES), np.uint8)
        else:
            pool.remove(big)
        buf = big[:size]
        mv = memoryview(buf)
        futs, base = [], 0
        for n in nos:
            ck = chunks[n]
            futs.append((n, ex.submit(work, ck, mv[base:base + ck.size])))
            base += ck.size
        return nos, buf, futs, big

    with ThreadPoolExecutor(max_workers=WORKERS) as ex:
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
