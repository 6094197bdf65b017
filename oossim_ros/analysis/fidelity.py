"""How faithfully the loop renders the satellite: command, achieved motion, pose drift.

* command fidelity: e = v2 − v1 (``/tdpa/twist`` − ``/satellite/twist``), RMS and max of
  ‖e_lin‖ (m/s) and ‖e_ang‖ (rad/s);
* achieved vs ideal: the mock-up COM twist the robot reached,
  v_C = v_S + ω × (R·r_com) (``/robot/tcp_twist``, ``/robot/tcp_pose``,
  robot_plant.mockup_com in the sensor frame), against v1 (and v2); lag of the dominant
  axis by normalised cross-correlation (ms, > 0: the robot is late);
* pose drift: the recorded wrench (``/ft_sensor/wrench``, or ``/delay/wrench`` when
  satellite_dynamics.measurement_path) integrated with ``RigidBody(integrator=
  'reference')`` from the stored initial conditions, against ``/satellite/pose``
  (same stamp) and against the robot's COM pose one sample later (the pose the robot
  reached after rendering the command of that step); positions as displacements from
  each body's start, attitudes as rotations from the start.
Pure (no ROS imports).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from oossim_ros.wire import topics as graph_topics
from oossim_ros.blocks.satellite.rigid_body import RigidBody
from oossim_ros.analysis.common import (QUAT_FIELDS, MissingTopic, bag_name, columns,
                                        control_period, join, join_arrays, present,
                                        rotation_matrices, run_parts, seconds, series)

AXES = graph_topics.LAYOUTS[graph_topics.SAT_TWIST.type]   # vx vy vz wx wy wz
QUAT = columns(graph_topics.TCP_POSE, *QUAT_FIELDS)   # of a PoseStamped's values
REFERENCE_SUBSTEPS = 1   # one RK4 step per sample: local error ~(ωT)⁵, far below the drift


def rms_max(err: np.ndarray) -> tuple[float, float]:
    """(RMS, max) of the row norms of ``err``."""
    n = np.linalg.norm(np.atleast_2d(err), axis=1)
    if n.size == 0:
        return float('nan'), float('nan')
    return float(np.sqrt(np.mean(n ** 2))), float(n.max())


def twist_errors(a: np.ndarray, b: np.ndarray, prefix: str) -> dict[str, float]:
    """RMS/max of ‖a − b‖, linear (m/s) and angular (rad/s)."""
    lr, lm = rms_max(a[:, :3] - b[:, :3])
    ar, am = rms_max(a[:, 3:6] - b[:, 3:6])
    return {f'{prefix}_rms_m_s': lr, f'{prefix}_max_m_s': lm,
            f'{prefix}_angular_rms_rad_s': ar, f'{prefix}_angular_max_rad_s': am}


def com_twist(tcp_twist: np.ndarray, tcp_quat: np.ndarray, com_sensor: np.ndarray) -> np.ndarray:
    """Mock-up COM twist from the sensor frame's: v_C = v_S + ω × (R·r_com)."""
    r = np.einsum('nij,j->ni', rotation_matrices(tcp_quat), np.asarray(com_sensor, float))
    v = tcp_twist[:, :3] + np.cross(tcp_twist[:, 3:6], r)
    return np.hstack((v, tcp_twist[:, 3:6]))


def com_position(tcp_pos: np.ndarray, tcp_quat: np.ndarray, com_sensor: np.ndarray) -> np.ndarray:
    return tcp_pos + np.einsum('nij,j->ni', rotation_matrices(tcp_quat),
                               np.asarray(com_sensor, float))


def dominant_axis(twist: np.ndarray) -> int:
    """The linear axis with the largest peak-to-peak (an angular one if all are still)."""
    ptp = np.ptp(twist, axis=0) if len(twist) else np.zeros(6)
    if ptp[:3].max() > 1e-9:
        return int(np.argmax(ptp[:3]))
    return 3 + int(np.argmax(ptp[3:6]))


