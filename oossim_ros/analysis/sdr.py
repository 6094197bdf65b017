"""Structural Deformation Ratio (Moreyra & Hannaford, ICRA 1998) of the rendered satellite.

A half-sine wrench impulse P = ∫w dt of duration ε hits the mock-up; a free rigid body
at rest would change its COM twist by Δv_ideal = M⁻¹P (M = diag(m, m, m) for forces,
the world-axes inertia R·I·Rᵀ for torques). The facility renders Δv_measured; along
the pulse direction û = Δv_ideal/|Δv_ideal|

    SDR = |Δv_ideal| / |Δv_measured · û|          (1 = perfect, > 1 = too little motion)

Samples (step k has stamp k·T; ground-truth wrench sample k = the mean push over
[(k−1)T, kT], as robot_plant reports it):
  * k0 = ⌊t0/T⌋: the last sample before the pulse; baseline of every velocity;
  * ke = ceil((t0 + ε)/T): the first sample at or after the pulse's end; the pulse lies
    entirely in samples k0+1 … ke, so P = T·Σ_{k0<k≤ke} w(k) (exact for the scripted push);
  * satellite Δv1 = v1(ke) − v1(k0) (v1(ke) has integrated the whole measured wrench);
  * robot, km = ke + 1 + settle_steps: the command of step ke (made from v1(ke)) is
    rendered over [ke·T, (ke+1)·T], so sample ke+1 is the first robot sample that can
    hold the whole impulse; Δv = v_C(km) − v_C(k0), with the mock-up COM twist
    v_C = v_S + ω × (R·r_com) from robot/tcp_twist, robot/tcp_pose and
    robot_plant.mockup_com.

Spatial version: per pulse duration and kind (force / torque) the three experiments give
A = V_meas · V_ideal⁻¹ (measured Δ per unit ideal Δ); A = U Σ Wᵀ, the deformation
ellipsoid (image of the unit sphere) has semi-axes σ_j along U_j, each with SDR 1/σ_j.

Pure: numpy (and matplotlib for the plots), no ROS.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from oossim_ros.wire import topics as graph_topics
from oossim_ros.wire.bag_reader import BagError, read_bag
from oossim_ros.blocks.robot.pushes import PULSE_FIELDS, PushSchedule
from oossim_ros.blocks.rotation import to_matrix
from oossim_ros.analysis.common import QUAT_FIELDS, WRENCH_FIELDS, resolve

DURATIONS = (0.005, 0.017, 0.051)        # s, the paper's 5, 17, 51 ms
PEAK_FORCE = 40.0                        # N, half-sine peak of the force pulses
PEAK_TORQUE = 4.0                        # N·m, of the torque pulses
FIRST_START = 0.2                        # s, first pulse (the loop has settled)
SPACING = 0.15                           # s between pulse starts
TAIL = 0.15                              # s simulated after the last pulse's start
AXIS_NAMES = ('fx', 'fy', 'fz', 'tx', 'ty', 'tz')
KINDS = ('force', 'torque')

# the graph topics it reads (graph-relative names) and the columns it takes of them
TOPIC_WRENCH = graph_topics.PLANT_RECORD.name        # ground truth: fx … tz
TOPIC_TCP_TWIST = graph_topics.TCP_TWIST.name
TOPIC_TCP_POSE = graph_topics.TCP_POSE.name
TOPIC_SAT_TWIST = graph_topics.SAT_TWIST.name
TOPIC_SAT_POSE = graph_topics.SAT_POSE.name


# --- the experiment's schedule ------------------------------------------------------
def sdr_schedule(durations: tuple[float, ...] = DURATIONS, peak_force: float = PEAK_FORCE,
                 peak_torque: float = PEAK_TORQUE, first: float = FIRST_START,
                 spacing: float = SPACING) -> list[float]:
    """Flat push_schedule: for each duration (outer) one pulse along each of fx … tz.

    The sign alternates from one duration to the next on every axis (+, −, +), so the
    satellite's net drift stays small."""
    flat: list[float] = []
    n = 0
    for j, eps in enumerate(durations):
        sign = 1.0 if j % 2 == 0 else -1.0
        for axis in range(6):
            wrench = [0.0] * 6
            wrench[axis] = sign * (peak_force if axis < 3 else peak_torque)
            flat += [round(first + n * spacing, 9), float(eps), *wrench]
            n += 1
    return flat


