"""Timing of a recorded run, from log times (recorder receive time, wall clock) and the
nodes' ``/diagnostics`` counters.

* per topic: mean rate (Hz) = (n − 1)/(last − first log time), p1/p99 of the period (ms);
* loop latency per step: log_time(``/tdpa/twist`` k) − log_time(``/ft_sensor/raw`` k),
  joined by stamp (ms; p50/p99/max) — raw measurement to command, as the recorder saw it;
* realtime (robot_plant.timing == 'realtime'): deadline misses = the plant's
  ``held_commands`` plus the ``/clock`` periods longer than 1.5·T;
* lockstep: retries/misses/steps from the plant's counters and steps per wall second
  from the status ``robot_plant/timing``;
* loop delay per step (``loop_delay``): the delay channel's output age at the step of the
  command the plant applied (``delay/record`` command_delay) plus that command's own
  transport lag beyond one step (``robot/record`` command_age − T), against the
  requested delay: its distribution and the share within ±1 ms (lockstep: exact).
Diagnostic values are strings; the last DiagnosticArray whose status[0].name is
'robot_plant' holds the final counters. Pure (no ROS imports).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from oossim_ros.wire import topics as graph_topics
from oossim_ros.analysis.common import (bag_name, control_period, join_arrays, present, resolve,
                                        series)

LATE_FACTOR = 1.5
SKIP_RATE_TOPICS = tuple(bag_name(t) for t in (graph_topics.DIAGNOSTICS,
                                                graph_topics.PARAMETERS))


def _number(text: str) -> int | float | str:
    for conv in (int, float):
        try:
            return conv(text)
        except (TypeError, ValueError):
            pass
    return text


def rate_figures(log_ns: np.ndarray) -> dict[str, float]:
    """Mean rate and period percentiles of one topic's log times."""
    t = np.sort(np.asarray(log_ns, np.int64))
    if len(t) < 2 or t[-1] == t[0]:
        return {'messages': int(len(t))}
    d = np.diff(t) / 1e6
    return {'messages': int(len(t)), 'mean_hz': float((len(t) - 1) / ((t[-1] - t[0]) / 1e9)),
            'period_p1_ms': float(np.percentile(d, 1)),
            'period_p99_ms': float(np.percentile(d, 99)), 'period_max_ms': float(d.max())}


def latency_figures(stamps_a: np.ndarray, log_a: np.ndarray, stamps_b: np.ndarray,
                    log_b: np.ndarray) -> dict[str, float]:
    """log_b − log_a (ms) of the messages with equal stamps (first of each stamp)."""
    _, (la, lb) = join_arrays([stamps_a, stamps_b], [log_a, log_b])
    if len(la) == 0:
        return {'samples': 0}
    d = (np.asarray(lb, np.int64) - np.asarray(la, np.int64)) / 1e6
    return {'samples': int(len(d)), 'p50_ms': float(np.percentile(d, 50)),
            'p99_ms': float(np.percentile(d, 99)), 'max_ms': float(d.max()),
            'mean_ms': float(d.mean())}


def late_periods(log_ns: np.ndarray, period_s: float, factor: float = LATE_FACTOR) -> int:
    """Number of intervals between consecutive log times longer than factor·T."""
    t = np.sort(np.asarray(log_ns, np.int64))
    return int(np.count_nonzero(np.diff(t) > factor * period_s * 1e9))


def loop_delay_figures(plant_stamps: np.ndarray, age_s: np.ndarray, delay_stamps: np.ndarray,
                       requested_s: np.ndarray, output_age_s: np.ndarray,
                       period_s: float) -> dict[str, float]:
    """Achieved loop delay of every plant step whose command's step the delay record has:
    output age at the command's step + (command age − T); vs the requested delay there."""
    age_ns = np.round(np.asarray(age_s) * 1e9).astype(np.int64)
    cmd = np.asarray(plant_stamps, np.int64) - age_ns
    d_stamps = np.asarray(delay_stamps, np.int64)
    order = np.argsort(d_stamps)
    pos = np.searchsorted(d_stamps[order], cmd)
    pos = np.clip(pos, 0, max(len(d_stamps) - 1, 0))
    ok = (len(d_stamps) > 0) & (d_stamps[order][pos] == cmd) if len(d_stamps) else \
        np.zeros(len(cmd), bool)
    if not np.any(ok):
        return {'samples': 0}
    idx = order[pos[ok]]
    achieved = np.asarray(output_age_s)[idx] + np.asarray(age_s)[ok] - period_s
    requested = np.asarray(requested_s)[idx]
    err = achieved - requested
    return {'samples': int(ok.sum()), 'requested_p50_ms': float(np.median(requested) * 1e3),
            'achieved_p1_ms': float(np.percentile(achieved, 1) * 1e3),
            'achieved_p50_ms': float(np.median(achieved) * 1e3),
            'achieved_p99_ms': float(np.percentile(achieved, 99) * 1e3),
            'within_1ms_share': float(np.mean(np.abs(err) <= 1e-3 + 1e-9)),
            'exact_share': float(np.mean(np.abs(err) <= 1e-9)),
            'command_age_p50_ms': float(np.median(age_s) * 1e3),
            'command_age_p99_ms': float(np.percentile(age_s, 99) * 1e3)}


