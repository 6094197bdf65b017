"""The capture section of ``oossim-analyze``: a capture bag's figures (``capture_run``),
their table, JSON and plots."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from oossim_ros.analysis import capture_run
from oossim_ros.analysis.common import columns, present, resolve
from oossim_ros.wire import topics as graph_topics
from oossim_ros.analysis.plots import _figure, _save


def is_capture(bag: Any) -> bool:
    return all(present(bag, t) for t in capture_run.TOPICS)


def capture_figures(bag: Any, params: dict, reference: bool = True) -> dict:
    data = {}
    for topic in capture_run.TOPICS:
        name = resolve(bag, topic)
        cols = columns(topic, *graph_topics.LAYOUTS[topic.type])   # the bag's order
        data[topic.name] = (bag.stamp(name), bag.values(name)[:, cols])
    return capture_run.analyze(params, data, reference=reference)


def _deg(x: float) -> float:
    return math.degrees(x) if x is not None and not math.isnan(x) else math.nan


def summary(fig: dict) -> dict:
    """The figures of the report / JSON (plain numbers)."""
    ev, post = fig['capture'], fig.get('post_capture') or {}
    out = {'captured': ev['captured'], 'capture_time_s': ev['time'],
           'relative_rate_at_capture_deg_s': _deg(ev.get('body_relative_rate', math.nan)),
           'peak_force_N': ev.get('peak_force', math.nan),
           'relative_rate_5s_deg_s': _deg(post.get('at_end', math.nan)),
           'settle_time_s': post.get('settle_time', math.nan),
           'mujoco_momentum_check': fig['mujoco_check']}
    d = fig['drift_10s']
    out.update({f'momentum_{k}': v for k, v in d.items() if isinstance(v, float)})
    if 'reference_capture' in fig:
        out['orbit_capture_time_s'] = fig['reference_capture']['time']
        out.update({f'orbit_momentum_{k}': v for k, v in fig['reference_drift_10s'].items()
                    if isinstance(v, float)})
    for body, e in (fig.get('pose_error_10s') or {}).items():
        out[f'{body}_position_error_mm'] = e['position_mm']
        out[f'{body}_attitude_error_deg'] = e['attitude_deg']
    return out


def format_capture(fig: dict) -> str:
    s = summary(fig)
    lines = ['capture (the servicer side)']
    lines += [f'  {k:<36} {v:.6g}' if isinstance(v, float) else f'  {k:<36} {v}'
              for k, v in s.items()]
    return '\n'.join(lines)


def plot_capture(fig: dict, out_dir: str | Path) -> list[Path]:
    out = Path(out_dir)
    paths = []
    mom = fig['momentum']
    t = np.asarray(fig['pose_error']['t']) if 'pose_error' in fig else None
    series_t = fig['_t']
    f, ax = _figure('momentum of bus + arm + client (facility)', 'relative change')
    for key, label in (('p', '|p - p0| / |p0|'), ('L', '|L - L0| / |L0|')):
        x = mom[key]
        ax.plot(series_t, np.linalg.norm(x - x[0], axis=1) / max(np.linalg.norm(x[0]), 1e-12),
                label=label)
    tc = fig['capture']['time']
    if not math.isnan(tc):
        ax.axvline(tc, color='k', lw=0.8, ls='--', label='capture')
    paths.append(_save(f, ax, out / 'capture_momentum.png'))
    post = fig.get('post_capture')
    if post:
        f, ax = _figure('relative angular rate after the capture', 'deg/s')
        ax.semilogy(post['t'], np.degrees(post['relative_rate']) + 1e-9, label='|ω_c - ω_b|')
        ax.axhline(0.1, color='r', lw=0.8, ls='--', label='0.1 deg/s')
        ax.set_xlabel('time after capture (s)')
        paths.append(_save(f, ax, out / 'capture_relative_rate.png'))
    if t is not None:
        for unit, key in (('mm', 'position_mm'), ('deg', 'attitude_deg')):
            f, ax = _figure(f'facility vs orbit: pose error of the bases ({unit})', unit)
            for body in ('bus', 'client'):
                ax.plot(t, fig['pose_error'][body][key], label=body)
            if not math.isnan(tc):
                ax.axvline(tc, color='k', lw=0.8, ls='--', label='capture')
            paths.append(_save(f, ax, out / f'capture_pose_error_{unit}.png'))
    return paths
