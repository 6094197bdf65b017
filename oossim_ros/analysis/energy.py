"""Energy figures of a recorded run, and the helpers the other analysis modules share.

Conventions (see README "Node graph and topics"): every message of step k carries the
stamp k·T; series are aligned by exact stamp (first occurrence of a stamp: a lockstep
retry re-sends identical messages). F(k) = ``/ft_sensor/wrench`` is the contact wrench
on the mock-up (world axes, torque about the COM), v1(k) = ``/satellite/twist``,
v2(k) = ``/tdpa/twist``, both [v; ω] in world axes.

* kinetic energy H = ½m‖v‖² + ½ω_bᵀIω_b, ω_b = Rᵀω (R from ``/satellite/pose``),
  checked against ``/satellite/record`` kinetic_energy;
* port energy, satellite side Σ T·F(k)ᵀv1(k), robot side Σ T·F(k)ᵀv2(k); their
  difference is what the delay two-port absorbed (= W + E_d of the TDPA);
* integrator: E_obs, dissipated = ``/satellite/record`` observed_energy,
  dissipated_energy;
* TDPA: W, E_d, W + E_d = ``/tdpa/record`` observed, dissipated, passivity; passivity
  proof = min_t (W + E_d); channel (delay + controller + robot, measured twist) W_c, robot
  share W_p = ``/tdpa/record`` channel, plant; min_t W_c.
Topics are named by ``oossim_ros.wire.topics`` (a ``Topic`` or a bag name); record fields by
their names in ``topics.LAYOUTS`` (:func:`columns`).
Pure (no ROS imports); figures carry their unit in the key (``_J``, ``_s``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import yaml

from oossim_ros.wire import topics as graph_topics
from oossim_ros.config.schema import NODE_PARAMETERS, defaults
from oossim_ros.wire.topics import Topic
from oossim_ros.analysis.bag_data import FIXED_LAYOUT

NS_PER_S = 1e9
PASSIVITY_TOLERANCE_J = 1e-12   # |W + E_d| below this is floating-point rounding


class MissingTopic(Exception):
    """Figures that need topics the bag does not hold (``topics`` names them)."""

    def __init__(self, topics: list[str | Topic], why: str = 'missing'):
        names = [bag_name(t) for t in topics]
        super().__init__(f"{why} {', '.join(names)}")
        self.topics = names


# --- shared helpers -------------------------------------------------------------------

WRENCH_FIELDS = graph_topics.LAYOUTS[graph_topics.FT_WRENCH.type]   # fx fy fz tx ty tz
# the TDPA's per-axis damping β (force axes, torque axes)
BETA_FIELDS = tuple(f for f in graph_topics.LAYOUTS[graph_topics.TDPA_RECORD.type]
                    if f.startswith('beta_'))


def bag_name(topic: Topic | str) -> str:
    """The absolute name a graph topic has in a bag (``'/' + topic.name``; ``/clock`` as it
    is); a string is taken as a bag name already."""
    if isinstance(topic, Topic):
        return topic.name if topic.name.startswith('/') else '/' + topic.name
    return topic


def columns(topic: Topic, *fields: str) -> list[int]:
    """Indices of ``fields`` among the ``values()`` columns of a graph topic's type
    (``bag_data.FIXED_LAYOUT``: the names of ``topics.LAYOUTS``)."""
    layout = FIXED_LAYOUT[topic.type]
    unknown = [f for f in fields if f not in layout]
    if unknown:
        raise KeyError(f'{topic.type} has no field {", ".join(unknown)}; fields: '
                       f'{", ".join(layout)}')
    return [layout.index(f) for f in fields]


def resolve(bag: Any, topic: Topic | str) -> str:
    """The bag's name of a graph topic: ``topic`` itself, else the one namespaced topic
    ending in it (a graph run under a namespace); ``topic`` if there is none."""
    topic = bag_name(topic)
    if bag.has(topic):
        return topic
    if topic == bag_name(graph_topics.CLOCK):
        return topic
    hits = [t for t in getattr(bag, 'topics', {}) if t.endswith(topic)]
    return hits[0] if len(hits) == 1 else topic


def present(bag: Any, topic: Topic | str) -> bool:
    """The bag holds at least one message on ``topic``."""
    name = resolve(bag, topic)
    return bool(bag.has(name)) and bag.count(name) > 0


def require(bag: Any, *topics: Topic | str) -> None:
    missing = [t for t in topics if not present(bag, t)]
    if missing:
        raise MissingTopic(missing)


def first_occurrences(stamps: np.ndarray) -> np.ndarray:
    """Indices of the first message of every distinct stamp, in stamp order."""
    _, idx = np.unique(np.asarray(stamps, np.int64), return_index=True)
    return idx


def join_arrays(stamps: list[np.ndarray], values: list[np.ndarray]
                ) -> tuple[np.ndarray, list[np.ndarray]]:
    """Exact-time join: the stamps common to every series, each series' rows there."""
    firsts = [first_occurrences(s) for s in stamps]
    common = np.asarray(stamps[0], np.int64)[firsts[0]]
    for s, f in zip(stamps[1:], firsts[1:]):
        common = np.intersect1d(common, np.asarray(s, np.int64)[f], assume_unique=True)
    out = []
    for s, f, v in zip(stamps, firsts, values):
        s_u = np.asarray(s, np.int64)[f]
        pos = np.searchsorted(s_u, common)
        out.append(np.asarray(v)[f][pos])
    return common, out


