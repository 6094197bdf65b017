"""Assemble a bag's analysis (``analyze_bag``) and render it: table, JSON, comparison.

The result is a dict of sections (``run``, ``energy``, ``contacts``, ``fidelity``,
``timing``, optionally ``sdr``) plus ``notes`` and ``skipped`` ({part: why}); every
figure carries its unit in its key (``_J``, ``_s``, ``_ms``, ``_m_s``, ``_N``, ``_N_s``,
``_rad``, ``_hz``; ratios are unitless). Keys starting with ``_`` hold data for the plots
(time series, the SDR object) and are left out of ``to_json``. Pure (no ROS imports).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from oossim_ros import loop
from oossim_ros.wire import topics as graph_topics
from oossim_ros.analysis.contacts import analyze_contacts
from oossim_ros.analysis.common import (BETA_FIELDS, MissingTopic, bag_name, node_parameters,
                                        present, resolve, seconds, series as topic_series)
from oossim_ros.analysis.energy import analyze_energy
from oossim_ros.analysis.fidelity import analyze_fidelity
from oossim_ros.analysis.timing import analyze_timing

if TYPE_CHECKING:
    from oossim_ros.wire.bag_reader import BagData

Result = dict[str, Any]


def expected_topics(params: dict[str, dict[str, Any]]) -> list[str]:
    """Absolute names of the topics a full recording of this run holds."""
    names = []
    for t in loop.ALL:
        if t is graph_topics.DELAY_WRENCH and not params['delay_channel']['measurement_path']:
            continue
        names.append(bag_name(t))
    return names


def _run_section(bag: Any, params: dict[str, dict[str, Any]]) -> dict[str, Any]:
    meta = (getattr(bag, 'metadata', {}) or {}).get('oossim', {}) or {}
    plant, dc = params['robot_plant'], params['delay_channel']
    run: dict[str, Any] = {
        'scenario': meta.get('scenario', ''), 'seed': meta.get('seed', ''),
        'package_version': meta.get('package_version', ''),
        'truncated': bool(getattr(bag, 'truncated', False)),
        'control_period_s': float(plant['control_period']),
        'duration_parameter_s': float(plant['duration']), 'timing': plant['timing'],
        'delay_ms': float(dc['delay_ms']), 'measurement_path': bool(dc['measurement_path']),
        'measurement_delay_ms': float(dc['measurement_delay_ms']),
        'pc_mode': params['tdpa']['pc_mode'], 'observer': params['tdpa'].get('observer', ''),
        'plant': plant.get('plant', ''), 'plant_backend': plant.get('plant_backend', ''),
        'integrator': params['satellite_dynamics']['integrator'],
        'push_profile': plant.get('push_profile', 'constant')}
    clock = resolve(bag, graph_topics.CLOCK)
    if present(bag, clock):
        st = np.asarray(bag.stamp(clock), np.int64)
        run['steps'] = int(len(np.unique(st))) - 1
        run['recorded_duration_s'] = float((st.max() - st.min()) / 1e9)
    return run


def _sdr(bag: Any, result: Result) -> None:
    """The SDR experiment of a half-sine run (module written separately: optional)."""
    try:
        from oossim_ros.analysis import sdr as sdr_module
    except ImportError as exc:
        result['notes'].append(f'SDR skipped: oossim_ros.analysis.sdr unavailable ({exc})')
        return
    obj = sdr_module.analyze_sdr(bag)
    if obj is None:
        result['notes'].append('SDR skipped: no half-sine pulse in the run')
        return
    result['sdr'] = obj.to_json()
    result['_sdr'] = obj


def analyze_bag(bag: BagData) -> Result:
    """Every figure of one bag (a ``bag_reader.BagData``); missing topics skip only the
    parts that need them (listed in ``skipped`` and ``notes``)."""
    params, pnotes = node_parameters(bag)
    notes: list[str] = [str(n) for n in (getattr(bag, 'notes', []) or [])]
    if getattr(bag, 'truncated', False) and not any('truncat' in n for n in notes):
        notes.append('bag is truncated: figures cover the recorded part only')
    notes += pnotes
    missing = [t for t in expected_topics(params) if not present(bag, t)]
    if missing:
        notes.append('missing topics: ' + ', '.join(missing))
    path = Path(str(getattr(bag, 'path', '')))
    result: Result = {'bag': str(path), 'name': path.stem if path.suffix == '.mcap' else path.name,
                      'run': _run_section(bag, params), 'notes': notes, 'skipped': {},
                      'missing_topics': missing}
    series: dict[str, tuple] = {}
    e, ser, skipped, n = analyze_energy(bag, params)
    result['energy'], result['skipped'] = e, dict(skipped)
    series.update(ser)
    notes += n
    try:
        c, ser, n = analyze_contacts(bag, params)
        result['contacts'] = c
        series.update(ser)
        notes += n
    except MissingTopic as exc:
        result['skipped']['contacts'] = str(exc)
    f, ser, skipped = analyze_fidelity(bag, params)
    result['fidelity'] = f
    result['skipped'].update(skipped)
    series.update(ser)
    tm, n = analyze_timing(bag, params)
    result['timing'] = tm
    notes += n
    if present(bag, graph_topics.FT_WRENCH):
        s, w = topic_series(bag, graph_topics.FT_WRENCH, 'fx', 'fy', 'fz')
        series['force.measured'] = (seconds(s), w)
    if present(bag, graph_topics.PLANT_RECORD):     # the plant's ground-truth wrench
        s, w = topic_series(bag, graph_topics.PLANT_RECORD, 'fx', 'fy', 'fz')
        series['force.ground_truth'] = (seconds(s), w)
    if present(bag, graph_topics.TDPA_RECORD):
        s, b = topic_series(bag, graph_topics.TDPA_RECORD, *BETA_FIELDS)
        series['beta'] = (seconds(s), b)
    for part, why in result['skipped'].items():
        notes.append(f'skipped {part}: {why}')
    if result['run']['push_profile'] == 'half_sine':
        _sdr(bag, result)
    result['_series'] = series
    result['_params'] = params
    return result


# --- JSON -----------------------------------------------------------------------------

def _plain(x: Any) -> Any:
    if isinstance(x, dict):
        return {str(k): _plain(v) for k, v in x.items() if not str(k).startswith('_')}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, np.ndarray):
        return [_plain(v) for v in x.tolist()]
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        v = float(x)
        return v if math.isfinite(v) else None
    if x is None or isinstance(x, str):
        return x
    return str(x)


def to_json(result: Result) -> dict[str, Any]:
    """Every figure as JSON-serialisable values (non-finite floats become null); a
    capture's as its summary."""
    if 'capture' in result:
        from oossim_ros.analysis.capture_report import summary
        result = dict(result, capture=summary(result['capture']))
    return _plain(result)