def schedule_duration(flat: list[float], tail: float = TAIL) -> float:
    """Simulated duration covering every pulse: last start + ``tail``."""
    starts = np.asarray(flat, float).reshape(-1, PULSE_FIELDS)[:, 0]
    return round(float(starts.max()) + tail, 9)


def schedule_yaml(flat: list[float], indent: int = 4) -> str:
    """The robot_plant lines of config/sdr.yaml (duration, profile, one pulse per line)."""
    pad = ' ' * indent
    rows = np.asarray(flat, float).reshape(-1, PULSE_FIELDS)
    body = [pad + '  ' + ', '.join(repr(float(v)) for v in r) for r in rows]
    return (f'{pad}duration: {schedule_duration(flat)!r}\n'
            f'{pad}push_profile: half_sine\n'
            f'{pad}push_schedule: [\n' + ',\n'.join(body) + ']\n')


# --- inputs and results ---------------------------------------------------------------
@dataclass
class SdrInputs:
    """Synchronised series on the step grid: row k is stamp k·T (NaN where missing)."""
    period: float
    mass: float
    inertia_body: np.ndarray      # (3, 3) satellite inertia about the COM, body frame
    mockup_com: np.ndarray        # (3,) mock-up COM in the sensor frame
    pulses: list[tuple[float, float, np.ndarray]]   # (start s, duration s, wrench (6,))
    wrench: np.ndarray            # (n, 6) ground-truth external wrench, torque about COM
    tcp_twist: np.ndarray         # (n, 6) sensor frame: v_S, ω (world axes)
    tcp_quat: np.ndarray          # (n, 4) sensor attitude w, x, y, z
    sat_twist: np.ndarray         # (n, 6) satellite v1: v, ω (world axes)
    sat_quat: np.ndarray          # (n, 4) satellite attitude w, x, y, z
    settle_steps: int = 0
    meta: dict[str, Any] = field(default_factory=dict)

    def robot_com_twist(self, k: int) -> np.ndarray:
        """Mock-up COM twist at sample k: v_C = v_S + ω × (R·r_com), ω."""
        tw = self.tcp_twist[k]
        r_w = to_matrix(self.tcp_quat[k]) @ self.mockup_com
        return np.concatenate((tw[:3] + np.cross(tw[3:], r_w), tw[3:]))


@dataclass
class PulseResult:
    index: int
    start: float
    duration: float
    kind: str                 # 'force' | 'torque' (a mixed pulse: by its force part)
    axis: str                 # e.g. '+x', '-z', or the unit direction
    impulse: np.ndarray       # (6,) P from the ground truth, N·s / N·m·s
    ideal: np.ndarray         # (3,) M⁻¹P of the kind's part (m/s or rad/s)
    robot: np.ndarray         # (3,) measured Δ of the mock-up COM twist
    satellite: np.ndarray     # (3,) Δv1 the admittance computed
    sdr_robot: float
    sdr_satellite: float
    samples: tuple[int, int, int]   # (k0, ke, km)
    robot_delta6: np.ndarray  # (6,) whole Δ COM twist of the robot (cross-coupling check)
    satellite_delta6: np.ndarray   # (6,) whole Δv1


@dataclass
class Ellipsoid:
    duration: float
    kind: str
    matrix: np.ndarray        # (3, 3) A: measured Δ per unit ideal Δ
    sigma: np.ndarray         # (3,) singular values, descending
    axes: np.ndarray          # (3, 3) columns: principal directions U_j (world axes)

    @property
    def sdr(self) -> np.ndarray:
        with np.errstate(divide='ignore'):
            return 1.0 / self.sigma


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _ratio(ideal: np.ndarray, measured: np.ndarray) -> float:
    norm = float(np.linalg.norm(ideal))
    along = abs(float(measured @ ideal)) / norm if norm > 0 else 0.0
    return norm / along if along > 0 else math.inf