def join(bag: Any, *topics: Topic | str) -> tuple[np.ndarray, list[np.ndarray]]:
    """Stamps (ns) common to ``topics`` and each topic's ``values`` there."""
    require(bag, *topics)
    names = [resolve(bag, t) for t in topics]
    stamps, vals = join_arrays([bag.stamp(t) for t in names], [bag.values(t) for t in names])
    if len(stamps) == 0:
        raise MissingTopic(list(topics), 'no common stamps in')
    return stamps, vals


def series(bag: Any, topic: Topic | str, *fields: str) -> tuple[np.ndarray, np.ndarray]:
    """(stamps ns, values) of one topic, one row per distinct stamp; with ``fields`` (a
    graph ``Topic``'s field names, :func:`columns`) only those columns, in that order."""
    s, (v,) = join(bag, topic)
    if fields:
        if not isinstance(topic, Topic):
            raise TypeError('series(..., fields) needs a topics.Topic (its type names them)')
        v = v[:, columns(topic, *fields)]
    return s, v


def seconds(stamps_ns: np.ndarray) -> np.ndarray:
    return np.asarray(stamps_ns, np.int64) / NS_PER_S


def node_parameters(bag: Any) -> tuple[dict[str, dict[str, Any]], list[str]]:
    """Every node's effective parameters (defaults overlaid with what the bag stores:
    ``oossim.run_parameters``, else ``oossim_nodes``) and notes about their source."""
    params = {node: defaults(node) for node in NODE_PARAMETERS}
    notes: list[str] = []
    meta = getattr(bag, 'metadata', {}) or {}
    stored: dict[str, dict[str, Any]] = {}
    text = (meta.get('oossim') or {}).get('run_parameters', '')
    if text:
        try:
            doc = yaml.safe_load(text) or {}
            for node, body in doc.items():
                if isinstance(body, dict):
                    stored[node.strip('/')] = dict(body.get('ros__parameters') or {})
        except yaml.YAMLError as exc:
            notes.append(f'run_parameters unreadable ({exc.__class__.__name__})')
    if not stored:
        for text in (meta.get('oossim_nodes') or {}).values():
            try:
                doc = yaml.safe_load(text) or {}
            except yaml.YAMLError:
                continue
            if isinstance(doc, dict) and 'node' in doc:
                stored[str(doc['node']).rsplit('/', 1)[-1]] = dict(doc.get('parameters') or {})
    if not stored:
        notes.append('no stored run parameters: node defaults assumed')
    for node, values in stored.items():
        if node in params:
            params[node].update(values)
    return params, notes


def control_period(params: dict[str, dict[str, Any]]) -> float:
    return float(params['robot_plant']['control_period'])


def series_min(t: np.ndarray, x: np.ndarray) -> tuple[float, float]:
    """(min of x, time of its first occurrence); NaNs if empty."""
    if len(x) == 0:
        return float('nan'), float('nan')
    k = int(np.argmin(x))
    return float(x[k]), float(t[k])


