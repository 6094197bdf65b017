"""Energy and contact figures of one recorded run, from its bag."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from oossim_ros.wire import topics
from oossim_ros.wire.bag_reader import read_bag
from oossim_ros.analysis.common import columns, join, seconds
from oossim_ros.analysis.contacts import Thresholds, detect_events

# in contact while |ground-truth contact force| > 1 N: the contact ends at the first sample
# not above (off just above on: no hysteresis), contacts are not merged
CONTACT = Thresholds(on_N=1.0, off_N=float(np.nextafter(1.0, np.inf)), min_gap_s=0.0)


@dataclass
class RunMetrics:
    contacts: list[tuple[int, int]]      # (first, last) step index of each contact
    energy_ratios: list[float]           # kinetic energy after / before each contact
    min_passivity: float                 # min over time of W + E_d (tdpa)
    min_passivity_time: float
    rms_command_error: float             # RMS ‖v2 − v1‖
    kinetic_energy: np.ndarray
    min_channel: float                   # min over time of W_c (delay + controller + robot)


def run_metrics(bag: Path, period: float) -> RunMetrics:
    """Series joined by stamp (a lockstep re-send counts once)."""
    stamps, (plant, sat, tdpa, v1, v2) = join(
        read_bag(bag), topics.PLANT_RECORD, topics.SAT_RECORD, topics.TDPA_RECORD,
        topics.SAT_TWIST, topics.TDPA_TWIST)
    contact = plant[:, columns(topics.PLANT_RECORD, 'fx', 'fy', 'fz')]   # ground truth
    ke = sat[:, columns(topics.SAT_RECORD, 'kinetic_energy')[0]]
    passivity, channel = tdpa[:, columns(topics.TDPA_RECORD, 'passivity', 'channel')].T
    n = len(ke)
    contacts = detect_events(seconds(stamps), np.linalg.norm(contact, axis=1), CONTACT)
    ratios = [float(ke[min(b + 1, n - 1)] / ke[max(a - 1, 0)]) for a, b in contacts]
    k = int(np.argmin(passivity))
    err = np.linalg.norm(v2 - v1, axis=1)
    return RunMetrics(contacts, ratios, float(passivity[k]), k * period,
                      float(np.sqrt(np.mean(err ** 2))), ke, float(channel.min()))
