"""Reading bags back in tests with independent readers (rosbags, mcap)."""

from pathlib import Path

from mcap.reader import make_reader
from rosbags.highlevel import AnyReader


def read_topics(bag: Path) -> dict[str, list[tuple[int, object, bytes]]]:
    """{topic: [(log_time, decoded message, raw CDR), ...]} via rosbags."""
    out: dict[str, list] = {}
    with AnyReader([bag]) as reader:
        for conn, t, raw in reader.messages():
            out.setdefault(conn.topic, []).append((t, reader.deserialize(raw, conn.msgtype), raw))
    return out


def stamp_ns(msg) -> int:
    s = msg.header.stamp if hasattr(msg, 'header') else msg.clock
    return s.sec * 1_000_000_000 + s.nanosec


def mcap_metadata(bag: Path) -> dict[str, dict[str, str]]:
    with open(next(Path(bag).glob('*.mcap')), 'rb') as f:
        return {m.name: dict(m.metadata) for m in make_reader(f).iter_metadata()}
