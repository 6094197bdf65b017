"""Write rosbag2-compatible (Jazzy, metadata version 9) MCAP bags from serialized CDR data.

The layout matches what ``ros2 bag record -s mcap`` produces, so ``ros2 bag info/play``,
``rosbags`` and Foxglove open the result:

* ``<bag_dir>/<name>_0.mcap`` with profile ``ros2``; schemas ``pkg/msg/Type`` (encoding
  ``ros2msg``, full concatenated ``.msg`` text); channels with encoding ``cdr`` and metadata
  ``offered_qos_profiles`` (YAML string) and ``topic_type_hash`` (RIHS01);
  a ``rosbag2`` metadata record (``serialized_metadata``) and a Statistics record.
* ``<bag_dir>/metadata.yaml`` (``rosbag2_bagfile_information``).

The MCAP file (https://mcap.dev/spec) is written by this module, not by
``mcap.writer.Writer``: the recorder writes every message of the graph, and mcap's per-message
path (a record object, a ``struct.pack`` per field) cost 17-25 µs a message
(``python -m oossim_ros.tools.bench_writer``; now ~3.5 µs, zstd included).
:meth:`BagWriter.write` appends one Message record (one ``struct.pack``) to the open chunk's
buffer and two integers to its channel's message index.  The file holds, in order: magic,
Header; then, as they are added, Schema and Channel records (top level, so each precedes
every message of its channel), Metadata records and the chunks; each Chunk record (its
messages, compressed zstd / lz4 / none, CRC-32 of the uncompressed records) is followed by
one Message Index record per channel with messages in it (in channel id order).  A chunk is
finished once its records reach ``chunk_size`` bytes (so a chunk exceeds ``chunk_size`` by
less than one message).  :meth:`BagWriter.close` adds the last chunk, the ``rosbag2``
Metadata record, Data End (CRC 0: not computed), the summary (Schemas, Channels,
Statistics, Chunk Indexes, Metadata Indexes, a Summary Offset per group), Footer (with the
summary CRC) and the closing magic.

Crash safety: every ``flush_interval_s`` (checked in :meth:`BagWriter.write`) the open chunk is
finished and written with its message indexes, the file flushed and ``os.fsync``-ed.  A
SIGKILLed process thus leaves a footer-less file whose flushed chunks a streaming reader
(``mcap.reader.NonSeekingReader``, :mod:`oossim_ros.wire.bag_reader`) still decodes (a full
rewrite, e.g. ``mcap recover``, is untested here).  Writes only trigger the check, so an idle
recorder should call :meth:`BagWriter.flush` from a timer.

No ROS imports: data arrives already serialized (e.g. from raw subscriptions).
"""

from __future__ import annotations

import contextlib
import json
import os
import struct
import sys
import threading
import time
import zlib
from pathlib import Path
from typing import Any, Callable, Iterator

import yaml

__all__ = ['BagWriter', 'default_qos', 'message_definition', 'type_hash']

LIBRARY = 'oossim_ros bag_writer'
ROS_DISTRO = 'jazzy'
METADATA_VERSION = 9

_PRIMITIVES = frozenset({
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
    'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring',
})
_SEPARATOR = '=' * 80
# RMW_DURATION_INFINITE, as Jazzy publishers report it for unset deadline/lifespan/lease.
_INFINITE = {'sec': 9223372036, 'nsec': 854775807}
_COMPRESSION = {'zstd': 'zstd', 'lz4': 'lz4', 'none': '', '': ''}   # -> the chunks' field


def default_qos(**overrides: Any) -> dict[str, Any]:
    """A full rosbag2 v9 QoS map (reliable, keep_last 10, volatile), with ``overrides`` applied."""
    qos: dict[str, Any] = {
        'history': 'keep_last',
        'depth': 10,
        'reliability': 'reliable',
        'durability': 'volatile',
        'deadline': dict(_INFINITE),
        'lifespan': dict(_INFINITE),
        'liveliness': 'automatic',
        'liveliness_lease_duration': dict(_INFINITE),
        'avoid_ros_namespace_conventions': False,
    }
    qos.update(overrides)
    return qos


