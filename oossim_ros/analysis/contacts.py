"""Contact events of a recorded run: detection and per-event impulse, speeds, energies.

Force source: ``/robot/record`` fx … tz (the plant's ground truth: MuJoCo contacts +
scripted pushes; its sample k is the mean force over [(k−1)T, kT]); if missing,
``/ft_sensor/wrench``
with thresholds above its noise. Detection on ‖f‖: an event starts above ``on_N`` and
ends below ``off_N`` (hysteresis); events closer than ``min_gap_s`` are merged.

Per event (samples i0..i1): impulse J = Σ T·f(k) (N·s; angular Σ T·τ(k)), J along the mean
force direction, contact normal n = −J/‖J‖ (pointing from the satellite into the
contact), the satellite COM velocity v1 before (stamp of i0 − 1: v1(k) has integrated the
wrench of k) and after (``after_s`` past the last force sample plus the measurement
delay), its component along n and magnitude, and kinetic energy before/after
(``energy.kinetic_energy``) with their ratio (e² analogue of restitution).
Pure (no ROS imports).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from oossim_ros.wire import topics as graph_topics
from oossim_ros.analysis.common import (WRENCH_FIELDS, MissingTopic, bag_name, control_period,
                                        present, seconds, series)
from oossim_ros.analysis.energy import kinetic_energy, satellite_motion

GROUND_TRUTH_ON_N = 1.0      # ground truth has no noise: a low threshold suffices
GROUND_TRUTH_OFF_N = 0.5
NOISE_SIGMAS_ON = 6.0        # FT fallback: thresholds in units of the force noise std
NOISE_SIGMAS_OFF = 4.0
MIN_GAP_S = 0.01
AFTER_S = 0.002              # velocity "after" this past the event (servo settling)


@dataclass(frozen=True)
class Thresholds:
    on_N: float
    off_N: float
    min_gap_s: float = MIN_GAP_S


def detect_events(t: np.ndarray, force_norm: np.ndarray, th: Thresholds
                  ) -> list[tuple[int, int]]:
    """(first, last) sample index of every event: ‖f‖ > on starts, ‖f‖ < off ends;
    events separated by less than ``min_gap_s`` are merged."""
    events: list[list[int]] = []
    inside = False
    for k, f in enumerate(np.asarray(force_norm, float)):
        if not inside and f > th.on_N:
            inside = True
            events.append([k, k])
        elif inside:
            if f < th.off_N:
                inside = False
            else:
                events[-1][1] = k
    merged: list[list[int]] = []
    for ev in events:
        if merged and t[ev[0]] - t[merged[-1][1]] < th.min_gap_s:
            merged[-1][1] = ev[1]
        else:
            merged.append(ev)
    return [(a, b) for a, b in merged]


def _unit(v: np.ndarray) -> np.ndarray:
    n = float(np.linalg.norm(v))
    return v / n if n > 0 else np.zeros_like(v)


def _sample_at(stamps: np.ndarray, target_ns: int, mode: str) -> int | None:
    """Index of the last stamp ≤ target ('before') or the first ≥ target ('after')."""
    if mode == 'before':
        i = int(np.searchsorted(stamps, target_ns, side='right')) - 1
        return i if i >= 0 else None
    i = int(np.searchsorted(stamps, target_ns, side='left'))
    return i if i < len(stamps) else None


def event_figures(t_ns: np.ndarray, wrench: np.ndarray, i0: int, i1: int, period: float,
                  v_stamps: np.ndarray, twist: np.ndarray, energy: np.ndarray,
                  after_ns: int, next_start_ns: int | None) -> dict[str, Any]:
    """Figures of one event (see the module docstring); velocities from ``twist``
    (n, 6) at ``v_stamps`` with kinetic energies ``energy``."""
    f = wrench[i0:i1 + 1, :3]
    norm = np.linalg.norm(f, axis=1)
    impulse = period * f.sum(axis=0)
    ang = period * wrench[i0:i1 + 1, 3:6].sum(axis=0)
    mean_dir = _unit(f.mean(axis=0))
    normal = -_unit(impulse)
    out: dict[str, Any] = {
        'start_s': float(t_ns[i0] / 1e9), 'end_s': float(t_ns[i1] / 1e9),
        'duration_s': float((t_ns[i1] - t_ns[i0]) / 1e9 + period),
        'samples': int(i1 - i0 + 1),
        'peak_force_N': float(norm.max()),
        'peak_force_time_s': float(t_ns[i0 + int(np.argmax(norm))] / 1e9),
        'impulse_N_s': [float(x) for x in impulse],
        'impulse_norm_N_s': float(np.linalg.norm(impulse)),
        'impulse_along_mean_force_N_s': float(impulse @ mean_dir),
        'angular_impulse_N_m_s': [float(x) for x in ang],
        'normal': [float(x) for x in normal]}
    before = _sample_at(v_stamps, int(t_ns[i0]) - 1, 'before')
    target = int(t_ns[i1]) + after_ns
    after = _sample_at(v_stamps, target, 'after')
    if after is not None and next_start_ns is not None and v_stamps[after] >= next_start_ns:
        after = _sample_at(v_stamps, next_start_ns - 1, 'before')
    if after is None and len(v_stamps):
        after = len(v_stamps) - 1
        out['after_clipped'] = True
    for name, i in (('before', before), ('after', after)):
        if i is None:
            continue
        v = twist[i, :3]
        out[f'{name}_time_s'] = float(v_stamps[i] / 1e9)
        out[f'velocity_{name}_m_s'] = [float(x) for x in v]
        out[f'normal_velocity_{name}_m_s'] = float(v @ normal)
        out[f'speed_{name}_m_s'] = float(np.linalg.norm(v))
        out[f'kinetic_energy_{name}_J'] = float(energy[i])
    ke0, ke1 = out.get('kinetic_energy_before_J'), out.get('kinetic_energy_after_J')
    out['energy_ratio'] = (float(ke1 / ke0) if ke0 is not None and ke1 is not None
                           and ke0 > 1e-12 else None)
    vn0, vn1 = out.get('normal_velocity_before_m_s'), out.get('normal_velocity_after_m_s')
    out['restitution'] = (float(-vn1 / vn0) if vn0 is not None and vn1 is not None
                          and abs(vn0) > 1e-9 else None)
    return out


def analyze_contacts(bag: Any, params: dict[str, dict[str, Any]]
                     ) -> tuple[dict[str, Any], dict[str, tuple], list[str]]:
    """(figures, series for plots, notes) of the contact section."""
    notes: list[str] = []
    period = control_period(params)
    truth, measured = graph_topics.PLANT_RECORD, graph_topics.FT_WRENCH
    if present(bag, truth):
        source = truth
        th = Thresholds(GROUND_TRUTH_ON_N, GROUND_TRUTH_OFF_N)
    elif present(bag, measured):
        source = measured
        sigma = float(params['ft_sensor']['noise_force_std'])
        th = Thresholds(max(GROUND_TRUTH_ON_N, NOISE_SIGMAS_ON * sigma),
                        max(GROUND_TRUTH_OFF_N, NOISE_SIGMAS_OFF * sigma))
        notes.append(f'contacts: {bag_name(truth)} missing; events from {bag_name(measured)} '
                     f'(on {th.on_N:.3g} N, off {th.off_N:.3g} N)')
    else:
        raise MissingTopic([truth, measured])
    s, w = series(bag, source, *WRENCH_FIELDS)
    t = seconds(s)
    events = detect_events(t, np.linalg.norm(w[:, :3], axis=1), th)
    out: dict[str, Any] = {'source': bag_name(source), 'on_threshold_N': th.on_N,
                           'off_threshold_N': th.off_N, 'min_gap_s': th.min_gap_s,
                           'count': len(events), 'events': []}
    ser = {'force.source': (t, w[:, :3])}
    have_v = present(bag, graph_topics.SAT_TWIST)
    if not have_v:
        notes.append(f'contacts: {bag_name(graph_topics.SAT_TWIST)} missing; speeds and '
                     'energies skipped')
    else:
        sat = params['satellite_dynamics']
        vs, tw, quat = satellite_motion(bag)   # no /satellite/pose: world axes as body axes
        tr, rot = kinetic_energy(tw, quat, float(sat['mass']), np.reshape(sat['inertia'], (3, 3)))
        energy = tr + rot
    dc = params['delay_channel']
    meas_ms = float(dc['measurement_delay_ms']) + float(dc['measurement_variation_ms']) + \
        float(dc['measurement_jitter_ms']) if dc.get('measurement_path') else 0.0
    after_ns = int(round((AFTER_S + meas_ms / 1e3) * 1e9))
    for j, (i0, i1) in enumerate(events):
        nxt = int(s[events[j + 1][0]]) if j + 1 < len(events) else None
        if have_v:
            ev = event_figures(s, w, i0, i1, period, vs, tw, energy, after_ns, nxt)
        else:
            ev = event_figures(s, w, i0, i1, period, np.zeros(0, np.int64), np.zeros((0, 6)),
                               np.zeros(0), after_ns, nxt)
        # cut by the start or the end of the recording: before/after figures are not the
        # contact's own
        ev['complete'] = bool(i0 > 0 and i1 < len(s) - 1)
        if not ev['complete']:
            ev['energy_ratio'] = ev['restitution'] = None
            notes.append(f'contacts: event {j + 1} is cut by the recording '
                         f'({ev["start_s"]:.3f}-{ev["end_s"]:.3f} s): no energy ratio')
        out['events'].append(ev)
    if events:
        out['peak_force_N'] = max(e['peak_force_N'] for e in out['events'])
        ratios = [e['energy_ratio'] for e in out['events'] if e.get('energy_ratio') is not None]
        out['first_energy_ratio'] = ratios[0] if ratios else None
    return out, ser, notes
