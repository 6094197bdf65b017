"""The capture of a client by the servicer: momentum, capture event, post-capture rate,
facility vs orbit pose error, as pure functions on time series.

The input is one dict of arrays, one row per sample (what a facility bag gives per step k,
stamp k·T, and what :class:`RecordingSimulator` records from the orbit reference):

==================  ======  =====================================================
key                 shape   meaning
==================  ======  =====================================================
``t``               (N,)    s
``bus_position``    (N, 3)  m, the bus COM (= its frame origin), world
``bus_quaternion``  (N, 4)  w x y z, bus frame → world
``bus_twist``       (N, 6)  [v_COM, ω] of the bus, world axes (m/s, rad/s)
``client_*``        as bus  the client body (frame origin = COM)
``joint_q``         (N, 9)  arm joints 1..7 (rad), fingers 1, 2 (m)
``joint_dq``        (N, 9)  their rates
``grasped``         (N,)    optional: the grasp flag (gripper reports the bar held)
``wrench``          (N, 6)  optional: grasp wrench [f, τ] (N, N·m), e.g. the grasp
                            constraint's or the wrist FT sensor's; or ``force`` (N, 3)
==================  ======  =====================================================

Sample k's ``grasped`` and ``wrench`` belong to the step that starts at t(k) (the state of
sample k is the one the grasp closed on). Mapping to Pinocchio's free-flyers: q = [x y z,
qx qy qz qw] (quaternion reordered), v = [Rᵀ·v, Rᵀ·ω] (local frame), by
``OrbitModel.configuration``/``velocity``.

Figures: :func:`momentum_series` (p, L_G about the system COM and L_O about the world
origin, world axes, ``pin.computeCentroidalMomentum``), :func:`momentum_drift`,
:func:`capture_event`, :func:`post_capture`, :func:`pose_error`, and
:func:`analyze_capture` collecting them. Pure (numpy + Pinocchio, no ROS imports); the bag
→ series adapter comes with the facility capture scenario. docs/servicer.md#capture-analysis
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from oossim_ros.blocks.servicer.orbit import OrbitModel, OrbitSimulator

STATE_KEYS = ('t', 'bus_position', 'bus_quaternion', 'bus_twist', 'client_position',
              'client_quaternion', 'client_twist', 'joint_q', 'joint_dq')
STABLE_RATE = math.radians(0.1)       # rad/s, "stabilised": relative rate below this
MOMENTUM_BOUND = 0.02                 # relative drift allowed on the facility (the issue)
DISTANCE_TOLERANCE = 0.01             # m, gripper–handle distance for a capture (no flag)
ANGLE_TOLERANCE = math.radians(5.0)   # rad, the same for the attitude
VELOCITY_TOLERANCE = (0.01, math.radians(1.0))   # m/s, rad/s relative gripper–handle twist
FINGER_MARGIN = 5e-4                  # m, fingers "on the bar" within this of half its width
FORCE_WINDOW = (-0.5, 2.0)            # s around the capture for the peak force
AFTER_CAPTURE = 5.0                   # s, the post-capture figure's horizon


# --- the orbit reference as a recorded series ------------------------------------------------
def _quat_wxyz(r: np.ndarray) -> np.ndarray:
    x, y, z, w = pin.Quaternion(r).coeffs()
    return np.array([w, x, y, z])


def state_sample(orbit: OrbitModel, q, v) -> dict:
    """One sample of the series from Pinocchio (q, v)."""
    out = {}
    for name, sl_q, sl_v in (('bus', orbit.bus_q, orbit.bus_v),
                             ('client', orbit.client_q, orbit.client_v)):
        m = pin.XYZQUATToSE3(q[sl_q])
        r = m.rotation
        out[f'{name}_position'] = m.translation.copy()
        out[f'{name}_quaternion'] = _quat_wxyz(r)
        out[f'{name}_twist'] = np.concatenate([r @ v[sl_v][:3], r @ v[sl_v][3:]])
    out['joint_q'] = np.concatenate([q[orbit.arm_q], q[orbit.finger_q]])
    out['joint_dq'] = np.concatenate([v[orbit.arm_v], v[orbit.finger_v]])
    return out


class RecordingSimulator(OrbitSimulator):
    """``OrbitSimulator`` recording the series above at every control step (the initial
    state and the state after each step); pass ``simulator=RecordingSimulator`` to
    ``run_capture`` and read :meth:`series`. ``grasped`` and ``wrench`` of a sample are those
    of the step that starts from it (the constraint's wrench at its first RK4 stage)."""

    def __init__(self, orbit, q0, v0, **kwargs):
        super().__init__(orbit, q0, v0, **kwargs)
        self._rows: list[dict] = []
        self._record()

    def _record(self) -> None:
        row = state_sample(self.orbit, self.q, self.v)
        row['t'] = self.time
        row['grasped'] = self.grasped
        row['wrench'] = self.constraint_wrench.copy() if self.grasped else np.zeros(6)
        self._rows.append(row)

    def step(self, tau_actuated) -> None:
        last = self._rows[-1]
        last['grasped'] = self.grasped             # close_grasp() may have run since
        super().step(tau_actuated)
        last['wrench'] = self.constraint_wrench.copy() if self.grasped else np.zeros(6)
        self._record()

    def series(self) -> dict:
        return {k: np.array([row[k] for row in self._rows]) for k in self._rows[0]}


class _Recorder:
    """A ``simulator=`` factory keeping the simulator it made."""

    def __init__(self):
        self.sim: RecordingSimulator | None = None

    def __call__(self, orbit, q0, v0, **kwargs):
        self.sim = RecordingSimulator(orbit, q0, v0, **kwargs)
        return self.sim


def record_capture(scenario=None, params=None, orbit: OrbitModel | None = None,
                   record_every: int = 10):
    """``run_capture`` with the series recorded: (CaptureResult, series)."""
    from oossim_ros.blocks.servicer import capture as servicer_capture
    scenario = servicer_capture.CaptureScenario() if scenario is None else scenario
    params = servicer_capture.CaptureParameters() if params is None else params
    recorder = _Recorder()
    result = servicer_capture.run_capture(scenario, params, orbit, record_every=record_every,
                                          simulator=recorder)
    return result, recorder.sim.series()


# --- state → Pinocchio --------------------------------------------------------------------
def _xyzquat(position, quat_wxyz) -> np.ndarray:
    qn = np.asarray(quat_wxyz, float)
    qn = qn / np.linalg.norm(qn)
    return np.concatenate([position, qn[1:], qn[:1]])


def pinocchio_state(orbit: OrbitModel, series: dict, k: int) -> tuple[np.ndarray, np.ndarray]:
    """(q, v) of ``orbit.model`` at sample k."""
    q = pin.neutral(orbit.model)
    q[orbit.bus_q] = _xyzquat(series['bus_position'][k], series['bus_quaternion'][k])
    q[orbit.client_q] = _xyzquat(series['client_position'][k], series['client_quaternion'][k])
    jq, jdq = series['joint_q'][k], series['joint_dq'][k]
    q[orbit.arm_q], q[orbit.finger_q] = jq[:7], jq[7:9]
    v = orbit.velocity(q, series['bus_twist'][k], jdq[:7], jdq[7:9], series['client_twist'][k])
    return q, v


def momentum_series(orbit: OrbitModel, series: dict) -> dict:
    """p (N·s), L_G about the system COM and L_O about the world origin (N·m·s), the COM c
    (m), all (N, 3) in world axes, of bus + arm + client."""
    data = orbit.model.createData()
    n = len(series['t'])
    p, lg, com = np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3))
    for k in range(n):
        q, v = pinocchio_state(orbit, series, k)
        m = orbit.momentum(data, q, v)
        p[k], lg[k], com[k] = m.linear, m.angular, m.com
    return {'p': p, 'L': lg, 'L_origin': lg + np.cross(com, p), 'com': com}