def _axis_label(v: np.ndarray) -> str:
    nz = np.flatnonzero(np.abs(v) > 1e-12 * np.abs(v).max())
    if len(nz) == 1:
        return ('+' if v[nz[0]] > 0 else '-') + 'xyz'[nz[0]]
    u = v / np.linalg.norm(v)
    return '(' + ','.join(f'{c:+.2f}' for c in u) + ')'


@dataclass
class SdrResult:
    pulses: list[PulseResult]
    ellipsoids: list[Ellipsoid]
    meta: dict[str, Any] = field(default_factory=dict)
    skipped: list[tuple[int, float, str]] = field(default_factory=list)  # (index, start, why)

    def durations(self) -> list[float]:
        return sorted({p.duration for p in self.pulses})

    def sdr(self, duration: float, kind: str | None = None, source: str = 'robot') -> list[float]:
        """SDRs of the pulses of one duration (and kind): ``source`` robot | satellite."""
        return [p.sdr_robot if source == 'robot' else p.sdr_satellite for p in self.pulses
                if abs(p.duration - duration) < 1e-9 and (kind is None or p.kind == kind)]

    def table(self) -> str:
        m = self.meta
        head = (f"SDR = |Δv_ideal| / |Δv_measured·û|  (bag {m.get('bag', '?')}; "
                f"delay {m.get('delay_ms', 0):g} ms, pc {m.get('pc_mode', '?')}, "
                f"integrator {m.get('integrator', '?')}, T {m.get('period', 0) * 1e3:g} ms, "
                f"robot sample = first after the pulse + {m.get('settle_steps', 0)} steps)")
        lines = [head, '',
                 '| ε (ms) | axis | P (N·s / N·m·s) | Δ ideal | Δ robot (along û) '
                 '| SDR robot | SDR satellite Δv1 |',
                 '|---|---|---|---|---|---|---|']
        for p in self.pulses:
            unit = 'm/s' if p.kind == 'force' else 'rad/s'
            u = p.ideal / np.linalg.norm(p.ideal)
            pn = np.linalg.norm(p.impulse[:3] if p.kind == 'force' else p.impulse[3:])
            lines.append(f'| {p.duration * 1e3:g} | {"f" if p.kind == "force" else "t"}{p.axis} '
                         f'| {pn:.4g} | {np.linalg.norm(p.ideal):.4g} {unit} '
                         f'| {float(p.robot @ u):.4g} | {p.sdr_robot:.3f} '
                         f'| {p.sdr_satellite:.6f} |')
        for i, t0, why in self.skipped:
            lines.append(f'\npulse {i} (t = {t0:g} s) skipped: {why}')
        if self.ellipsoids:
            lines += ['', 'Deformation ellipsoid of the robot (A = measured Δ per unit ideal Δ; '
                      'principal SDR = 1/σ along U):', '',
                      '| ε (ms) | kind | σ | principal SDR | directions U (world) |',
                      '|---|---|---|---|---|']
            for e in self.ellipsoids:
                dirs = ' '.join('(' + ','.join(f'{c:+.2f}' for c in e.axes[:, j]) + ')'
                                for j in range(3))
                lines.append(f'| {e.duration * 1e3:g} | {e.kind} '
                             f'| {", ".join(f"{s:.3f}" for s in e.sigma)} '
                             f'| {", ".join(f"{s:.3f}" for s in e.sdr)} | {dirs} |')
        return '\n'.join(lines)

    def to_json(self) -> dict[str, Any]:
        def vec(a: np.ndarray) -> list[float]:
            return [float(x) for x in np.ravel(a)]
        return {
            'meta': {k: (v if isinstance(v, (str, int, float, bool)) or v is None else str(v))
                     for k, v in self.meta.items()},
            'pulses': [{'index': p.index, 'start': p.start, 'duration': p.duration,
                        'kind': p.kind, 'axis': p.axis, 'impulse': vec(p.impulse),
                        'ideal': vec(p.ideal), 'robot': vec(p.robot),
                        'satellite': vec(p.satellite), 'robot_delta6': vec(p.robot_delta6),
                        'satellite_delta6': vec(p.satellite_delta6),
                        'sdr_robot': _finite(p.sdr_robot),
                        'sdr_satellite': _finite(p.sdr_satellite), 'samples': list(p.samples)}
                       for p in self.pulses],
            'skipped': [{'index': i, 'start': t0, 'reason': why} for i, t0, why in self.skipped],
            'ellipsoids': [{'duration': e.duration, 'kind': e.kind, 'matrix': e.matrix.tolist(),
                            'sigma': vec(e.sigma), 'sdr': [_finite(s) for s in e.sdr],
                            'axes': e.axes.T.tolist()} for e in self.ellipsoids],
        }

    def plot(self, out_dir: str | Path) -> list[Path]:
        """PNG plots (headless): SDR per axis vs duration; the ellipsoids' projections."""
        import matplotlib
        matplotlib.use('Agg')
        import matplotlib.pyplot as plt

        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        tag = self.meta.get('tag', 'sdr')
        paths: list[Path] = []

        fig, axs = plt.subplots(1, 2, figsize=(11, 4.2), squeeze=False)
        for ax, kind in zip(axs[0], KINDS):
            ps = [p for p in self.pulses if p.kind == kind]
            for lab in sorted({p.axis.lstrip('+-') for p in ps}):
                sel = sorted((p for p in ps if p.axis.lstrip('+-') == lab),
                             key=lambda p: p.duration)
                ax.plot([p.duration * 1e3 for p in sel], [p.sdr_robot for p in sel], 'o-',
                        label=f'robot {lab}')
            sat = sorted(ps, key=lambda p: p.duration)
            if sat:
                ax.plot([p.duration * 1e3 for p in sat], [p.sdr_satellite for p in sat], 'k.',
                        label='satellite Δv1')
            ax.axhline(1.0, color='grey', lw=0.8, ls='--')
            ax.set_xscale('log')
            ys = [p.sdr_robot for p in ps if math.isfinite(p.sdr_robot) and p.sdr_robot > 0]
            if ys and max(ys) / min(ys) > 20:
                ax.set_yscale('log')
            ticks = sorted({p.duration * 1e3 for p in ps})
            if ticks:
                ax.set_xticks(ticks, [f'{t:g}' for t in ticks])
                ax.minorticks_off()
            ax.set_xlabel('pulse duration ε (ms)')
            ax.set_ylabel('SDR')
            ax.set_title(f'{kind} pulses')
            ax.legend(fontsize=8)
        fig.suptitle(f"SDR per axis (delay {self.meta.get('delay_ms', 0):g} ms, "
                     f"pc {self.meta.get('pc_mode', '?')})")
        fig.tight_layout()
        paths.append(out / f'{tag}_per_axis.png')
        fig.savefig(paths[-1], dpi=110)
        plt.close(fig)

        if self.ellipsoids:
            planes = ((0, 1), (1, 2), (2, 0))
            fig, axs = plt.subplots(2, 3, figsize=(11, 7.2), squeeze=False)
            circle = np.array([np.cos(np.linspace(0, 2 * np.pi, 181)),
                               np.sin(np.linspace(0, 2 * np.pi, 181))])
            for row, kind in enumerate(KINDS):
                for col, (i, j) in enumerate(planes):
                    ax = axs[row][col]
                    ax.plot(*circle, color='grey', lw=0.8, ls='--', label='ideal')
                    for e in (e for e in self.ellipsoids if e.kind == kind):
                        # projection of A·S² on the (i, j) plane: ellipse of P·A·Aᵀ·Pᵀ
                        q = (e.matrix @ e.matrix.T)[np.ix_([i, j], [i, j])]
                        w, v = np.linalg.eigh(q)
                        pts = v @ np.diag(np.sqrt(np.clip(w, 0, None))) @ circle
                        ax.plot(*pts, label=f'{e.duration * 1e3:g} ms')
                    ax.set_aspect('equal')
                    ax.set_xlabel('xyz'[i])
                    ax.set_ylabel('xyz'[j])
                    ax.set_title(f'{kind}: {"xyz"[i]}{"xyz"[j]} projection', fontsize=9)
                    if col == 0:
                        ax.legend(fontsize=7)
            fig.suptitle('Deformation ellipsoids (measured Δ per unit ideal Δ)')
            fig.tight_layout()
            paths.append(out / f'{tag}_ellipsoids.png')
            fig.savefig(paths[-1], dpi=110)
            plt.close(fig)
        return paths

    def dumps(self) -> str:
        return json.dumps(self.to_json(), indent=1)