# --- pure energy functions ------------------------------------------------------------

def kinetic_energy(twist: np.ndarray, quat_wxyz: np.ndarray | None, mass: float,
                   inertia: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(translational, rotational) kinetic energy (J) per row of ``twist`` = [v; ω] world
    axes; ω is taken to body axes with the attitude (w, x, y, z; body to world)."""
    twist = np.atleast_2d(np.asarray(twist, float))
    inertia = np.asarray(inertia, float).reshape(3, 3)
    trans = 0.5 * mass * np.einsum('ij,ij->i', twist[:, :3], twist[:, :3])
    omega = twist[:, 3:6]
    if quat_wxyz is not None:
        omega = np.einsum('nji,nj->ni', rotation_matrices(quat_wxyz), omega)   # Rᵀω
    rot = 0.5 * np.einsum('ni,ij,nj->n', omega, inertia, omega)
    return trans, rot


def rotation_matrices(quat_wxyz: np.ndarray) -> np.ndarray:
    """(n, 3, 3) body-to-world rotation matrices of unit quaternions (w, x, y, z)."""
    q = np.atleast_2d(np.asarray(quat_wxyz, float))
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    w, x, y, z = q.T
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1)], 1)


def port_energy(wrench: np.ndarray, twist: np.ndarray, period: float) -> np.ndarray:
    """Cumulative Σ T·F(k)ᵀv(k) (J), 6-D power (force·velocity + torque·ω)."""
    return np.cumsum(period * np.einsum('ij,ij->i', np.asarray(wrench, float)[:, :6],
                                        np.asarray(twist, float)[:, :6]))


# --- the energy section ---------------------------------------------------------------

def _kinetic(bag: Any, params: dict, out: dict, ser: dict, notes: list[str]) -> None:
    sat = params['satellite_dynamics']
    mass, inertia = float(sat['mass']), np.reshape(sat['inertia'], (3, 3))
    if present(bag, graph_topics.SAT_POSE):
        s, (tw, pose) = join(bag, graph_topics.SAT_TWIST, graph_topics.SAT_POSE)
        quat = pose[:, columns(graph_topics.SAT_POSE, 'qw', 'qx', 'qy', 'qz')]
    else:
        s, tw = series(bag, graph_topics.SAT_TWIST)
        quat = np.tile(sat['initial_orientation'], (len(s), 1))
        notes.append(f'energy: {bag_name(graph_topics.SAT_POSE)} missing, rotational energy '
                     'uses the initial attitude')
    trans, rot = kinetic_energy(tw, quat, mass, inertia)
    h = trans + rot
    init = np.asarray(sat['initial_twist'], float)
    t0, r0 = kinetic_energy(init[None, :], np.asarray(sat['initial_orientation'])[None, :],
                            mass, inertia)
    t = seconds(s)
    k = int(np.argmax(h)) if len(h) else 0
    out['kinetic'] = {
        'H_initial_J': float(t0[0] + r0[0]), 'H_start_J': float(h[0]), 'H_end_J': float(h[-1]),
        'H_max_J': float(h[k]), 'H_max_time_s': float(t[k]),
        'translational_end_J': float(trans[-1]), 'rotational_end_J': float(rot[-1]),
        'momentum_end_N_s': [float(x) for x in mass * tw[-1, :3]]}
    ser['energy.H'] = (t, h)
    if present(bag, graph_topics.SAT_RECORD):
        s_e, e_all = series(bag, graph_topics.SAT_RECORD, 'kinetic_energy')
        _, (h_mine, e) = join_arrays([s, s_e], [h, e_all])
        diff = np.abs(h_mine - e[:, 0])
        out['kinetic']['vs_satellite_energy_max_abs_J'] = float(diff.max()) if len(diff) else \
            float('nan')
        scale = max(float(np.abs(e[:, 0]).max()) if len(e) else 0.0, 1e-300)
        out['kinetic']['vs_satellite_energy_max_rel'] = float(diff.max() / scale) if len(diff) \
            else float('nan')


def _ports(bag: Any, params: dict, out: dict, ser: dict) -> None:
    period = control_period(params)
    topics = [graph_topics.FT_WRENCH, graph_topics.SAT_TWIST]
    robot = present(bag, graph_topics.TDPA_TWIST)
    if robot:
        topics.append(graph_topics.TDPA_TWIST)
    s, vals = join(bag, *topics)
    t = seconds(s)
    e1 = port_energy(vals[0], vals[1], period)
    res = {'satellite_J': float(e1[-1]) if len(e1) else 0.0}
    ser['energy.port_satellite'] = (t, e1)
    if robot:
        e2 = port_energy(vals[0], vals[2], period)
        res['robot_J'] = float(e2[-1]) if len(e2) else 0.0
        res['robot_minus_satellite_J'] = res['robot_J'] - res['satellite_J']
        ser['energy.port_robot'] = (t, e2)
    if 'kinetic' in out:
        res['delta_H_J'] = out['kinetic']['H_end_J'] - out['kinetic']['H_initial_J']
    out['port'] = res


def _integrator(bag: Any, params: dict, out: dict, ser: dict) -> None:
    s, e = series(bag, graph_topics.SAT_RECORD, 'kinetic_energy', 'observed_energy',
                  'dissipated_energy')
    t = seconds(s)
    lo, when = series_min(t, e[:, 1])
    out['integrator'] = {'name': str(params['satellite_dynamics']['integrator']),
                         'E_obs_end_J': float(e[-1, 1]), 'dissipated_end_J': float(e[-1, 2]),
                         'min_E_obs_J': lo, 'min_E_obs_time_s': when}
    ser['energy.E_obs'] = (t, e[:, 1])
    ser['energy.H_recorded'] = (t, e[:, 0])


def _tdpa(bag: Any, params: dict, out: dict, ser: dict) -> None:
    s, e = series(bag, graph_topics.TDPA_RECORD, 'observed', 'dissipated', 'passivity')
    t = seconds(s)
    lo, when = series_min(t, e[:, 2])
    out['tdpa'] = {'pc_mode': str(params['tdpa']['pc_mode']),
                   'W_end_J': float(e[-1, 0]), 'E_d_end_J': float(e[-1, 1]),
                   'W_plus_E_d_end_J': float(e[-1, 2]),
                   'passivity_proof_J': lo, 'passivity_proof_time_s': when,
                   'passive': bool(lo >= -PASSIVITY_TOLERANCE_J),
                   'active_samples': int(np.count_nonzero(e[:, 2] < -PASSIVITY_TOLERANCE_J))}
    ser['energy.W'] = (t, e[:, 0])
    ser['energy.E_d'] = (t, e[:, 1])
    ser['energy.W_plus_E_d'] = (t, e[:, 2])


def _channel(bag: Any, params: dict, out: dict, ser: dict) -> None:
    s, e = series(bag, graph_topics.TDPA_RECORD, 'channel', 'plant')
    t = seconds(s)
    lo, when = series_min(t, e[:, 0])
    out['channel'] = {'observer': str(params['tdpa'].get('observer', 'delay')),
                      'W_c_end_J': float(e[-1, 0]), 'W_p_end_J': float(e[-1, 1]),
                      'min_W_c_J': lo, 'min_W_c_time_s': when}
    ser['energy.W_c'] = (t, e[:, 0])
    ser['energy.W_p'] = (t, e[:, 1])


def analyze_energy(bag: Any, params: dict[str, dict[str, Any]]
                   ) -> tuple[dict[str, Any], dict[str, tuple], dict[str, str], list[str]]:
    """(figures, time series for plots, {part: why skipped}, notes) of the energy section."""
    out: dict[str, Any] = {}
    ser: dict[str, tuple] = {}
    skipped: dict[str, str] = {}
    notes: list[str] = []
    parts = (('kinetic', lambda: _kinetic(bag, params, out, ser, notes)),
             ('port', lambda: _ports(bag, params, out, ser)),
             ('integrator', lambda: _integrator(bag, params, out, ser)),
             ('tdpa', lambda: _tdpa(bag, params, out, ser)),
             ('channel', lambda: _channel(bag, params, out, ser)))
    for name, fn in parts:
        try:
            fn()
        except MissingTopic as exc:
            skipped[f'energy.{name}'] = str(exc)
    return out, ser, skipped, notes