# --- figures --------------------------------------------------------------------------------
def _drift(x: np.ndarray, ref: np.ndarray, scale: float) -> tuple[float, float]:
    d = float(np.max(np.linalg.norm(x - ref, axis=1))) if len(x) else math.nan
    return d, (d / scale if scale > 0 else math.nan)


def momentum_drift(p, L, t=None, t_capture: float | None = None,
                   window: float = AFTER_CAPTURE, L_origin=None) -> dict:
    """Max ‖p(t) − p₀‖ and ‖L(t) − L₀‖ over the run, absolute and relative to ‖p₀‖, ‖L₀‖;
    with ``t``/``t_capture``: the same over [t_c, t_c + window] against the values at the
    capture sample (still relative to ‖p₀‖, ‖L₀‖): the drift through the grasp."""
    p, L = np.asarray(p, float), np.asarray(L, float)
    p0, l0 = float(np.linalg.norm(p[0])), float(np.linalg.norm(L[0]))
    out = {'p0': p0, 'L0': l0}
    out['linear'], out['linear_relative'] = _drift(p, p[0], p0)
    out['angular'], out['angular_relative'] = _drift(L, L[0], l0)
    if L_origin is not None:
        lo = np.asarray(L_origin, float)
        out['L_origin0'] = float(np.linalg.norm(lo[0]))
        out['origin'], out['origin_relative'] = _drift(lo, lo[0], out['L_origin0'])
    if t is not None and t_capture is not None and not math.isnan(t_capture):
        t = np.asarray(t, float)
        sel = np.flatnonzero((t >= t_capture - 1e-9) & (t <= t_capture + window + 1e-9))
        if sel.size:
            i = sel[0]
            out['window'] = (float(t[sel[0]]), float(t[sel[-1]]))
            out['linear_window'], out['linear_window_relative'] = _drift(p[sel], p[i], p0)
            out['angular_window'], out['angular_window_relative'] = _drift(L[sel], L[i], l0)
    rel = [out.get('linear_relative', math.nan), out.get('angular_relative', math.nan)]
    out['within_bound'] = bool(max(rel) < MOMENTUM_BOUND)
    return out