def plant_diagnostics(messages: list[Any]) -> dict[str, dict[str, Any]]:
    """{'robot_plant': counters, 'robot_plant/timing': figures} from the last
    DiagnosticArray whose first status is the plant's (values converted to numbers)."""
    out: dict[str, dict[str, Any]] = {}
    for msg in reversed(messages):
        status = list(getattr(msg, 'status', []) or [])
        if status and status[0].name == 'robot_plant':
            for st in status:
                out[st.name] = {kv.key: _number(kv.value) for kv in st.values}
            break
    return out


def analyze_timing(bag: Any, params: dict[str, dict[str, Any]]) -> tuple[dict[str, Any], list[str]]:
    """(figures, notes) of the timing section."""
    notes: list[str] = []
    period = control_period(params)
    mode = str(params['robot_plant']['timing'])
    out: dict[str, Any] = {'mode': mode, 'control_period_s': period,
                           'nominal_rate_hz': 1.0 / period}
    rates = {}
    for topic in sorted(getattr(bag, 'topics', {})):
        if topic.endswith(SKIP_RATE_TOPICS) or not present(bag, topic):
            continue
        rates[topic] = rate_figures(bag.log_time(topic))
    out['rates'] = rates
    raw, cmd = graph_topics.FT_RAW, graph_topics.TDPA_TWIST
    if present(bag, raw) and present(bag, cmd):
        a, b = resolve(bag, raw), resolve(bag, cmd)
        out['latency'] = latency_figures(bag.stamp(a), bag.log_time(a),
                                         bag.stamp(b), bag.log_time(b))
    else:
        notes.append(f'timing: loop latency skipped (needs {bag_name(raw)} and '
                     f'{bag_name(cmd)})')
    if present(bag, graph_topics.PLANT_RECORD) and present(bag, graph_topics.DELAY_RECORD):
        sp, age = series(bag, graph_topics.PLANT_RECORD, 'command_age')
        sd, dv = series(bag, graph_topics.DELAY_RECORD, 'requested_delay', 'command_delay')
        out['loop_delay'] = loop_delay_figures(sp, age[:, 0], sd, dv[:, 0], dv[:, 1], period)
    clock = resolve(bag, graph_topics.CLOCK)
    if present(bag, clock):
        out['steps_recorded'] = int(bag.count(clock))
    diag: dict[str, dict[str, Any]] = {}
    if present(bag, graph_topics.DIAGNOSTICS):
        diag = plant_diagnostics(bag.messages(resolve(bag, graph_topics.DIAGNOSTICS)))
    if not diag:
        notes.append('timing: no robot_plant diagnostics in the bag; counters skipped')
    plant = next((v for k, v in diag.items() if not k.endswith('/timing')), {})
    wall = next((v for k, v in diag.items() if k.endswith('/timing')), {})
    out['diagnostics'] = {'plant': plant, 'timing': wall}
    if mode == 'realtime':
        dl: dict[str, Any] = {'held_commands': plant.get('held_commands')}
        if present(bag, clock):
            dl['late_periods'] = late_periods(bag.log_time(clock), period)
            dl['late_threshold_ms'] = LATE_FACTOR * period * 1e3
        dl['total'] = sum(v for k, v in dl.items()
                          if k in ('held_commands', 'late_periods') and isinstance(v, int))
        out['deadline_misses'] = dl
        if clock in rates and 'mean_hz' in rates[clock]:
            out['step_rate_hz'] = rates[clock]['mean_hz']
    elif diag:
        out['lockstep'] = {'steps': plant.get('steps'),
                           'retries': plant.get('lockstep_retries'),
                           'misses': plant.get('lockstep_misses'),
                           'steps_per_wall_second': wall.get('steps_per_wall_second'),
                           'wall_time_ms': wall.get('wall_time_ms')}
    return out, notes
