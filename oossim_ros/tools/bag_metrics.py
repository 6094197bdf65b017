"""Energy and contact figures of one recorded run, from its bag."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from .summary import mcap_file

CONTACT_FORCE_N = 1.0   # |ground-truth contact force| above this: in contact


@dataclass
class RunMetrics:
    contacts: list[tuple[int, int]]      # (first, last) step index of each contact
    energy_ratios: list[float]           # kinetic energy after / before each contact
    min_passivity: float                 # min over time of W + E_d (tdpa)
    min_passivity_time: float
    rms_command_error: float             # RMS ‖v2 − v1‖
    kinetic_energy: np.ndarray


def read_series(bag: Path, topics: dict[str, str]) -> dict[str, np.ndarray]:
    """{key: array} for {key: topic}; vectors for twists/wrenches/Vector3."""
    want = {t: k for k, t in topics.items()}
    rows: dict[str, list] = {k: [] for k in topics}
    with open(mcap_file(bag), 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, ch, _, m in reader.iter_decoded_messages(topics=list(want)):
            if hasattr(m, 'wrench'):
                a, b = m.wrench.force, m.wrench.torque
                row = [a.x, a.y, a.z, b.x, b.y, b.z]
            elif hasattr(m, 'twist'):
                a, b = m.twist.linear, m.twist.angular
                row = [a.x, a.y, a.z, b.x, b.y, b.z]
            else:
                row = [m.vector.x, m.vector.y, m.vector.z]
            rows[want[ch.topic]].append(row)
    return {k: np.array(v) for k, v in rows.items()}


def contact_intervals(force: np.ndarray) -> list[tuple[int, int]]:
    on = np.linalg.norm(force[:, :3], axis=1) > CONTACT_FORCE_N
    edges = np.flatnonzero(np.diff(on.astype(int)))
    starts = list(edges[on[edges + 1]] + 1) if len(edges) else []
    if on[0]:
        starts.insert(0, 0)
    out = []
    for s in starts:
        rest = np.flatnonzero(~on[s:])
        out.append((int(s), int(s + rest[0] - 1) if len(rest) else len(on) - 1))
    return out


def run_metrics(bag: Path, period: float) -> RunMetrics:
    s = read_series(bag, {'contact': '/robot/contact_wrench', 'energy': '/satellite/energy',
                          'tdpa': '/tdpa/energy', 'v1': '/satellite/twist',
                          'v2': '/tdpa/twist'})
    n = min(len(v) for v in s.values())
    ke = s['energy'][:n, 0]
    contacts = contact_intervals(s['contact'][:n])
    ratios = [float(ke[min(b + 1, n - 1)] / ke[max(a - 1, 0)]) for a, b in contacts]
    passivity = s['tdpa'][:n, 2]
    k = int(np.argmin(passivity))
    err = np.linalg.norm(s['v2'][:n] - s['v1'][:n], axis=1)
    return RunMetrics(contacts, ratios, float(passivity[k]), k * period,
                      float(np.sqrt(np.mean(err ** 2))), ke)