def grasp_kinematics(orbit: OrbitModel, series: dict) -> dict:
    """Gripper (``gripper_tcp``) relative to the handle per sample: distance (m), angle (rad),
    and the relative twist [v_tcp − v_handle, ω_tcp − ω_handle] of the two frames' origins
    (world axes)."""
    model, data = orbit.model, orbit.model.createData()
    n = len(series['t'])
    dist, ang, rel = np.zeros(n), np.zeros(n), np.zeros((n, 6))
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    for k in range(n):
        q, v = pinocchio_state(orbit, series, k)
        pin.forwardKinematics(model, data, q, v)
        pin.updateFramePlacements(model, data)
        a, b = data.oMf[orbit.tcp_frame], data.oMf[orbit.handle_frame]
        dist[k] = np.linalg.norm(a.translation - b.translation)
        ang[k] = np.linalg.norm(pin.log3(a.rotation.T @ b.rotation))
        rel[k] = (pin.getFrameVelocity(model, data, orbit.tcp_frame, lwa).vector
                  - pin.getFrameVelocity(model, data, orbit.handle_frame, lwa).vector)
    return {'distance': dist, 'angle': ang, 'relative_twist': rel}


def _force(series: dict) -> np.ndarray | None:
    if 'wrench' in series:
        return np.asarray(series['wrench'], float)[:, :3]
    if 'force' in series:
        return np.asarray(series['force'], float)
    return None