# --- table ----------------------------------------------------------------------------

def _fmt(v: Any) -> str:
    if v is None:
        return '-'
    if isinstance(v, (bool, np.bool_)):
        return 'yes' if v else 'no'
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        v = float(v)
        if not math.isfinite(v):
            return 'nan'
        return '0' if v == 0 else f'{v:.6g}'
    if isinstance(v, (list, tuple)):
        return '[' + ', '.join(_fmt(x) for x in v) + ']'
    return str(v)


def _flatten(d: dict[str, Any], prefix: str = '') -> list[tuple[str, Any]]:
    rows: list[tuple[str, Any]] = []
    for k, v in d.items():
        if str(k).startswith('_'):
            continue
        key = f'{prefix}{k}'
        if isinstance(v, dict):
            rows += _flatten(v, key + '.')
        else:
            rows.append((key, v))
    return rows


def _grid(header: list[str], rows: list[list[str]], indent: str = '  ') -> list[str]:
    widths = [max(len(h), *(len(r[i]) for r in rows)) if rows else len(h)
              for i, h in enumerate(header)]
    line = lambda cells: indent + '  '.join(c.rjust(w) if i else c.ljust(w)  # noqa: E731
                                            for i, (c, w) in enumerate(zip(cells, widths)))
    return [line(header), indent + '  '.join('-' * w for w in widths)] + [line(r) for r in rows]


def _key_values(rows: list[tuple[str, Any]], indent: str = '  ') -> list[str]:
    if not rows:
        return [indent + '(none)']
    w = max(len(k) for k, _ in rows)
    return [f'{indent}{k.ljust(w)}  {_fmt(v)}' for k, v in rows]