def _split_type(type_name: str) -> tuple[str, str]:
    """``pkg/msg/Type`` or ``pkg/Type`` -> ``(pkg, Type)``."""
    parts = type_name.strip().split('/')
    if len(parts) == 3 and parts[1] == 'msg':
        return parts[0], parts[2]
    if len(parts) == 2:
        return parts[0], parts[1]
    raise ValueError(f'not a message type name: {type_name!r}')


def _prefixes() -> list[Path]:
    """Install prefixes to search: ``AMENT_PREFIX_PATH`` entries, then ``sys.prefix``."""
    found = [Path(p) for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    return found + [Path(sys.prefix)]


def _find_share_file(pkg: str, name: str, ext: str) -> Path | None:
    for prefix in _prefixes():
        path = prefix / 'share' / pkg / 'msg' / f'{name}.{ext}'
        if path.is_file():
            return path
    return None


def _field_dependencies(text: str, pkg: str) -> set[str]:
    """Non-primitive field types of a .msg text, as ``pkg/Type`` names."""
    deps: set[str] = set()
    for line in text.splitlines():
        line = line.strip()
        if not line or line.startswith('#'):
            continue
        ftype = line.split()[0].split('[', 1)[0].split('<', 1)[0]
        if ftype in _PRIMITIVES:
            continue
        if ftype == 'Header':
            deps.add('std_msgs/Header')
        elif '/' in ftype:
            deps.add('/'.join(_split_type(ftype)))
        else:
            deps.add(f'{pkg}/{ftype}')
    return deps


def message_definition(type_name: str) -> str:
    """Concatenated definition of ``type_name`` the way rosbag2_storage_mcap builds it.

    The type's own .msg text, then each dependency once (depth-first; siblings in sorted
    order, as rosbag2's ``std::set`` yields them), each introduced by a line of 80 ``=``
    and ``MSG: pkg/Type``.  Raises FileNotFoundError if a .msg file is missing.
    """
    seen: set[str] = set()

    def load(name: str) -> tuple[str, str]:
        pkg, msg = _split_type(name)
        path = _find_share_file(pkg, msg, 'msg')
        if path is None:
            raise FileNotFoundError(
                f'no {pkg}/msg/{msg}.msg under {[str(p) for p in _prefixes()]}')
        return pkg, path.read_text(encoding='utf-8')

    def expand(name: str, depth: int) -> str:
        if depth <= 0:
            raise RecursionError(f'message definition of {type_name} nests too deeply')
        pkg, text = load(name)
        out = text
        for dep in sorted(_field_dependencies(text, pkg)):
            if dep not in seen:
                seen.add(dep)
                out += f'\n{_SEPARATOR}\nMSG: {dep}\n' + expand(dep, depth - 1)
        return out

    return expand(type_name, 50)


def type_hash(type_name: str) -> str:
    """RIHS01 hash from the installed ``<Type>.json`` type description, or ``''``."""
    pkg, msg = _split_type(type_name)
    path = _find_share_file(pkg, msg, 'json')
    if path is None:
        return ''
    try:
        hashes = json.loads(path.read_text(encoding='utf-8')).get('type_hashes', [])
    except (OSError, ValueError):
        return ''
    full = f'{pkg}/msg/{msg}'
    return next((h.get('hash_string', '') for h in hashes if h.get('type_name') == full), '')


# -- MCAP encoding (https://mcap.dev/spec; integers little-endian) ---------------------------
MAGIC = b'\x89MCAP0\r\n'
_HEADER, _FOOTER, _SCHEMA, _CHANNEL, _MESSAGE, _CHUNK, _MESSAGE_INDEX, _CHUNK_INDEX = range(1, 9)
_STATISTICS, _METADATA, _METADATA_INDEX, _SUMMARY_OFFSET, _DATA_END = range(0x0B, 0x10)
# Message record: opcode, length, channel_id u16, sequence u32, log_time u64, publish_time u64
_MESSAGE_HEAD = struct.Struct('<BQHIQQ')
_MESSAGE_FIXED = _MESSAGE_HEAD.size - 9       # record length = 22 + len(data)
# Chunk record up to its compression string: opcode, length, message start/end time,
# uncompressed size, uncompressed CRC-32
_CHUNK_HEAD = struct.Struct('<BQQQQI')
_U16, _U32, _U64 = struct.Struct('<H'), struct.Struct('<I'), struct.Struct('<Q')
_monotonic = time.monotonic


def _str(value: str) -> bytes:
    """MCAP String: u32 byte length, UTF-8."""
    raw = value.encode('utf-8')
    return _U32.pack(len(raw)) + raw


def _map(items: dict[str, str]) -> bytes:
    """MCAP Map<String, String>: u32 byte length, then the pairs (insertion order)."""
    body = b''.join(_str(k) + _str(v) for k, v in items.items())
    return _U32.pack(len(body)) + body


def _record(opcode: int, body: bytes) -> bytes:
    """opcode u8, length u64, body."""
    return struct.pack('<BQ', opcode, len(body)) + body


def _compressor(compression: str) -> Callable[[bytearray], bytes] | None:
    """The chunk compression function for an MCAP compression name (None: uncompressed)."""
    if compression == 'zstd':
        import zstandard
        return zstandard.ZstdCompressor(level=3).compress   # as mcap's writer compresses
    if compression == 'lz4':
        import lz4.frame
        return lz4.frame.compress
    return None


class _Channel:
    """A channel's writer state; :meth:`BagWriter.write` touches ``count`` and ``index``."""

    __slots__ = ('id', 'count', 'index', 'info')

    def __init__(self, channel_id: int, info: dict[str, Any]) -> None:
        self.id = channel_id
        self.count = 0              # messages written = the next message's sequence number
        self.index: list[int] = []  # the open chunk's entries: log_time, offset, log_time, ...
        self.info = info


class BagWriter:
    """Writes one rosbag2 MCAP bag directory.  Use as a context manager or call :meth:`close`.

    Thread-safe; :meth:`close` may be called from a signal handler, even one that interrupted
    another method in the same thread: the close then runs as soon as that call returns.
    """

    def __init__(self, bag_dir: str | Path, *, chunk_size: int = 1 << 20,
                 compression: str = 'zstd', flush_interval_s: float = 1.0) -> None:
        self._bag_dir = Path(bag_dir)
        if self._bag_dir.exists():
            raise FileExistsError(f'bag directory already exists: {self._bag_dir}')
        if compression not in _COMPRESSION:
            raise ValueError(f'compression must be one of zstd, lz4, none; got {compression!r}')
        self._compression = _COMPRESSION[compression]
        self._compress = _compressor(self._compression)
        self._bag_dir.mkdir(parents=True)
        self._mcap_path = self._bag_dir / f'{self._bag_dir.name}_0.mcap'
        self._file = open(self._mcap_path, 'wb')
        self._pos = 0                      # bytes written to the file
        self._chunk_size = chunk_size
        self._buf = bytearray()            # the open chunk's records (Message records only)
        self._flush_interval = flush_interval_s
        self._next_flush = _monotonic() + flush_interval_s
        self._lock = threading.RLock()
        self._schemas: dict[str, int] = {}
        self._topics: dict[str, dict[str, Any]] = {}  # topic -> info (channel id, type, ...)
        self._chans: dict[int, _Channel] = {}
        # summary records, in file order
        self._schema_records: list[bytes] = []
        self._channel_records: list[bytes] = []
        self._chunk_indexes: list[bytes] = []
        self._metadata_indexes: list[bytes] = []
        self._t_min: int | None = None     # log time range of the finished chunks
        self._t_max = 0
        self._busy = False
        self._close_pending = False
        self._closed = False
        self._out(MAGIC + _record(_HEADER, _str('ros2') + _str(LIBRARY)))
        self._file_sync()

    # -- properties -------------------------------------------------------------------------
    @property
    def bag_dir(self) -> Path:
        """The bag directory."""
        return self._bag_dir

    @property
    def mcap_path(self) -> Path:
        """The single storage file ``<bag_dir>/<name>_0.mcap``."""
        return self._mcap_path

    @property
    def message_count(self) -> int:
        """Messages written so far."""
        return sum(ch.count for ch in list(self._chans.values()))

    @property
    def closed(self) -> bool:
        """Whether :meth:`close` has finished the bag."""
        return self._closed

    # -- writing ----------------------------------------------------------------------------
    def add_topic(self, topic: str, type_name: str, qos: list[dict] | None = None) -> int:
        """Register ``topic`` of ``type_name`` (``pkg/msg/Type``); returns its channel id.

        Idempotent per topic.  ``qos`` is the list of offered QoS maps (each merged over
        :func:`default_qos`); ``None`` means one default profile.
        """
        with self._op():
            if topic in self._topics:
                return self._topics[topic]['channel_id']
            pkg, msg = _split_type(type_name)
            full = f'{pkg}/msg/{msg}'
            channel_id = len(self._chans) + 1
            if channel_id > 0xFFFF:
                raise ValueError(f'{topic}: an MCAP file has at most 65535 channels')
            profiles = [default_qos(**p) for p in (qos if qos is not None else [{}])]
            digest = type_hash(full)
            channel_meta = {'offered_qos_profiles': _dump_yaml(profiles),
                            'topic_type_hash': digest}
            if full not in self._schemas:
                text = message_definition(full).encode('utf-8')
                schema_id = len(self._schemas) + 1
                rec = _record(_SCHEMA, _U16.pack(schema_id) + _str(full) + _str('ros2msg') +
                              _U32.pack(len(text)) + text)
                self._out(rec)
                self._schema_records.append(rec)
                self._schemas[full] = schema_id
            rec = _record(_CHANNEL, struct.pack('<HH', channel_id, self._schemas[full]) +
                          _str(topic) + _str('cdr') + _map(channel_meta))
            self._out(rec)
            self._channel_records.append(rec)
            info = {'channel_id': channel_id, 'name': topic, 'type': full,
                    'qos': profiles, 'hash': digest}
            self._topics[topic] = info
            self._chans[channel_id] = _Channel(channel_id, info)
            return channel_id

    def write(self, channel_id: int, data: bytes, log_time_ns: int,
              publish_time_ns: int) -> None:
        """Append one CDR-serialized message (log time = receive, publish time = send)."""
        # The recorder's hot path: no context manager, one struct.pack, no per-message
        # min/max (chunk time ranges come from the message index at _finish_chunk).
        lock = self._lock
        lock.acquire()
        try:
            self._busy = True
            try:
                if self._closed:
                    raise ValueError(f'bag {self._bag_dir} is closed')
                ch = self._chans.get(channel_id)
                if ch is None:
                    raise KeyError(f'unknown channel id {channel_id}')
                buf = self._buf
                off = len(buf)
                seq = ch.count
                # Each mutation is one in-place add: an exception raised between bytecodes
                # (KeyboardInterrupt) cannot leave half a record or half an index entry.
                buf += _MESSAGE_HEAD.pack(_MESSAGE, _MESSAGE_FIXED + len(data), channel_id,
                                          seq & 0xFFFFFFFF, log_time_ns,
                                          publish_time_ns) + data
                ch.count = seq + 1
                ch.index += (log_time_ns, off)
                if len(buf) >= self._chunk_size:
                    self._finish_chunk()
                if _monotonic() >= self._next_flush:
                    self._flush_locked()
            finally:
                self._busy = False
                if self._close_pending:
                    self.close()
        finally:
            lock.release()

    def flush(self) -> None:
        """Close the open chunk, write it out and fsync (also call it from a timer when idle).

        Without new messages no chunk is written (what was added is still flushed and
        fsynced).  A no-op once closed.
        """
        with self._lock:
            if self._busy:   # from a signal handler that interrupted a call: skip
                return
            # busy before the closed check, so a close() from a signal handler cannot run
            # between the two (the same order in write and _op)
            self._busy = True
            try:
                if not self._closed:
                    self._flush_locked()
            finally:
                self._busy = False
                if self._close_pending:
                    self.close()

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        """Add an MCAP Metadata record ``name`` with string key/values."""
        with self._op():
            self._add_metadata(name, {str(k): str(v) for k, v in data.items()})

    # -- closing ----------------------------------------------------------------------------
    def close(self) -> None:
        """Finish the MCAP (rosbag2 metadata record, summary) and write ``metadata.yaml``.

        Idempotent; never raises on a second call.
        """
        with self._lock:
            if self._closed:
                return
            if self._busy:  # re-entered from a signal handler: finish after the current call
                self._close_pending = True
                return
            self._closed = True
            try:
                self._finish_chunk()
                info = self._bag_metadata()
                self._add_metadata('rosbag2', {'serialized_metadata': _dump_yaml(info)})
                self._finish_file()
                self._file_sync()
            finally:
                self._file.close()
            tmp = self._bag_dir / 'metadata.yaml.tmp'
            tmp.write_text(_dump_yaml({'rosbag2_bagfile_information': info}), encoding='utf-8')
            os.replace(tmp, self._bag_dir / 'metadata.yaml')

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- internals --------------------------------------------------------------------------
    @contextlib.contextmanager
    def _op(self) -> Iterator[None]:
        """Lock, refuse if closed, mark busy; run a close() deferred by a signal handler."""
        with self._lock:
            self._busy = True
            try:
                if self._closed:
                    raise ValueError(f'bag {self._bag_dir} is closed')
                yield
            finally:
                self._busy = False
                if self._close_pending:
                    self.close()

    def _out(self, data: bytes | bytearray) -> None:
        self._file.write(data)
        self._pos += len(data)

    def _file_sync(self) -> None:
        self._file.flush()
        os.fsync(self._file.fileno())

    def _flush_locked(self) -> None:
        self._finish_chunk()
        self._file_sync()
        self._next_flush = _monotonic() + self._flush_interval

    def _add_metadata(self, name: str, data: dict[str, str]) -> None:
        rec = _record(_METADATA, _str(name) + _map(data))
        self._metadata_indexes.append(_record(
            _METADATA_INDEX, struct.pack('<QQ', self._pos, len(rec)) + _str(name)))
        self._out(rec)

    def _finish_chunk(self) -> None:
        """Write the open chunk, then its message indexes (nothing if it has no messages)."""
        buf = self._buf
        if not buf:
            return
        start_time = end_time = None
        indexed: list[_Channel] = []
        index_records: list[bytes] = []
        for ch in self._chans.values():     # channel id order
            ix = ch.index
            if not ix:
                continue
            times = ix[0::2]
            lo, hi = min(times), max(times)
            if start_time is None or lo < start_time:
                start_time = lo
            if end_time is None or hi > end_time:
                end_time = hi
            n = len(ix)
            index_records.append(struct.pack(f'<BQHI{n}Q', _MESSAGE_INDEX, 6 + 8 * n, ch.id,
                                             8 * n, *ix))
            indexed.append(ch)
        data = self._compress(buf) if self._compress is not None else buf
        compression = _str(self._compression)
        body_len = 8 + 8 + 8 + 4 + len(compression) + 8 + len(data)
        chunk_start = self._pos
        self._out(_CHUNK_HEAD.pack(_CHUNK, body_len, start_time, end_time, len(buf),
                                   zlib.crc32(buf)) + compression + _U64.pack(len(data)))
        self._out(data)
        index_start = self._pos
        offsets = []
        for ch, rec in zip(indexed, index_records):
            offsets.append(struct.pack('<HQ', ch.id, self._pos))
            self._out(rec)
        offsets_map = b''.join(offsets)
        self._chunk_indexes.append(_record(
            _CHUNK_INDEX,
            struct.pack('<QQQQ', start_time, end_time, chunk_start, 9 + body_len) +
            _U32.pack(len(offsets_map)) + offsets_map + _U64.pack(self._pos - index_start) +
            compression + struct.pack('<QQ', len(data), len(buf))))
        if self._t_min is None or start_time < self._t_min:
            self._t_min = start_time
        self._t_max = max(self._t_max, end_time)
        for ch in indexed:
            ch.index = []
        self._buf = bytearray()

    def _finish_file(self) -> None:
        """Data End, the summary section, Footer and the closing magic."""
        self._out(_record(_DATA_END, _U32.pack(0)))   # data section CRC: not computed
        counts = b''.join(struct.pack('<HQ', ch.id, ch.count)
                          for ch in self._chans.values() if ch.count)
        statistics = _record(_STATISTICS, struct.pack(
            '<QHIIIIQQ', self.message_count, len(self._schemas), len(self._chans),
            0, len(self._metadata_indexes), len(self._chunk_indexes),
            self._t_min or 0, self._t_max) + _U32.pack(len(counts)) + counts)
        summary_start = self._pos
        groups, offsets = [], []
        at = summary_start
        for opcode, records in ((_SCHEMA, self._schema_records),
                                (_CHANNEL, self._channel_records),
                                (_STATISTICS, [statistics]),
                                (_CHUNK_INDEX, self._chunk_indexes),
                                (_METADATA_INDEX, self._metadata_indexes)):
            if not records:
                continue
            group = b''.join(records)
            groups.append(group)
            offsets.append(_record(_SUMMARY_OFFSET, struct.pack('<BQQ', opcode, at, len(group))))
            at += len(group)
        summary = b''.join(groups + offsets)
        footer = struct.pack('<BQQQ', _FOOTER, 8 + 8 + 4, summary_start, at)
        crc = zlib.crc32(footer, zlib.crc32(summary))
        self._out(summary)
        self._out(footer + _U32.pack(crc) + MAGIC)

    def _bag_metadata(self) -> dict[str, Any]:
        """The ``rosbag2_bagfile_information`` map (Jazzy, version 9)."""
        start = self._t_min or 0
        duration = self._t_max - start if self._t_min is not None else 0
        fname = self._mcap_path.name
        count = self.message_count
        return {
            'version': METADATA_VERSION,
            'storage_identifier': 'mcap',
            'duration': {'nanoseconds': duration},
            'starting_time': {'nanoseconds_since_epoch': start},
            'message_count': count,
            'topics_with_message_count': [
                {'topic_metadata': {'name': t['name'], 'type': t['type'],
                                    'serialization_format': 'cdr',
                                    'offered_qos_profiles': t['qos'],
                                    'type_description_hash': t['hash']},
                 'message_count': self._chans[t['channel_id']].count}
                for t in self._topics.values()],
            'compression_format': '',
            'compression_mode': '',
            'relative_file_paths': [fname],
            'files': [{'path': fname,
                       'starting_time': {'nanoseconds_since_epoch': start},
                       'duration': {'nanoseconds': duration},
                       'message_count': count}],
            'custom_data': {},
            'ros_distro': ROS_DISTRO,
        }


def _dump_yaml(obj: Any) -> str:
    return yaml.safe_dump(obj, default_flow_style=False, sort_keys=False, allow_unicode=True)