def capture_event(series: dict, orbit: OrbitModel | None = None, *,
                  source: str = 'auto', distance_tolerance: float = DISTANCE_TOLERANCE,
                  angle_tolerance: float = ANGLE_TOLERANCE,
                  velocity_tolerance=VELOCITY_TOLERANCE, handle_width: float = 0.03,
                  force_window=FORCE_WINDOW) -> dict:
    """The capture: its time and the criterion (``source``): 'flag', the first sample with
    ``grasped``; or 'distance' (needs ``orbit``), the first sample where the gripper is
    within (distance, angle) tolerance of the handle, the relative twist below
    ``velocity_tolerance`` and, if the series has finger positions, both fingers within
    ``FINGER_MARGIN`` of the bar (half ``handle_width``). 'auto': the flag if present.
    Figures at that sample: the gripper–handle relative linear and angular velocity (with
    ``orbit``), the bodies' relative angular rate ‖ω_c − ω_b‖; the peak ‖f‖ in
    t_c + ``force_window`` and its time if a force series is given."""
    t = np.asarray(series['t'], float)
    if source == 'auto':
        source = 'flag' if 'grasped' in series else 'distance'
    kin = grasp_kinematics(orbit, series) if orbit is not None else None
    if source == 'flag':
        hits = np.flatnonzero(np.asarray(series['grasped'], bool))
    elif source == 'distance':
        if kin is None:
            raise ValueError("capture_event: source 'distance' needs the orbit model")
        rel = kin['relative_twist']
        ok = ((kin['distance'] < distance_tolerance) & (kin['angle'] < angle_tolerance)
              & (np.linalg.norm(rel[:, :3], axis=1) < velocity_tolerance[0])
              & (np.linalg.norm(rel[:, 3:], axis=1) < velocity_tolerance[1]))
        jq = np.asarray(series['joint_q'], float)
        if jq.shape[1] >= 9:
            ok &= np.all(jq[:, 7:9] < handle_width / 2 + FINGER_MARGIN, axis=1)
        hits = np.flatnonzero(ok)
    else:
        raise ValueError(f'capture_event: unknown source {source!r}')
    out = {'source': source, 'captured': bool(hits.size)}
    if not hits.size:
        out['time'] = math.nan
        return out
    i = int(hits[0])
    out['index'], out['time'] = i, float(t[i])
    w = (np.asarray(series['client_twist'], float)[i, 3:]
         - np.asarray(series['bus_twist'], float)[i, 3:])
    out['body_relative_rate'] = float(np.linalg.norm(w))
    if kin is not None:
        out['distance'] = float(kin['distance'][i])
        out['angle'] = float(kin['angle'][i])
        out['relative_linear_velocity'] = float(np.linalg.norm(kin['relative_twist'][i, :3]))
        out['relative_angular_velocity'] = float(np.linalg.norm(kin['relative_twist'][i, 3:]))
    f = _force(series)
    if f is not None:
        sel = np.flatnonzero((t >= t[i] + force_window[0] - 1e-9)
                             & (t <= t[i] + force_window[1] + 1e-9))
        fn = np.linalg.norm(f[sel], axis=1)
        j = int(np.argmax(fn))
        out['peak_force'], out['peak_force_time'] = float(fn[j]), float(t[sel[j]])
        if 'wrench' in series:
            out['peak_torque'] = float(np.max(np.linalg.norm(
                np.asarray(series['wrench'], float)[sel, 3:], axis=1)))
    return out


def relative_rate(series: dict) -> np.ndarray:
    """‖ω_client − ω_bus‖ (rad/s) per sample."""
    return np.linalg.norm(np.asarray(series['client_twist'], float)[:, 3:]
                          - np.asarray(series['bus_twist'], float)[:, 3:], axis=1)


def post_capture(series: dict, t_capture: float, window: float = AFTER_CAPTURE,
                 threshold: float = STABLE_RATE) -> dict:
    """Relative angular rate of the two bodies over [t_c, t_c + window]: the series, the
    value at t_c (first sample ≥) and at t_c + window (last sample ≤, within one sample),
    its max, and ``settle_time``: the time after t_c from which it stays < ``threshold``
    (0.1 °/s) to the end of the window (NaN if it does not; 0 if always below)."""
    t = np.asarray(series['t'], float)
    rate = relative_rate(series)
    sel = np.flatnonzero((t >= t_capture - 1e-9) & (t <= t_capture + window + 1e-9))
    out = {'t': t[sel] - t_capture, 'relative_rate': rate[sel], 'window': float(window),
           'threshold': float(threshold)}
    if not sel.size:
        return out | {'at_capture': math.nan, 'at_end': math.nan, 'settle_time': math.nan}
    r = rate[sel]
    above = np.flatnonzero(r >= threshold)
    if not above.size:
        settle = 0.0
    elif above[-1] == r.size - 1:
        settle = math.nan
    else:
        settle = float(t[sel[above[-1] + 1]] - t_capture)
    out.update(at_capture=float(r[0]), at_end=float(r[-1]), end_time=float(t[sel[-1]] - t_capture),
               max=float(np.max(r)), settle_time=settle, stabilised=not math.isnan(settle))
    return out