# --- the computation --------------------------------------------------------------------
def compute_sdr(inp: SdrInputs) -> SdrResult:
    """SDR of every pulse and the deformation ellipsoid per (duration, kind)."""
    T = inp.period
    n = len(inp.wrench)
    results: list[PulseResult] = []
    skipped: list[tuple[int, float, str]] = []
    for i, (t0, eps, w) in enumerate(inp.pulses):
        k0 = int(math.floor(t0 / T + 1e-9))
        ke = int(math.ceil((t0 + eps) / T - 1e-9))
        km = ke + 1 + inp.settle_steps
        if km >= n:
            continue
        missing = _missing(inp, k0, ke, km)
        if missing:
            skipped.append((i, float(t0), f"no sample of {', '.join(missing)} at a step "
                            f"it needs ({k0}-{km})"))
            continue
        impulse = T * np.sum(inp.wrench[k0 + 1:ke + 1], axis=0)
        force = bool(np.any(w[:3]))
        kind = 'force' if force else 'torque'
        part = slice(0, 3) if force else slice(3, 6)
        if force:
            ideal = impulse[:3] / inp.mass
        else:
            r = to_matrix(inp.sat_quat[k0])
            ideal = np.linalg.solve(r @ inp.inertia_body @ r.T, impulse[3:])
        robot6 = inp.robot_com_twist(km) - inp.robot_com_twist(k0)
        sat6 = inp.sat_twist[ke] - inp.sat_twist[k0]
        robot, sat = robot6[part], sat6[part]
        results.append(PulseResult(i, float(t0), float(eps), kind, _axis_label(w[part]),
                                   impulse, ideal, robot, sat, _ratio(ideal, robot),
                                   _ratio(ideal, sat), (k0, ke, km), robot6, sat6))
    ellipsoids: list[Ellipsoid] = []
    for eps in sorted({p.duration for p in results}):
        for kind in KINDS:
            ps = [p for p in results if p.kind == kind and abs(p.duration - eps) < 1e-9]
            vi = np.array([p.ideal for p in ps]).T
            if len(ps) < 3 or np.linalg.matrix_rank(vi, tol=1e-12 * np.abs(vi).max()) < 3:
                continue
            a = np.array([p.robot for p in ps]).T @ np.linalg.pinv(vi)
            u, s, _ = np.linalg.svd(a)
            for j in range(3):            # sign: largest component positive
                if u[np.argmax(np.abs(u[:, j])), j] < 0:
                    u[:, j] = -u[:, j]
            ellipsoids.append(Ellipsoid(eps, kind, a, s, u))
    return SdrResult(results, ellipsoids, dict(inp.meta, period=T,
                                               settle_steps=inp.settle_steps), skipped)


