"""Benchmark: the per-message cost of ``BagWriter.write`` (the recorder's hot path).

    python -m oossim_ros.tools.bench_writer [--messages 200000] [--channels 15]
                                            [--compression zstd] [--chunk-size 1048576]
                                            [--flush-interval 1.0] [--repeat 3]

Writes ``--messages`` messages round-robin over ``--channels`` channels (the graph's
per-step topics and types) into a fresh bag in a temporary directory and prints the wall time
per message.  The payloads are CDR-like (encapsulation header, stamp, frame_id, slowly
varying float64s), 100-200 bytes, prepared before the clock starts, so the timed loop is
``write`` itself: the chunk records, the chunk finalisations (compression, CRC, message
indexes), the periodic flush + fsync every ``--flush-interval`` seconds and, reported
separately, ``close()`` (last chunk, summary, ``metadata.yaml``).  ``loop`` is the cost of the
same Python loop calling a no-op instead, already included in ``write``.

The written bag is checked afterwards with mcap's reader (message, channel and chunk counts).
"""

from __future__ import annotations

import argparse
import math
import statistics
import struct
import sys
import tempfile
import time
from pathlib import Path

from oossim_ros import loop
from oossim_ros.wire import topics
from oossim_ros.wire.bag_writer import BagWriter

_POOL = 512   # distinct payloads per channel (cycled)


def payloads(channel: int, n_channels: int, pool: int = _POOL) -> list[bytes]:
    """``pool`` CDR-like messages of one channel, 100-200 bytes (size fixed per channel)."""
    n_values = 9 + (channel * 12) // max(n_channels - 1, 1)      # 9..21 float64s
    frame = b'world\0'
    head = b'\x00\x01\x00\x00'
    out = []
    for i in range(pool):
        body = struct.pack('<iI', 1_700_000_000 + i // 1000, (i % 1000) * 1_000_000)
        body += struct.pack('<I', len(frame)) + frame
        body += bytes(-len(body) % 8)
        vals = [math.sin(0.001 * i * (k + 1) + channel) * 10 ** (k % 4) for k in range(n_values)]
        out.append(head + body + struct.pack(f'<{n_values}d', *vals))
    return out


def run_once(out: Path, n: int, n_channels: int, compression: str, chunk_size: int,
             flush_interval: float) -> dict:
    types = list(loop.PER_STEP)
    data = [payloads(c, n_channels) for c in range(n_channels)]
    w = BagWriter(out, chunk_size=chunk_size, compression=compression,
                  flush_interval_s=flush_interval)
    ids = []
    for c in range(n_channels):
        t = types[c % len(types)]
        name = '/' + t.name.lstrip('/') + (f'_{c}' if c >= len(types) else '')
        ids.append(w.add_topic(name, t.type))
    # the (channel, payload, time) sequence, prepared outside the timed loop
    t0 = 1_700_000_000_000_000_000
    plan = [(ids[i % n_channels], data[i % n_channels][(i // n_channels) % _POOL],
             t0 + i * 50_000) for i in range(n)]
    write = w.write
    start = time.perf_counter()
    for cid, payload, t in plan:
        write(cid, payload, t, t)
    t_write = time.perf_counter() - start
    start = time.perf_counter()
    w.close()
    t_close = time.perf_counter() - start

    def noop(cid, payload, a, b):
        pass
    start = time.perf_counter()
    for cid, payload, t in plan:
        noop(cid, payload, t, t)
    t_loop = time.perf_counter() - start

    mcap = w.mcap_path
    from mcap.reader import make_reader
    with open(mcap, 'rb') as f:
        s = make_reader(f).get_summary()
    assert s.statistics.message_count == n, s.statistics.message_count
    assert s.statistics.channel_count == n_channels
    assert sum(s.statistics.channel_message_counts.values()) == n
    assert len(s.chunk_indexes) == s.statistics.chunk_count
    raw = sum(len(p) + 31 for c in range(n_channels) for p in data[c]) / (n_channels * _POOL)
    return {'write': t_write, 'close': t_close, 'loop': t_loop,
            'chunks': s.statistics.chunk_count, 'size': mcap.stat().st_size,
            'raw': raw * n}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog='bench_writer', description=__doc__.split('\n\n')[0])
    ap.add_argument('--messages', type=int, default=200_000)
    ap.add_argument('--channels', type=int, default=15)
    ap.add_argument('--compression', default='zstd', choices=['zstd', 'lz4', 'none'])
    ap.add_argument('--chunk-size', type=int, default=1 << 20)
    ap.add_argument('--flush-interval', type=float, default=1.0)
    ap.add_argument('--repeat', type=int, default=3, help='runs; the best and median are shown')
    a = ap.parse_args(argv)
    if a.messages < 1 or a.channels < 1 or a.repeat < 1:
        ap.error('--messages, --channels and --repeat must be >= 1')
    runs = []
    with tempfile.TemporaryDirectory(prefix='oossim-bench-writer-') as tmp:
        for r in range(a.repeat):
            runs.append(run_once(Path(tmp) / f'bag{r}', a.messages, a.channels,
                                 a.compression, a.chunk_size, a.flush_interval))
    us = [1e6 * x['write'] / a.messages for x in runs]
    last = runs[-1]
    print(f'bench_writer: {a.messages} messages over {a.channels} channels, 100-200 B payloads, '
          f'{a.compression}, chunk_size {a.chunk_size}, flush every {a.flush_interval:g} s '
          f'(python {sys.version.split()[0]})')
    print(f'  write: {min(us):.2f} µs/message best, {statistics.median(us):.2f} median '
          f'of {a.repeat} (runs: {", ".join(f"{u:.2f}" for u in us)})')
    print(f'  loop:  {1e6 * min(x["loop"] for x in runs) / a.messages:.2f} µs/message '
          '(the loop alone, included above)')
    print(f'  close: {1e3 * min(x["close"] for x in runs):.1f} ms')
    print(f'  file:  {last["chunks"]} chunks, {last["size"] / 1e6:.1f} MB '
          f'(records / file size = {last["raw"] / last["size"]:.2f})')
    return 0


if __name__ == '__main__':
    sys.exit(main())