def _angle(qa: np.ndarray, qb: np.ndarray) -> np.ndarray:
    """Rotation angle (rad) between two quaternion series (w x y z)."""
    qa = qa / np.linalg.norm(qa, axis=1, keepdims=True)
    qb = qb / np.linalg.norm(qb, axis=1, keepdims=True)
    w = np.sum(qa * qb, axis=1)                         # scalar part of qa⁻¹ ⊗ qb
    vec = (qa[:, :1] * qb[:, 1:] - qb[:, :1] * qa[:, 1:]
           - np.cross(qa[:, 1:], qb[:, 1:]))               # its vector part
    return 2.0 * np.arctan2(np.linalg.norm(vec, axis=1), np.abs(w))


def pose_error(series_a: dict, series_b: dict) -> dict:
    """Per-sample errors of both bases between two runs on their common sample times
    (stamps equal to the ns): position (mm), attitude (deg), linear (mm/s) and angular
    (deg/s) velocity, for ``bus`` and ``client``; with their maxima."""
    ta = np.round(np.asarray(series_a['t'], float) * 1e9).astype(np.int64)
    tb = np.round(np.asarray(series_b['t'], float) * 1e9).astype(np.int64)
    common, ia, ib = np.intersect1d(ta, tb, assume_unique=False, return_indices=True)
    out = {'t': common / 1e9, 'samples': int(common.size)}
    for body in ('bus', 'client'):
        pa = np.asarray(series_a[f'{body}_position'], float)[ia]
        pb = np.asarray(series_b[f'{body}_position'], float)[ib]
        qa = np.asarray(series_a[f'{body}_quaternion'], float)[ia]
        qb = np.asarray(series_b[f'{body}_quaternion'], float)[ib]
        wa = np.asarray(series_a[f'{body}_twist'], float)[ia]
        wb = np.asarray(series_b[f'{body}_twist'], float)[ib]
        e = {'position_mm': 1e3 * np.linalg.norm(pa - pb, axis=1),
             'attitude_deg': np.degrees(_angle(qa, qb)),
             'velocity_mm_s': 1e3 * np.linalg.norm(wa[:, :3] - wb[:, :3], axis=1),
             'rate_deg_s': np.degrees(np.linalg.norm(wa[:, 3:] - wb[:, 3:], axis=1))}
        out[body] = e
        out[f'{body}_max'] = {k: (float(np.max(v)) if v.size else math.nan)
                              for k, v in e.items()}
    return out


def analyze_capture(orbit: OrbitModel, series: dict, reference: dict | None = None, *,
                    window: float = AFTER_CAPTURE, source: str = 'auto') -> dict:
    """All the figures of a capture series: momentum (series and drift, over the run and
    in ``window`` after capture), the capture event, the post-capture relative rate, and
    with a ``reference`` series (the orbit run of the same start) the pose errors."""
    mom = momentum_series(orbit, series)
    event = capture_event(series, orbit, source=source)
    tc = event['time']
    out = {'samples': len(series['t']), 'duration': float(series['t'][-1] - series['t'][0]),
           'momentum': mom,
           'momentum_drift': momentum_drift(mom['p'], mom['L'], series['t'], tc, window,
                                            L_origin=mom['L_origin']),
           'capture': event}
    out['post_capture'] = (post_capture(series, tc, window) if event['captured'] else None)
    if reference is not None:
        out['pose_error'] = pose_error(series, reference)
    return out
