"""Write rosbag2-compatible (Jazzy, metadata version 9) MCAP bags from serialized CDR data.

The layout matches what ``ros2 bag record -s mcap`` produces, so ``ros2 bag info/play``,
``rosbags`` and Foxglove open the result:

* ``<bag_dir>/<name>_0.mcap`` with profile ``ros2``; schemas ``pkg/msg/Type`` (encoding
  ``ros2msg``, full concatenated ``.msg`` text); channels with encoding ``cdr`` and metadata
  ``offered_qos_profiles`` (YAML string) and ``topic_type_hash`` (RIHS01);
  a ``rosbag2`` metadata record (``serialized_metadata``) and a Statistics record.
* ``<bag_dir>/metadata.yaml`` (``rosbag2_bagfile_information``).

Crash safety: every ``flush_interval_s`` (checked in :meth:`BagWriter.write`) the open chunk is
closed and written with mcap's public ``Writer.flush()`` (mcap >= 1.6: finalizes the chunk plus
its message indexes, then flushes the stream), followed by ``os.fsync``.  A SIGKILLed process
thus leaves a footer-less file whose flushed chunks a streaming reader
(``mcap.reader.NonSeekingReader``) still decodes (a full rewrite, e.g. ``mcap recover``, is
untested here).  Writes only trigger the check, so an idle recorder should call
:meth:`BagWriter.flush` from a timer.

No ROS imports: data arrives already serialized (e.g. from raw subscriptions).
"""

from __future__ import annotations

import contextlib
import json
import os
import sys
import threading
import time
from pathlib import Path
from typing import Any, Iterator

import yaml
from mcap.writer import CompressionType, Writer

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
_COMPRESSION = {'zstd': CompressionType.ZSTD, 'lz4': CompressionType.LZ4,
                'none': CompressionType.NONE, '': CompressionType.NONE}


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
        self._bag_dir.mkdir(parents=True)
        self._mcap_path = self._bag_dir / f'{self._bag_dir.name}_0.mcap'
        self._file = open(self._mcap_path, 'wb')
        self._writer = Writer(self._file, chunk_size=chunk_size,
                              compression=_COMPRESSION[compression])
        self._writer.start(profile='ros2', library=LIBRARY)
        self._flush_interval = flush_interval_s
        self._last_flush = time.monotonic()
        self._lock = threading.RLock()
        self._schemas: dict[str, int] = {}
        self._topics: dict[str, dict[str, Any]] = {}  # topic -> info (channel id, type, ...)
        self._by_channel: dict[int, dict[str, Any]] = {}
        self._count = 0
        self._t_min: int | None = None
        self._t_max = 0
        self._busy = False
        self._close_pending = False
        self._closed = False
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
        return self._count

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
            if full not in self._schemas:
                self._schemas[full] = self._writer.register_schema(
                    name=full, encoding='ros2msg',
                    data=message_definition(full).encode('utf-8'))
            profiles = [default_qos(**p) for p in (qos if qos is not None else [{}])]
            digest = type_hash(full)
            channel_id = self._writer.register_channel(
                topic=topic, message_encoding='cdr', schema_id=self._schemas[full],
                metadata={'offered_qos_profiles': _dump_yaml(profiles),
                          'topic_type_hash': digest})
            info = {'channel_id': channel_id, 'name': topic, 'type': full,
                    'qos': profiles, 'hash': digest, 'count': 0}
            self._topics[topic] = info
            self._by_channel[channel_id] = info
            return channel_id

    def write(self, channel_id: int, data: bytes, log_time_ns: int,
              publish_time_ns: int) -> None:
        """Append one CDR-serialized message (log time = receive, publish time = send)."""
        with self._op():
            info = self._by_channel.get(channel_id)
            if info is None:
                raise KeyError(f'unknown channel id {channel_id}')
            self._writer.add_message(channel_id=channel_id, log_time=log_time_ns, data=data,
                                     publish_time=publish_time_ns, sequence=info['count'])
            info['count'] += 1
            self._count += 1
            self._t_min = log_time_ns if self._t_min is None else min(self._t_min, log_time_ns)
            self._t_max = max(self._t_max, log_time_ns)
            if time.monotonic() - self._last_flush >= self._flush_interval:
                self._flush_locked()

    def flush(self) -> None:
        """Close the open chunk, write it out and fsync (also call it from a timer when idle)."""
        with self._lock:
            if not self._closed and not self._busy:
                self._flush_locked()

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        """Add an MCAP Metadata record ``name`` with string key/values."""
        with self._op():
            self._writer.add_metadata(name, {str(k): str(v) for k, v in data.items()})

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
                info = self._bag_metadata()
                self._writer.add_metadata('rosbag2', {'serialized_metadata': _dump_yaml(info)})
                self._writer.finish()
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
            if self._closed:
                raise ValueError(f'bag {self._bag_dir} is closed')
            self._busy = True
            try:
                yield
            finally:
                self._busy = False
                if self._close_pending:
                    self.close()

    def _file_sync(self) -> None:
        self._file.flush()
        os.fsync(self._file.fileno())

    def _flush_locked(self) -> None:
        self._writer.flush()  # finalize chunk + message indexes, flush the stream
        os.fsync(self._file.fileno())
        self._last_flush = time.monotonic()

    def _bag_metadata(self) -> dict[str, Any]:
        """The ``rosbag2_bagfile_information`` map (Jazzy, version 9)."""
        start = self._t_min or 0
        duration = self._t_max - start if self._t_min is not None else 0
        fname = self._mcap_path.name
        return {
            'version': METADATA_VERSION,
            'storage_identifier': 'mcap',
            'duration': {'nanoseconds': duration},
            'starting_time': {'nanoseconds_since_epoch': start},
            'message_count': self._count,
            'topics_with_message_count': [
                {'topic_metadata': {'name': t['name'], 'type': t['type'],
                                    'serialization_format': 'cdr',
                                    'offered_qos_profiles': t['qos'],
                                    'type_description_hash': t['hash']},
                 'message_count': t['count']}
                for t in self._topics.values()],
            'compression_format': '',
            'compression_mode': '',
            'relative_file_paths': [fname],
            'files': [{'path': fname,
                       'starting_time': {'nanoseconds_since_epoch': start},
                       'duration': {'nanoseconds': duration},
                       'message_count': self._count}],
            'custom_data': {},
            'ros_distro': ROS_DISTRO,
        }


def _dump_yaml(obj: Any) -> str:
    return yaml.safe_dump(obj, default_flow_style=False, sort_keys=False, allow_unicode=True)
