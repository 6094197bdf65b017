"""Benchmark: bag decoding with oossim_ros.wire.bag_reader versus plain mcap_ros2.

    python -m oossim_ros.tools.bench_decode [--minutes 10] [--rate 1000] [--keep DIR]
                                            [--mcap-ros2-limit 500000] [--flush-steps 500]
                                            [--seed N] [--bag EXISTING_BAG_DIR]

Recording a 10-minute 1 kHz bag with the real graph would take about an hour, so this
SYNTHESISES one with the project's own BagWriter: exactly the topics and message types the
graph records per step (``loop.PER_STEP`` at ``--rate``: the stamped geometry_msgs types,
the four ``oossim_interfaces`` records and the clock, frame_ids as the nodes set them),
1 Hz diagnostics from every stepping node, the latched parameter strings and the recorder's
metadata records.  The CDR is real: one template per topic is serialized with
``rclpy.serialization.serialize_message`` and its stamp and float64 fields are patched with
numpy at byte offsets found from sentinel values (the float64 fields of each type are found
by walking its message definition and named by ``topics.LAYOUTS``); a sample of every topic
is deserialized again with rclpy to check it.  The chunk is flushed every ``--flush-steps`` steps, as the
recorder's flush timer (0.5 s) does at 1 kHz real time.

Then it times, in the same run, (a) ``read_bag`` + ``values()`` of every fixed-layout topic
and (b) the plain mcap_ros2 decoder (``iter_decoded_messages``) over the same bag, stopped
after ``--mcap-ros2-limit`` messages and extrapolated, and says whether the goal (a
10-minute 1 kHz bag in under 30 s) is met.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import os
import re
import shutil
import struct
import sys
import tempfile
import time
from functools import lru_cache
from pathlib import Path

import numpy as np

from oossim_ros import loop
from oossim_ros import __version__

from oossim_ros.ros.messages import message_class
from oossim_ros.wire import topics

GOAL_S = 30.0
T0_NS = 1_750_000_000_000_000_000   # wall-clock epoch of the synthetic log times
_NS = 1_000_000_000

# frame_id per topic, as the nodes publish them (the output ports of loop.BLOCKS); /clock
# has no header
FRAMES = {p.topic.name: p.frame for b in loop.BLOCKS for p in b.outputs}
FRAMES[topics.CLOCK.name] = None
# the nodes that publish diagnostics once per second of message time (step nodes + plant)
DIAG_NODES = tuple(b.node for b in loop.BLOCKS)
PARAM_NODES = ('recorder',) + DIAG_NODES

_SEC, _NSEC = 1_234_567_890, 987_654_321   # stamp sentinels
_ARRAY = re.compile(r'double\[(\d+)\]')
_PATH = re.compile(r'([A-Za-z_]\w*)(?:\[(\d+)\])?')


def _float_paths(cls, prefix: str = '') -> list[str]:
    """Paths of every float64 of a message in CDR order (``a.b``, ``a[i]`` for arrays),
    its leading std_msgs/Header left out."""
    out: list[str] = []
    for i, (name, typ) in enumerate(cls.get_fields_and_field_types().items()):
        if i == 0 and not prefix and typ == 'std_msgs/Header':
            continue
        m = _ARRAY.fullmatch(typ)
        if typ == 'double':
            out.append(prefix + name)
        elif m:
            out += [f'{prefix}{name}[{j}]' for j in range(int(m.group(1)))]
        elif '/' in typ:
            out += _float_paths(message_class(typ), f'{prefix}{name}.')
        else:
            raise TypeError(f'{cls.__name__}.{prefix}{name}: {typ} is not a fixed-layout field')
    return out


@lru_cache(maxsize=None)
def fields(type_name: str) -> tuple[str, ...]:
    """Message paths of the float64 fields of a fixed-layout type, in the column order of
    BagData.values(): the message definition's float64s in CDR order are the fields
    ``topics.LAYOUTS`` names, which bag_reader.FIXED_LAYOUT orders as columns."""
    from oossim_ros.wire.bag_reader import FIXED_LAYOUT
    if type_name == topics.CLOCK.type:
        return ()
    paths = _float_paths(message_class(type_name))
    names = topics.LAYOUTS[type_name]
    if len(paths) != len(names):
        raise RuntimeError(f'{type_name}: {len(paths)} float64 fields in the message, '
                           f'topics.LAYOUTS names {len(names)}')
    path_of = dict(zip(names, paths))
    return tuple(path_of[c] for c in FIXED_LAYOUT[type_name])


def get_field(msg, path: str):
    """The value at a :func:`fields` path (rclpy or mcap_ros2 message)."""
    for part in path.split('.'):
        name, index = _PATH.fullmatch(part).groups()
        msg = getattr(msg, name)
        if index is not None:
            msg = msg[int(index)]
    return msg


def set_field(msg, path: str, value: float) -> None:
    *parents, leaf = path.split('.')
    for part in parents:
        msg = get_field(msg, part)
    name, index = _PATH.fullmatch(leaf).groups()
    if index is None:
        setattr(msg, name, value)
    else:
        getattr(msg, name)[int(index)] = value


def _sentinel(i: int) -> float:
    return 1000.0 + i + 0.123456789   # distinct, exactly representable patterns


def _find_once(data: bytes, pat: bytes, what: str) -> int:
    at = data.find(pat)
    if at < 0 or data.find(pat, at + 1) >= 0:
        raise RuntimeError(f'template: cannot locate {what} uniquely in the CDR')
    return at


class Template:
    """One topic: serialized template and the byte offsets of its stamp and float64s."""

    def __init__(self, topic: str, type_name: str, frame: str | None):
        from rclpy.serialization import serialize_message
        self.topic, self.type, self.frame = topic, type_name, frame
        self.cls = message_class(type_name)
        msg = self.cls()
        if type_name == topics.CLOCK.type:
            stamp = msg.clock
        else:
            stamp = msg.header.stamp
            msg.header.frame_id = frame
        stamp.sec, stamp.nanosec = _SEC, _NSEC
        self.fields = fields(type_name)
        for i, path in enumerate(self.fields):
            set_field(msg, path, _sentinel(i))
        self.n_values = len(self.fields)
        data = bytearray(serialize_message(msg))
        # rclpy leaves alignment padding uninitialised (it varies between calls): find the
        # bytes whose value the message does not depend on and zero them
        self.padding = _padding(bytes(data), self.cls)
        for i in self.padding:
            data[i] = 0
        self.data = bytes(data)
        self.size = len(self.data)
        self.sec_at = _find_once(self.data, struct.pack('<i', _SEC), 'stamp.sec')
        self.nsec_at = _find_once(self.data, struct.pack('<I', _NSEC), 'stamp.nanosec')
        self.value_at = [_find_once(self.data, struct.pack('<d', _sentinel(i)), f'value {i}')
                         for i in range(self.n_values)]

    def block(self, stamps: np.ndarray, values: np.ndarray) -> np.ndarray:
        """(n, size) uint8: the template with the stamps and values of n messages."""
        n = len(stamps)
        out = np.empty((n, self.size), np.uint8)
        out[:] = np.frombuffer(self.data, np.uint8)
        sec, nsec = np.divmod(stamps, _NS)
        out[:, self.sec_at:self.sec_at + 4] = sec.astype('<i4').view(np.uint8).reshape(n, 4)
        out[:, self.nsec_at:self.nsec_at + 4] = nsec.astype('<u4').view(np.uint8).reshape(n, 4)
        vals = np.ascontiguousarray(values, '<f8')
        for j, at in enumerate(self.value_at):
            out[:, at:at + 8] = np.ascontiguousarray(vals[:, j]).view(np.uint8).reshape(n, 8)
        return out

    def expected(self, msg) -> tuple[int, list[float]]:
        """(stamp ns, values in our column order) of a deserialized rclpy message."""
        s = msg.clock if self.type == topics.CLOCK.type else msg.header.stamp
        vals = [get_field(msg, p) for p in self.fields]
        return s.sec * _NS + s.nanosec, [float(v) for v in vals]


def _padding(data: bytes, cls) -> list[int]:
    from rclpy.serialization import deserialize_message
    ref = deserialize_message(data, cls)
    pad = []
    with _quiet_stderr():   # the C deserializer complains about the broken lengths
        for i in range(len(data)):
            mutated = bytearray(data)
            mutated[i] ^= 0x5A
            try:
                same = deserialize_message(bytes(mutated), cls) == ref
            except Exception:  # noqa: BLE001 - a length/terminator byte: part of the message
                same = False
            if same:
                pad.append(i)
    return pad


@contextlib.contextmanager
def _quiet_stderr():
    sys.stderr.flush()
    saved = os.dup(2)
    try:
        with open(os.devnull, 'w') as null:
            os.dup2(null.fileno(), 2)
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)


def same_but_padding(a: bytes, b: bytes, padding: list[int]) -> bool:
    """Equal CDR, ignoring the (uninitialised) alignment padding bytes."""
    if len(a) != len(b):
        return False
    x, y = bytearray(a), bytearray(b)
    for i in padding:
        x[i] = y[i] = 0
    return x == y


def _signals(rng: np.random.Generator, t: np.ndarray, k: int, params: np.ndarray) -> np.ndarray:
    """Smooth signals plus a little noise (compresses like real data, not like zeros)."""
    amp, freq, phase = params[:, 0], params[:, 1], params[:, 2]
    v = amp * np.sin(2 * np.pi * freq * t[:, None] + phase)
    return v + 1e-3 * amp * rng.standard_normal((len(t), k))


def synthesize(bag_dir: str | Path, minutes: float = 10.0, rate: float = 1000.0, *,
               seed: int = 0, flush_steps: int = 500, collect: bool = False,
               progress=None) -> dict:
    """Write the synthetic graph bag; returns {'messages': n, ...} (+ 'expected' if collect).

    ``expected`` = {topic: {'log', 'stamp', 'values', 'frame'}} as BagData should read it.
    """
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String

    import yaml

    from oossim_ros.wire.bag_reader import FIXED_LAYOUT
    from oossim_ros.wire.bag_writer import BagWriter

    rng = np.random.default_rng(seed)
    period = int(round(_NS / rate))
    steps = int(round(minutes * 60 * rate))
    per_step = list(loop.PER_STEP)
    temps = [Template('/' + t.name.lstrip('/'), t.type, FRAMES.get(t.name, topics.FRAME_WORLD))
             for t in per_step]
    params = [np.column_stack([rng.uniform(0.1, 10, tp.n_values),       # amplitude
                               rng.uniform(0.05, 2, tp.n_values),       # frequency
                               rng.uniform(0, 2 * np.pi, tp.n_values)])  # phase
              for tp in temps]
    expected: dict = {tp.topic: {'log': [], 'stamp': [], 'values': [], 'frame': tp.frame or ''}
                      for tp in temps} if collect else {}
    count = 0
    # flushes come from flush_steps only (as the recorder's timer would at real time)
    w = BagWriter(bag_dir, flush_interval_s=1e9)
    try:
        w.add_metadata('oossim', {'package_version': __version__, 'scenario': 'bench_decode',
                                  'seed': str(seed), 'run_parameters': '',
                                  'created_unix_ns': str(T0_NS)})
        w.add_metadata('oossim_bench', {'minutes': repr(minutes), 'rate': repr(rate),
                                        'steps': str(steps), 'flush_steps': str(flush_steps)})
        chans = [w.add_topic(tp.topic, tp.type) for tp in temps]
        diag_ch = w.add_topic('/' + topics.DIAGNOSTICS.name, topics.DIAGNOSTICS.type)
        par_ch = w.add_topic('/' + topics.PARAMETERS.name, topics.PARAMETERS.type,
                             [{'durability': 'transient_local', 'depth': 1}])
        node_params = []
        for i, node in enumerate(PARAM_NODES):
            text = yaml.safe_dump({'node': f'/{node}', 'package_version': __version__,
                                   'parameters': {'seed': seed}}, sort_keys=False)
            node_params.append(text)
            w.write(par_ch, serialize_message(String(data=text)), T0_NS - 10_000 + i,
                    T0_NS - 10_000 + i)
            count += 1
        # receive order within a step: plant outputs, then the chain downstream
        offsets = (np.arange(len(temps)) + 1) * 20_000
        block_steps = 5000
        diag_every = int(round(rate))
        for b0 in range(0, steps, block_steps):
            ks = np.arange(b0, min(b0 + block_steps, steps))
            n = len(ks)
            stamps = ks * period
            t = stamps / _NS
            raw, logs = [], []
            for j, tp in enumerate(temps):
                vals = _signals(rng, t, tp.n_values, params[j])
                if tp.type == topics.TCP_POSE.type:     # a unit quaternion, slowly
                    ang = 0.1 * t * (j + 1)              # turning about z
                    quat = [FIXED_LAYOUT[tp.type].index(c) for c in ('qw', 'qx', 'qy', 'qz')]
                    vals[:, quat] = np.column_stack([np.cos(ang / 2), np.zeros(n), np.zeros(n),
                                                     np.sin(ang / 2)])
                log = T0_NS + stamps + offsets[j] + rng.integers(0, 5000, n)
                blk = tp.block(stamps, vals)
                raw.append(blk.tobytes())
                logs.append(log.tolist())
                if collect:
                    e = expected[tp.topic]
                    e['log'].append(log)
                    e['stamp'].append(stamps.copy())
                    e['values'].append(vals)
            sizes = [tp.size for tp in temps]
            for i, k in enumerate(ks.tolist()):
                for j, ch in enumerate(chans):
                    s = sizes[j]
                    lt = logs[j][i]
                    w.write(ch, raw[j][i * s:(i + 1) * s], lt, lt)
                count += len(chans)
                if k % diag_every == 0:
                    for d, node in enumerate(DIAG_NODES):
                        msg = DiagnosticArray()
                        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(k * period, _NS)
                        st = DiagnosticStatus(level=DiagnosticStatus.OK, name=node,
                                              hardware_id='oossim_ros', message='ok')
                        st.values = [KeyValue(key='steps', value=str(k)),
                                     KeyValue(key='rejected_inputs', value='0')]
                        msg.status = [st]
                        lt = T0_NS + k * period + 900_000 + d
                        w.write(diag_ch, serialize_message(msg), lt, lt)
                        count += 1
                if flush_steps and (k + 1) % flush_steps == 0:
                    w.flush()
            if progress:
                progress(min(b0 + block_steps, steps), steps)
        w.add_metadata('oossim_nodes', {f'node_{i}': s for i, s in enumerate(node_params)})
    finally:
        w.close()
    out = {'messages': count, 'steps': steps, 'bag': Path(bag_dir), 'templates': temps}
    if collect:
        for e in expected.values():
            for key in ('log', 'stamp', 'values'):
                e[key] = np.concatenate(e[key]) if e[key] else np.empty(0)
        out['expected'] = expected
    return out


def check_cdr(bag_dir: Path, temps: list[Template], window: int = 3000) -> int:
    """Check the first and last ``window`` messages with rclpy; raise on any difference.

    Each raw CDR (read with mcap's own reader) must deserialize to what bag_reader returns and
    serialize back to the very same bytes.
    """
    from mcap.reader import make_reader
    from rclpy.serialization import deserialize_message, serialize_message

    from oossim_ros.wire.bag_reader import read_bag
    bag = read_bag(bag_dir)
    by_topic = {tp.topic: tp for tp in temps}
    allt = np.sort(np.concatenate([bag.log_time(t) for t in by_topic]))
    w = min(window, len(allt))
    checked = 0
    with open(next(Path(bag_dir).glob('*.mcap')), 'rb') as f:
        reader = make_reader(f)
        for ta, tb in ((allt[0], allt[w - 1]), (allt[-w], allt[-1])):
            for _, ch, m in reader.iter_messages(topics=list(by_topic), starting_at=int(ta),
                                                 ending_at=int(tb)):
                tp = by_topic[ch.topic]
                i = int(np.searchsorted(bag.log_time(ch.topic), m.log_time))
                msg = deserialize_message(m.data, tp.cls)
                stamp, vals = tp.expected(msg)
                ok = (bag.log_time(ch.topic)[i] == m.log_time and bag.stamp(ch.topic)[i] == stamp
                      and same_but_padding(serialize_message(msg), m.data, tp.padding)
                      and np.array_equal(vals, bag.values(ch.topic)[i]))
                if not ok:
                    raise RuntimeError(f'{ch.topic} message {i}: rclpy and bag_reader disagree')
                checked += 1
    return checked


def time_ours(bag_dir: Path) -> tuple[float, int, object]:
    from oossim_ros.wire.bag_reader import FIXED_LAYOUT, read_bag
    t = time.perf_counter()
    bag = read_bag(bag_dir)
    for topic, typ in bag.topics.items():
        if typ in FIXED_LAYOUT:
            bag.values(topic)
            bag.stamp(topic)
            bag.log_time(topic)
    dt = time.perf_counter() - t
    return dt, sum(bag.count(t) for t in bag.topics), bag


def time_mcap_ros2(bag_dir: Path, limit: int) -> tuple[float, int, list]:
    """Decode up to ``limit`` messages with mcap_ros2; returns (s, n, every 997th sample)."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    samples = []
    index: dict[str, int] = {}
    n = 0
    t = time.perf_counter()
    with open(next(Path(bag_dir).glob('*.mcap')), 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, ch, m, msg in reader.iter_decoded_messages():
            i = index.get(ch.topic, 0)
            index[ch.topic] = i + 1
            n += 1
            if n % 997 == 0:
                samples.append((ch.topic, i, m.log_time, msg))
            if n >= limit:
                break
    return time.perf_counter() - t, n, samples


def _row(name: str, n: int, s: float, extra: str = '') -> str:
    return f'{name:<34} {n:>12,} {s:>10.2f} {n / s if s else float("nan"):>12,.0f}  {extra}'


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog='bench_decode', description=__doc__.split('\n\n')[0])
    ap.add_argument('--minutes', type=float, default=10.0, help='simulated minutes (default 10)')
    ap.add_argument('--rate', type=float, default=1000.0, help='steps per second (default 1000)')
    ap.add_argument('--keep', metavar='DIR', help='write the bag to DIR (must not exist) and '
                    'keep it; default: a temporary directory, removed afterwards')
    ap.add_argument('--mcap-ros2-limit', type=int, default=500_000, metavar='N',
                    help='decode at most N messages with mcap_ros2, extrapolate the rest '
                    '(default 500000; 0: skip)')
    ap.add_argument('--flush-steps', type=int, default=500, metavar='K',
                    help='close a chunk every K steps (default 500: the recorder\'s 0.5 s '
                    'flush timer at 1 kHz real time; larger chunks close at 1 MiB anyway)')
    ap.add_argument('--seed', type=int, default=0)
    ap.add_argument('--bag', metavar='DIR', help='time an existing bag (e.g. one kept with '
                    '--keep, or a real run) instead of synthesising one')
    a = ap.parse_args(argv)
    if a.minutes <= 0 or a.rate <= 0:
        ap.error('--minutes and --rate must be positive')
    if a.keep and Path(a.keep).exists():
        ap.error(f'--keep {a.keep} already exists')
    if a.bag and a.keep:
        ap.error('--bag and --keep exclude each other')
    tmp = None
    if a.bag:
        bag_dir = Path(a.bag)
        if not bag_dir.is_dir():
            ap.error(f'--bag {a.bag} is not a bag directory')
    elif a.keep:
        bag_dir = Path(a.keep)
    else:
        tmp = Path(tempfile.mkdtemp(prefix='bench_decode.'))
        bag_dir = tmp / 'bench'
    try:
        if a.bag:
            return _timings(a, bag_dir, minutes=None)
        print(f'synthesising {a.minutes:g} min at {a.rate:g} Hz: {len(loop.PER_STEP)} topics '
              f'per step + diagnostics -> {bag_dir}', flush=True)
        last = [0.0]

        def progress(done, total):
            if done == total or time.monotonic() - last[0] > 10:
                last[0] = time.monotonic()
                print(f'  {done:,}/{total:,} steps', flush=True)
        t = time.perf_counter()
        gen = synthesize(bag_dir, a.minutes, a.rate, seed=a.seed, flush_steps=a.flush_steps,
                         progress=progress)
        size = sum(p.stat().st_size for p in bag_dir.glob('*.mcap'))
        print(f'  {gen["messages"]:,} messages, {size / 1e6:.1f} MB, written in '
              f'{time.perf_counter() - t:.1f} s', flush=True)
        checked = check_cdr(bag_dir, gen['templates'])
        print(f'  CDR check: {checked} messages (first and last) deserialized by rclpy match '
              'their intended values and bag_reader', flush=True)
        return _timings(a, bag_dir, a.minutes * a.rate / 1000.0)
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
        elif a.keep:
            print(f'bag kept: {bag_dir}')


def _timings(a, bag_dir: Path, minutes: float | None) -> int:
    """Time both readers on ``bag_dir``; ``minutes``: equivalent minutes at 1 kHz (None: from
    the bag's own /clock)."""
    size = sum(p.stat().st_size for p in bag_dir.glob('*.mcap'))
    t_cpu = time.process_time()
    ours_s, ours_n, bag = time_ours(bag_dir)
    ours_cpu = time.process_time() - t_cpu
    if minutes is None:
        steps = bag.count('/clock') if bag.has('/clock') else 0
        minutes = steps / 60_000.0
        print(f'bag {bag_dir}: {ours_n:,} messages, {size / 1e6:.1f} MB, '
              f'{steps:,} clock steps ({minutes:.2f} min at 1 kHz)')
    from oossim_ros.wire.bag_reader import FIXED_LAYOUT
    from oossim_ros.wire.bag_reader.chunks import WORKERS
    rows = [_row('bag_reader: read_bag + values()', ours_n, ours_s,
                 f'CPU {ours_cpu:.2f} s (main + {WORKERS} decompression threads)')]
    if bag.notes:
        print('  notes:', *bag.notes, sep='\n    ')
    m_n = 0
    if a.mcap_ros2_limit > 0:
        m_s, m_n, samples = time_mcap_ros2(bag_dir, a.mcap_ros2_limit)
        full = m_s / m_n * ours_n if m_n else float('nan')
        how = 'measured' if m_n >= ours_n else f'{ours_n:,} msgs: ~{full:.0f} s extrapolated'
        rows.append(_row('mcap_ros2: iter_decoded_messages', m_n, m_s, how))
        bad = 0
        for topic, i, log, msg in samples:   # the two readers agree on what they read
            if bag.log_time(topic)[i] != log:
                bad += 1
            elif bag.topics[topic] in FIXED_LAYOUT:
                bad += not np.array_equal(bag.values(topic)[i],
                                          [get_field(msg, p) for p in fields(bag.topics[topic])])
        print(f'  cross-check with mcap_ros2: {len(samples)} samples, {bad} mismatches')
    print()
    print(f'{"reader":<34} {"messages":>12} {"seconds":>10} {"messages/s":>12}')
    print('\n'.join(rows))
    if m_n:
        print(f'speed-up: {(ours_n / ours_s) / (m_n / m_s):.0f}x')
    scale = 10.0 / minutes if minutes else float('nan')
    est = ours_s * scale
    met = est < GOAL_S
    extra = '' if abs(scale - 1) < 1e-9 else \
        f' (extrapolated linearly from {minutes:g} min at 1 kHz)'
    print(f'goal: 10-min 1 kHz bag analysed in < {GOAL_S:.0f} s: '
          f'{"MET" if met else "NOT MET"} ({est:.1f} s{extra})')
    return 0 if met else 1


if __name__ == '__main__':
    sys.exit(main())
