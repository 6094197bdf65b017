"""The bag's data API: :func:`read_bag` reads every topic of a bag into a :class:`BagData`.

Fixed-layout types (:data:`FIXED_LAYOUT`) give log times, stamps and values; other types
(JointState, DiagnosticArray, String, ...) log times (and header stamps, if the header is
the first field), and :meth:`BagData.messages` decodes them on demand with ``mcap_ros2``
(re-reading only the chunks that hold the topic).  Arrays are sorted by log time (stable:
ties keep the recorded order) and read-only (they are the cached data; ``.copy()`` them to
modify in place).  Topic names may be given with or without the leading ``/``
(``'ft_sensor/wrench'`` finds ``'/ft_sensor/wrench'``).
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import numpy as np

from oossim_ros.wire.bag_reader.chunks import records_of
from oossim_ros.wire.bag_reader.columns import Columns
from oossim_ros.wire.bag_reader.decode import FileDecoder, columns_for
from oossim_ros.wire.bag_reader.fixed_layout import FIXED_LAYOUT
from oossim_ros.wire.bag_reader.records import LOG_AT, MSG_HEAD, U64, BagError, McapFile, close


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

    def __init__(self, path: Path, files: list[McapFile], accs: dict[str, Columns],
                 notes: list[str], truncated: bool):
        """``accs``: the columns of every topic of ``files``."""
        self.path = path
        self._files = files
        self.topics = {}
        for f in files:
            for ch in f.channels.values():
                self.topics.setdefault(ch.topic, f.channel_type(ch))
        self.metadata = {}
        for f in files:
            self.metadata.update(f.metadata)
        self.notes = notes
        self.truncated = truncated
        self._data: dict[str, dict[str, Any]] = {}
        for topic in self.topics:
            self._data[topic] = self._finish(topic, accs[topic])

    def _finish(self, topic: str, acc: Columns) -> dict[str, Any]:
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
            vals = acc.result('values', np.empty((0, acc.width)))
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
                    raw, groups = records_of(f, mm, no)
                    for cid in cids:
                        if cid not in groups:
                            continue
                        offs, rlen = groups[cid]
                        for o, ln in zip(offs.tolist(), rlen.tolist()):
                            logs.append(U64.unpack_from(raw, o + LOG_AT)[0])
                            items.append((decoders[cid], bytes(raw[o + MSG_HEAD:o + 9 + ln])))
                    del raw
            finally:
                close(mm)
        order = np.argsort(np.array(logs, np.uint64), kind='stable')
        return [items[i][0](items[i][1]) for i in order.tolist()]

    def __repr__(self) -> str:
        n = sum(len(d['log']) for d in self._data.values())
        return (f'<BagData {self.path}: {len(self.topics)} topics, {n} messages'
                f'{", truncated" if self.truncated else ""}>')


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
    files = [McapFile(p) for p in _mcap_files(path)]
    decoders = [FileDecoder(f) for f in files]
    maps = []
    try:
        for f in files:
            maps.append(f.open())
            f.scan(maps[-1])
        accs: dict[str, Columns] = {}
        for f in files:   # room for what the message indexes announce
            for ch in f.channels.values():
                acc = columns_for(f, ch, accs)
                if acc is not None:
                    acc.cap += f.indexed.get(ch.id, 0)
        for d, mm in zip(decoders, maps):
            d.run(mm, accs)
    finally:
        for mm in maps:
            close(mm)
    firsts = [d.first_log for d in decoders if d.first_log is not None]
    t0 = min(firsts) if firsts else None
    notes: list[str] = []
    for d in decoders:
        note = d.truncation_note(t0)
        if note:
            notes.append(note)
        notes.extend(d.file.notes)
    for f in files:   # topics without messages get (empty) columns too
        for ch in f.channels.values():
            columns_for(f, ch, accs)
    return BagData(path, files, accs, notes, any(f.truncated for f in files))
