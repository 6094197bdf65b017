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


def per_step(msgs) -> list[bytes]:
    """Raw messages of a per-step topic, one per stamp. A lockstep re-send repeats a step
    from cache; the repeat must be byte-identical to the first (checked here)."""
    first: dict[int, bytes] = {}
    for _, m, raw in msgs:
        s = stamp_ns(m)
        if s in first:
            assert first[s] == raw, f'a repeated step differs (stamp {s})'
        else:
            first[s] = raw
    return [first[s] for s in sorted(first)]