EVENT_COLUMNS = (('start s', 'start_s'), ('end s', 'end_s'), ('dur s', 'duration_s'),
                 ('peak N', 'peak_force_N'), ('|J| N·s', 'impulse_norm_N_s'),
                 ('vn before m/s', 'normal_velocity_before_m_s'),
                 ('vn after m/s', 'normal_velocity_after_m_s'),
                 ('KE before J', 'kinetic_energy_before_J'),
                 ('KE after J', 'kinetic_energy_after_J'), ('KE ratio', 'energy_ratio'))


def format_table(result: Result) -> str:
    """The result as readable, aligned text with one block per section."""
    out = [f"bag: {result.get('bag', '')}"]
    out.append('== run ==')
    out += _key_values(_flatten(result.get('run', {})))
    if 'energy' in result:
        out.append('== energy (J; times in s) ==')
        out += _key_values(_flatten(result['energy']))
    if 'contacts' in result:
        c = result['contacts']
        out.append(f"== contacts ({c['count']} from {c['source']}, "
                   f"on {_fmt(c['on_threshold_N'])} N, off {_fmt(c['off_threshold_N'])} N, "
                   f"min gap {_fmt(c['min_gap_s'])} s) ==")
        rows = [[str(i + 1)] + [_fmt(ev.get(k)) for _, k in EVENT_COLUMNS]
                for i, ev in enumerate(c['events'])]
        out += _grid(['#'] + [h for h, _ in EVENT_COLUMNS], rows)
        for i, ev in enumerate(c['events']):
            out.append(f"  #{i + 1} impulse {_fmt(ev['impulse_N_s'])} N·s, along mean force "
                       f"{_fmt(ev['impulse_along_mean_force_N_s'])} N·s, speed "
                       f"{_fmt(ev.get('speed_before_m_s'))} -> {_fmt(ev.get('speed_after_m_s'))}"
                       f" m/s, restitution {_fmt(ev.get('restitution'))}")
    if 'fidelity' in result:
        out.append('== fidelity (m/s, rad/s, ms, m, rad) ==')
        out += _key_values(_flatten(result['fidelity']))
    if 'timing' in result:
        tm = dict(result['timing'])
        rates = tm.pop('rates', {})
        out.append(f"== timing ({tm.get('mode')}) ==")
        out += _key_values(_flatten(tm))
        if rates:
            rows = [[t, _fmt(r.get('messages')), _fmt(r.get('mean_hz')),
                     _fmt(r.get('period_p1_ms')), _fmt(r.get('period_p99_ms'))]
                    for t, r in rates.items()]
            out += _grid(['topic', 'messages', 'mean Hz', 'p1 ms', 'p99 ms'], rows)
    if '_sdr' in result:
        out.append('== SDR ==')
        out += ['  ' + line for line in str(result['_sdr'].table()).splitlines()]
    elif 'sdr' in result:
        out.append('== SDR ==')
        out += _key_values(_flatten(result['sdr']))
    return '\n'.join(out)


# --- comparison -----------------------------------------------------------------------

def _get(d: dict[str, Any], path: str) -> Any:
    for part in path.split('.'):
        if not isinstance(d, dict) or part not in d:
            return None
        d = d[part]
    return d


COMPARE_COLUMNS = (
    ('delay ms', 'run.delay_ms'), ('pc', 'run.pc_mode'), ('integrator', 'run.integrator'),
    ('timing', 'run.timing'), ('contacts', 'contacts.count'),
    ('KE ratio', 'contacts.first_energy_ratio'), ('peak N', 'contacts.peak_force_N'),
    ('min W+E_d J', 'energy.tdpa.passivity_proof_J'), ('min W_c J', 'energy.channel.min_W_c_J'),
    ('min E_obs J', 'energy.integrator.min_E_obs_J'), ('H end J', 'energy.kinetic.H_end_J'),
    ('rms |v2-v1| m/s', 'fidelity.command.v2_minus_v1_rms_m_s'),
    ('rms |vC-v1| m/s', 'fidelity.achieved.measured_minus_v1_rms_m_s'),
    ('lag ms', 'fidelity.achieved.lag_vs_v1_ms'),
    ('drift m', 'fidelity.drift.satellite.position_error_max_m'))


def compare_table(results: list[tuple[str, Result]]) -> str:
    """One row per bag, the key figures as columns."""
    rows = [[name] + [_fmt(_get(r, key)) for _, key in COMPARE_COLUMNS] for name, r in results]
    return '\n'.join(_grid(['bag'] + [h for h, _ in COMPARE_COLUMNS], rows, indent=''))
