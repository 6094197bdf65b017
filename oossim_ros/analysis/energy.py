"""Energy figures of a recorded run.

F(k) = ``/ft_sensor/wrench`` is the contact wrench on the mock-up (world axes, torque
about the COM), v1(k) = ``/satellite/twist``, v2(k) = ``/tdpa/twist``, both [v; ω] in
world axes; series joined by exact stamp (:mod:`oossim_ros.analysis.common`).

* kinetic energy H = ½m‖v‖² + ½ω_bᵀIω_b, ω_b = Rᵀω (R from ``/satellite/pose``),
  checked against ``/satellite/record`` kinetic_energy;
* port energy, satellite side Σ T·F(k)ᵀv1(k), robot side Σ T·F(k)ᵀv2(k); their
  difference is what the delay two-port absorbed (= W + E_d of the TDPA);
* integrator: E_obs, dissipated = ``/satellite/record`` observed_energy,
  dissipated_energy;
* TDPA: W, E_d, W + E_d = ``/tdpa/record`` observed, dissipated, passivity; passivity
  proof = min_t (W + E_d); channel (delay + controller + robot, measured twist) W_c, robot
  share W_p = ``/tdpa/record`` channel, plant; min_t W_c.
Pure (no ROS imports); figures carry their unit in the key (``_J``, ``_s``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from oossim_ros.wire import topics as graph_topics
from oossim_ros.analysis.common import (QUAT_FIELDS, bag_name, columns, control_period, join,
                                        join_arrays, present, rotation_matrices, run_parts,
                                        seconds, series, series_min)

PASSIVITY_TOLERANCE_J = 1e-12   # |W + E_d| below this is floating-point rounding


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


def port_energy(wrench: np.ndarray, twist: np.ndarray, period: float) -> np.ndarray:
    """Cumulative Σ T·F(k)ᵀv(k) (J), 6-D power (force·velocity + torque·ω)."""
    return np.cumsum(period * np.einsum('ij,ij->i', np.asarray(wrench, float)[:, :6],
                                        np.asarray(twist, float)[:, :6]))


def satellite_motion(bag: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """(stamps, twist, attitude w x y z) of the satellite; attitude None without
    ``/satellite/pose``."""
    if present(bag, graph_topics.SAT_POSE):
        s, (tw, pose) = join(bag, graph_topics.SAT_TWIST, graph_topics.SAT_POSE)
        return s, tw, pose[:, columns(graph_topics.SAT_POSE, *QUAT_FIELDS)]
    s, tw = series(bag, graph_topics.SAT_TWIST)
    return s, tw, None


# --- the energy section ---------------------------------------------------------------

def _kinetic(bag: Any, params: dict, out: dict, ser: dict, notes: list[str]) -> None:
    sat = params['satellite_dynamics']
    mass, inertia = float(sat['mass']), np.reshape(sat['inertia'], (3, 3))
    s, tw, quat = satellite_motion(bag)
    if quat is None:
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
    notes: list[str] = []
    skipped = run_parts('energy', (
        ('kinetic', lambda: _kinetic(bag, params, out, ser, notes)),
        ('port', lambda: _ports(bag, params, out, ser)),
        ('integrator', lambda: _integrator(bag, params, out, ser)),
        ('tdpa', lambda: _tdpa(bag, params, out, ser)),
        ('channel', lambda: _channel(bag, params, out, ser))))
    return out, ser, skipped, notes