def xcorr_lag(ref: np.ndarray, sig: np.ndarray, max_lag: int) -> float:
    """Lag (samples, sub-sample by parabola) maximising the Pearson correlation of
    ref[k] with sig[k + lag] over the overlap; > 0: ``sig`` is late. NaN if flat."""
    ref, sig = np.asarray(ref, float), np.asarray(sig, float)
    n = len(ref)
    max_lag = int(min(max_lag, n // 3))
    if n < 4 or np.ptp(ref) == 0 or np.ptp(sig) == 0:
        return float('nan')
    lags = np.arange(-max_lag, max_lag + 1)
    c = np.full(len(lags), -np.inf)
    for j, lag in enumerate(lags):
        a = ref[max(0, -lag):n - max(0, lag)]
        b = sig[max(0, lag):n - max(0, -lag)]
        sa, sb = a.std(), b.std()
        if len(a) > 2 and sa > 0 and sb > 0:
            c[j] = float(np.mean((a - a.mean()) * (b - b.mean())) / (sa * sb))
    j = int(np.argmax(c))
    if not np.isfinite(c[j]):
        return float('nan')
    frac = 0.0
    if 0 < j < len(lags) - 1 and np.isfinite(c[j - 1]) and np.isfinite(c[j + 1]):
        den = c[j - 1] - 2 * c[j] + c[j + 1]
        if den < 0:
            frac = 0.5 * (c[j - 1] - c[j + 1]) / den
    return float(lags[j] + frac)


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product (w, x, y, z) row by row (broadcasts)."""
    aw, ax, ay, az = np.moveaxis(np.asarray(a, float), -1, 0)
    bw, bx, by, bz = np.moveaxis(np.asarray(b, float), -1, 0)
    return np.stack([aw * bw - ax * bx - ay * by - az * bz,
                     aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw], -1)


def conjugate(q: np.ndarray) -> np.ndarray:
    return np.asarray(q, float) * np.array([1.0, -1.0, -1.0, -1.0])


def attitude_error(q_a: np.ndarray, q_b: np.ndarray) -> np.ndarray:
    """Angle (rad) of the rotation between two attitudes, row by row
    (2·atan2(‖vec‖, |w|) of q_a⁻¹ ⊗ q_b: accurate for small angles too)."""
    r = quat_multiply(conjugate(q_a), q_b)
    return 2.0 * np.arctan2(np.linalg.norm(r[..., 1:], axis=-1), np.abs(r[..., 0]))


def relative_to_start(quat: np.ndarray, q0: np.ndarray) -> np.ndarray:
    """World-frame rotation since the start, q(k) ⊗ q0⁻¹, row by row."""
    q0 = np.asarray(q0, float) / np.linalg.norm(q0)
    return quat_multiply(quat, conjugate(q0))


def integrate_reference(wrench: np.ndarray, period: float, sat: dict[str, Any]
                        ) -> tuple[np.ndarray, np.ndarray]:
    """Positions (n, 3) and attitudes (n, 4) after each wrench sample, reference integrator
    from satellite_dynamics' initial conditions."""
    body = RigidBody(float(sat['mass']), np.reshape(sat['inertia'], (3, 3)),
                     sat['initial_position'], sat['initial_orientation'], sat['initial_twist'],
                     integrator='reference', substeps=REFERENCE_SUBSTEPS)
    pos = np.empty((len(wrench), 3))
    quat = np.empty((len(wrench), 4))
    for k, w in enumerate(wrench):
        body.step(w, period)
        pos[k], quat[k] = body.state.position, body.state.orientation
    return pos, quat


def _command(bag: Any, out: dict, ser: dict) -> None:
    s, (v1, v2) = join(bag, graph_topics.SAT_TWIST, graph_topics.TDPA_TWIST)
    out['command'] = twist_errors(v2, v1, 'v2_minus_v1')
    t = seconds(s)
    ser['velocity.v1'] = (t, v1)
    ser['velocity.v2'] = (t, v2)


def _achieved(bag: Any, params: dict, out: dict, ser: dict) -> None:
    plant = params['robot_plant']
    period = control_period(params)
    s, (tt, tp) = join(bag, graph_topics.TCP_TWIST, graph_topics.TCP_POSE)
    meas = com_twist(tt, tp[:, QUAT], plant['mockup_com'])
    ser['velocity.measured'] = (seconds(s), meas)
    res: dict[str, Any] = {}
    s1, v1 = series(bag, graph_topics.SAT_TWIST)
    _, (m, v) = join_arrays([s, s1], [meas, v1])
    res.update(twist_errors(m, v, 'measured_minus_v1'))
    axis = dominant_axis(v)
    dc = params['delay_channel']
    span = (float(dc['delay_ms']) + float(dc['variation_ms']) + float(dc['jitter_ms'])) / 1e3
    max_lag = int(round((0.05 + 2 * span) / period))
    res['dominant_axis'] = AXES[axis]
    res['lag_vs_v1_ms'] = xcorr_lag(v[:, axis], m[:, axis], max_lag) * period * 1e3
    if present(bag, graph_topics.TDPA_TWIST):
        s2, v2 = series(bag, graph_topics.TDPA_TWIST)
        _, (m2, c2) = join_arrays([s, s2], [meas, v2])
        res.update(twist_errors(m2, c2, 'measured_minus_v2'))
        res['lag_vs_v2_ms'] = xcorr_lag(c2[:, axis], m2[:, axis], max_lag) * period * 1e3
    out['achieved'] = res


def _drift(bag: Any, params: dict, out: dict, ser: dict) -> None:
    sat, plant = params['satellite_dynamics'], params['robot_plant']
    period = control_period(params)
    topic = bag_name(graph_topics.DELAY_WRENCH if sat.get('measurement_path') else
                     graph_topics.FT_WRENCH)
    targets = [bag_name(t) for t in (graph_topics.SAT_POSE, graph_topics.TCP_POSE)
               if not present(bag, t)]
    if not present(bag, topic) or len(targets) == 2:
        raise MissingTopic(([] if present(bag, topic) else [topic]) + targets)
    s, w = series(bag, topic)
    expected = np.arange(len(s), dtype=np.int64) * int(round(period * 1e9))
    gaps = int(np.count_nonzero(s != expected))
    ref_pos, ref_q = integrate_reference(w, period, sat)
    res: dict[str, Any] = {'wrench_topic': topic}
    if gaps:
        res['note'] = f'{gaps} wrench samples off the k*T grid (truncated or lost)'
    q_init = np.asarray(sat['initial_orientation'], float)
    q_init = q_init / np.linalg.norm(q_init)
    if present(bag, graph_topics.SAT_POSE):
        sp, pose = series(bag, graph_topics.SAT_POSE)
        sj, (rp, rq, p) = join_arrays([s, s, sp], [ref_pos, ref_q, pose])
        e = np.linalg.norm(p[:, :3] - rp, axis=1)
        a = attitude_error(p[:, QUAT], rq)
        res['satellite'] = {'position_error_max_m': float(e.max()),
                            'position_error_end_m': float(e[-1]),
                            'attitude_error_max_rad': float(a.max()),
                            'attitude_error_end_rad': float(a[-1])}
        ser['drift.satellite_m'] = (seconds(sj), e)
    if present(bag, graph_topics.TCP_POSE):
        st, tp = series(bag, graph_topics.TCP_POSE)
        com = com_position(tp[:, :3], tp[:, QUAT], plant['mockup_com'])
        rob_q0 = tp[0, QUAT] / np.linalg.norm(tp[0, QUAT])
        # robot sample k+1 = the pose reached after rendering the command of step k
        step = int(round(period * 1e9))
        sr, (rp, rq, c, cq) = join_arrays([s + step, s + step, st, st],
                                         [ref_pos, ref_q, com, tp[:, QUAT]])
        if len(c):
            disp_ref = rp - np.asarray(sat['initial_position'], float)
            disp_rob = c - com[0]
            e = np.linalg.norm(disp_rob - disp_ref, axis=1)
            a = attitude_error(relative_to_start(cq, rob_q0), relative_to_start(rq, q_init))
            res['robot_com'] = {'position_error_max_m': float(e.max()),
                                'position_error_end_m': float(e[-1]),
                                'attitude_error_max_rad': float(a.max()),
                                'attitude_error_end_rad': float(a[-1]),
                                'start_offset_m': float(np.linalg.norm(
                                    com[0] - np.asarray(sat['initial_position'], float)))}
            ser['drift.robot_m'] = (seconds(sr), e)
    out['drift'] = res


def analyze_fidelity(bag: Any, params: dict[str, dict[str, Any]]
                     ) -> tuple[dict[str, Any], dict[str, tuple], dict[str, str]]:
    """(figures, series for plots, {part: why skipped}) of the fidelity section."""
    out: dict[str, Any] = {}
    ser: dict[str, tuple] = {}
    skipped = run_parts('fidelity', (('command', lambda: _command(bag, out, ser)),
                                     ('achieved', lambda: _achieved(bag, params, out, ser)),
                                     ('drift', lambda: _drift(bag, params, out, ser))))
    return out, ser, skipped