def _missing(inp: SdrInputs, k0: int, ke: int, km: int) -> list[str]:
    """The series a pulse needs that lack a sample (a lossy bag): never integrated."""
    need = {TOPIC_WRENCH: inp.wrench[k0 + 1:ke + 1],
            TOPIC_SAT_TWIST: inp.sat_twist[[k0, ke]], TOPIC_SAT_POSE: inp.sat_quat[[k0]],
            TOPIC_TCP_TWIST: inp.tcp_twist[[k0, km]], TOPIC_TCP_POSE: inp.tcp_quat[[k0, km]]}
    return [name for name, rows in need.items() if not np.all(np.isfinite(rows))]


# --- from a bag -------------------------------------------------------------------------
def _topic(bag: Any, name: str) -> str:
    """The bag's topic for a graph-relative name (exact '/name', else a namespaced one)."""
    topic = resolve(bag, '/' + name)
    if not bag.has(topic):
        raise BagError(f'{bag.path}: no (unique) topic {name!r}; has {sorted(bag.topics)}')
    return topic


def _on_grid(bag: Any, name: str, period: float, n: int,
             fields: tuple[str, ...] = ()) -> np.ndarray:
    """values(topic) placed by step k = round(stamp/T); NaN where no sample. With
    ``fields``: only those columns (by name, ``BagData.column``), in that order."""
    topic = _topic(bag, name)
    vals = bag.values(topic)
    if fields:
        vals = vals[:, [bag.column(topic, f) for f in fields]]
    k = np.rint(np.asarray(bag.stamp(topic), np.int64) / (period * 1e9)).astype(np.int64)
    out = np.full((n, vals.shape[1]), np.nan)
    ok = (k >= 0) & (k < n)
    out[k[ok]] = vals[ok]
    return out


