"""The decoding pass over one file: batch by batch, each channel's message records into the
columns of its topic; then the top-level (unchunked) messages."""

from __future__ import annotations

import numpy as np

from oossim_ros.wire.bag_reader.chunks import Batch, batches
from oossim_ros.wire.bag_reader.columns import Columns
from oossim_ros.wire.bag_reader.fixed_layout import decode_records, new_columns
from oossim_ros.wire.bag_reader.records import Channel, McapFile


def columns_for(f: McapFile, ch: Channel, accs: dict[str, Columns]) -> Columns | None:
    """The columns of the channel's topic in ``accs`` (made for the topic's first channel);
    None if the channel's type is not the topic's."""
    typ = f.channel_type(ch)
    acc = accs.get(ch.topic)
    if acc is None:
        acc = accs[ch.topic] = new_columns(typ, f.schemas.get(ch.schema_id), ch.encoding)
    elif acc.type != typ:
        return None
    return acc


class FileDecoder:
    """Decodes one scanned :class:`McapFile`; notes go to the file's ``notes``."""

    def __init__(self, f: McapFile):
        self.file = f
        self.first_log: int | None = None   # time span of the readable chunks (ns)
        self.last_log: int | None = None
        self.good_chunks = 0
        self.unknown_channel_msgs = 0

    def run(self, mm, accs: dict[str, Columns]) -> None:
        """Decode every chunk (and top-level messages) into the per-topic columns."""
        f = self.file
        for nos, buf, errors in batches(mm, f.chunks):
            batch = Batch(buf)
            base = 0
            for no in nos:
                ck = f.chunks[no]
                if errors[no] is not None:
                    f.notes.append(f'{f.path.name}: chunk {no} at byte {ck.rec_off} '
                                   f'unreadable ({errors[no]}); its messages (log time '
                                   f'{ck.start}..{ck.end} ns) are skipped')
                else:
                    self.good_chunks += 1
                    self._span(ck.start, ck.end)
                    part = buf[base:base + ck.size]
                    batch.add(no, base, f.locate(mm, ck, part, part))
                base += ck.size
            self._decode_batch(batch, accs)
        if f.loose:
            buf = np.frombuffer(mm, np.uint8)
            for cid, (offs, rl) in f.loose_records(buf).items():
                self._decode_channel({-1}, cid, mm, buf, offs, rl, accs)
            del buf
        if self.unknown_channel_msgs:
            f.notes.append(f'{f.path.name}: {self.unknown_channel_msgs} messages on '
                           'channels without a Channel record were skipped')

    def _decode_batch(self, batch: Batch, accs: dict[str, Columns]) -> None:
        buf = batch.buf
        for cid, parts in batch.groups.items():
            offs = parts[0][0] if len(parts) == 1 else np.concatenate([p[0] for p in parts])
            rlen = parts[0][1] if len(parts) == 1 else np.concatenate([p[1] for p in parts])
            self._decode_channel(batch.chunks[cid], cid, buf, buf, offs, rlen, accs)

    def _span(self, a: int, b: int) -> None:
        self.first_log = a if self.first_log is None else min(self.first_log, a)
        self.last_log = b if self.last_log is None else max(self.last_log, b)

    def _decode_channel(self, nos: set, cid, raw, buf, offs, rlen, accs) -> None:
        f = self.file
        ch = f.channels.get(cid)
        if ch is None:
            self.unknown_channel_msgs += len(offs)
            return
        acc = columns_for(f, ch, accs)
        if acc is None:
            f.notes.append(f'{f.path.name}: topic {ch.topic}: channel {cid} has type '
                           f'{ch.type}, not {accs[ch.topic].type}; its {len(offs)} '
                           'messages were skipped')
            return
        f.chunks_of.setdefault(cid, set()).update(nos)
        decode_records(acc, raw, buf, offs, rlen)

    def truncation_note(self, t0: int | None) -> str | None:
        """What a truncated file lost (``t0``: the bag's first log time), or None."""
        f = self.file
        if not f.truncated:
            return None
        if f.data_complete:
            return (f'{f.path.name}: summary section incomplete (file cut after the data '
                    'section); all messages were read')
        t = ''
        if self.last_log is not None and t0 is not None:
            t = f' up to t={(self.last_log - t0) / 1e9:.2f} s'
        lost = (f'the rest is lost (~{f.tail} bytes of an incomplete record at the end, '
                'plus whatever the writer had not yet flushed)' if f.tail else
                'the file ends without a summary (writer killed?); whatever the writer had '
                'not yet flushed is lost')
        return (f'file truncated: read {self.good_chunks} complete chunks{t}; {lost} '
                f'[{f.path.name}]')
