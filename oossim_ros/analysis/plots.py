"""PNG plots of analysed bags (matplotlib Agg canvas, headless; no pyplot state).

Facility style: time in s on x, labelled axes with units, legend, grid. Input is the
result of ``report.analyze_bag`` (its ``_series``: {name: (t s, values)}).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from oossim_ros.wire import topics as graph_topics

AXES = graph_topics.LAYOUTS[graph_topics.SAT_TWIST.type]   # vx vy vz wx wy wz
FORCE_AXES = ('f_x', 'f_y', 'f_z')
BETA_LABELS = ('β fx', 'β fy', 'β fz', 'β τx', 'β τy', 'β τz')


def _figure(title: str, ylabel: str) -> tuple[Figure, Any]:
    fig = Figure(figsize=(8.0, 4.5), dpi=100)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    ax.set_title(title)
    ax.set_xlabel('time (s)')
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.4)
    return fig, ax


def _save(fig: Figure, ax: Any, path: Path) -> Path:
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc='best', fontsize='small')
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    return path


def main_axis(result: dict[str, Any]) -> int:
    """Index (0-5) of the dominant velocity axis of a result."""
    name = (result.get('fidelity', {}).get('achieved', {}) or {}).get('dominant_axis')
    if name in AXES:
        return AXES.index(name)
    ser = result.get('_series', {})
    if 'velocity.v1' in ser:
        ptp = np.ptp(ser['velocity.v1'][1], axis=0)
        return int(np.argmax(ptp[:3])) if ptp[:3].max() > 1e-9 else 3 + int(np.argmax(ptp[3:]))
    return 0


def force_axis(result: dict[str, Any]) -> int:
    """The force axis with the largest peak-to-peak (ground truth first)."""
    ser = result.get('_series', {})
    for key in ('force.ground_truth', 'force.measured'):
        if key in ser and len(ser[key][1]):
            return int(np.argmax(np.ptp(ser[key][1], axis=0)))
    return 0


def _unit(axis: int) -> str:
    return 'm/s' if axis < 3 else 'rad/s'


def plot_bag(result: dict[str, Any], out_dir: str | Path, prefix: str = '') -> list[Path]:
    """energy, velocity, force and β plots of one bag (those its topics allow)."""
    out, ser, paths = Path(out_dir), result.get('_series', {}), []
    name = result.get('name', '')

    energy = [('energy.H', 'H (kinetic)'), ('energy.W', 'W (observed)'),
              ('energy.E_d', 'E_d (dissipated)'), ('energy.W_plus_E_d', 'W + E_d'),
              ('energy.E_obs', 'E_obs (integrator)')]
    if any(k in ser for k, _ in energy):
        fig, ax = _figure(f'energy — {name}', 'energy (J)')
        for key, label in energy:
            if key in ser:
                ax.plot(*ser[key], label=label, lw=1.2, ls='--' if key == 'energy.E_obs' else '-')
        paths.append(_save(fig, ax, out / f'{prefix}energy.png'))

    axis = main_axis(result)
    vel = [('velocity.v1', 'v1 (satellite)'), ('velocity.v2', 'v2 (command)'),
           ('velocity.measured', 'measured (mock-up COM)')]
    if any(k in ser for k, _ in vel):
        fig, ax = _figure(f'velocity {AXES[axis]} — {name}', f'{AXES[axis]} ({_unit(axis)})')
        for key, label in vel:
            if key in ser:
                t, v = ser[key]
                ax.plot(t, v[:, axis], label=label, lw=1.2)
        paths.append(_save(fig, ax, out / f'{prefix}velocity.png'))

    fa = force_axis(result)
    forces = [('force.measured', f'measured ({graph_topics.FT_WRENCH.name})'),
              ('force.ground_truth', f'ground truth ({graph_topics.PLANT_RECORD.name})')]
    if any(k in ser for k, _ in forces):
        fig, ax = _figure(f'force {FORCE_AXES[fa]} — {name}', f'{FORCE_AXES[fa]} (N)')
        for key, label in forces:
            if key in ser:
                t, f = ser[key]
                ax.plot(t, f[:, fa], label=label, lw=1.0 if key == 'force.measured' else 1.6)
        paths.append(_save(fig, ax, out / f'{prefix}force.png'))

    if 'beta' in ser:
        fig, ax = _figure(f'TDPA damping β — {name}', 'β (m/(N·s), rad/(N·m·s))')
        t, b = ser['beta']
        for i, label in enumerate(BETA_LABELS):
            ax.plot(t, b[:, i], label=label, lw=1.0)
        paths.append(_save(fig, ax, out / f'{prefix}beta.png'))

    sdr = result.get('_sdr')
    if sdr is not None:
        try:
            paths += [Path(p) for p in sdr.plot(out / f'{prefix}sdr')]
        except Exception as exc:     # the SDR module is optional and separate
            result.setdefault('notes', []).append(f'SDR plots failed: {exc}')
    return paths


def plot_compare(results: list[tuple[str, dict[str, Any]]], out_dir: str | Path) -> list[Path]:
    """One figure per quantity with every bag overlaid."""
    out, paths = Path(out_dir), []
    specs = [('compare_energy.png', 'kinetic energy H', 'H (J)', 'energy.H', None),
             ('compare_passivity.png', 'passivity proof W + E_d', 'W + E_d (J)',
              'energy.W_plus_E_d', None),
             ('compare_integrator.png', 'integrator observed energy E_obs', 'E_obs (J)',
              'energy.E_obs', None)]
    for fname, title, ylabel, key, _ in specs:
        if not any(key in r.get('_series', {}) for _, r in results):
            continue
        fig, ax = _figure(title, ylabel)
        for name, r in results:
            if key in r.get('_series', {}):
                ax.plot(*r['_series'][key], label=name, lw=1.2)
        paths.append(_save(fig, ax, out / fname))

    if any('velocity.v1' in r.get('_series', {}) for _, r in results):
        axis = main_axis(results[0][1])
        fig, ax = _figure(f'velocity {AXES[axis]}: v1 (solid), measured (dashed)',
                          f'{AXES[axis]} ({_unit(axis)})')
        for i, (name, r) in enumerate(results):
            ser, color = r.get('_series', {}), f'C{i % 10}'
            if 'velocity.v1' in ser:
                t, v = ser['velocity.v1']
                ax.plot(t, v[:, axis], color=color, lw=1.2, label=f'{name} v1')
            if 'velocity.measured' in ser:
                t, v = ser['velocity.measured']
                ax.plot(t, v[:, axis], color=color, lw=1.0, ls='--', label=f'{name} measured')
        paths.append(_save(fig, ax, out / 'compare_velocity.png'))

    key_of = lambda r: 'force.ground_truth' if 'force.ground_truth' in r.get('_series', {}) \
        else 'force.measured'  # noqa: E731
    if any(key_of(r) in r.get('_series', {}) for _, r in results):
        fa = force_axis(results[0][1])
        fig, ax = _figure(f'contact force {FORCE_AXES[fa]}', f'{FORCE_AXES[fa]} (N)')
        for name, r in results:
            if key_of(r) in r.get('_series', {}):
                t, f = r['_series'][key_of(r)]
                ax.plot(t, f[:, fa], lw=1.2, label=name)
        paths.append(_save(fig, ax, out / 'compare_force.png'))
    return paths