def inputs_from_bag(bag: Any, settle_steps: int = 0) -> SdrInputs | None:
    """SdrInputs of a BagData (None if its run had no half-sine pushes)."""
    import yaml
    try:
        params = yaml.safe_load(bag.metadata['oossim']['run_parameters']) or {}
    except KeyError:
        raise BagError(f'{bag.path}: no run parameters (metadata oossim/run_parameters); '
                       'not a bag of this project') from None

    def node(name: str) -> dict[str, Any]:
        return params.get(name, {}).get('ros__parameters', {})

    plant, sat = node('robot_plant'), node('satellite_dynamics')
    if plant.get('push_profile') != 'half_sine':
        return None
    sched = PushSchedule(plant.get('push_schedule', []), 'half_sine')
    if not sched.pulses:
        return None
    T = float(plant['control_period'])
    stamps = np.asarray(bag.stamp(_topic(bag, TOPIC_WRENCH)), np.int64)
    n = int(np.rint(stamps.max() / (T * 1e9))) + 1 if len(stamps) else 0
    quat = _on_grid(bag, TOPIC_TCP_POSE, T, n, QUAT_FIELDS)
    squat = _on_grid(bag, TOPIC_SAT_POSE, T, n, QUAT_FIELDS)
    delay, pc = node('delay_channel'), node('tdpa')
    meta = {'bag': str(bag.path), 'delay_ms': float(delay.get('delay_ms', 0.0)),
            'pc_mode': pc.get('pc_mode', '?'), 'integrator': sat.get('integrator', '?'),
            'truncated': bool(getattr(bag, 'truncated', False))}
    return SdrInputs(
        period=T, mass=float(sat['mass']),
        inertia_body=np.reshape(np.asarray(sat['inertia'], float), (3, 3)),
        mockup_com=np.asarray(plant['mockup_com'], float),
        pulses=[(float(s), float(d), np.asarray(w, float)) for s, d, w in sched.pulses],
        wrench=_on_grid(bag, TOPIC_WRENCH, T, n, WRENCH_FIELDS),
        tcp_twist=_on_grid(bag, TOPIC_TCP_TWIST, T, n), tcp_quat=quat,
        sat_twist=_on_grid(bag, TOPIC_SAT_TWIST, T, n), sat_quat=squat,
        settle_steps=int(settle_steps), meta=meta)


def analyze_sdr(bag: Any, settle_steps: int = 0) -> SdrResult | None:
    """SDR experiment of a recorded run (a BagData or a bag path); None without
    half-sine pushes. ``settle_steps``: robot sample = first after the pulse + this."""
    if isinstance(bag, (str, Path)):
        bag = read_bag(bag)
    inp = inputs_from_bag(bag, settle_steps)
    return None if inp is None else compute_sdr(inp)
