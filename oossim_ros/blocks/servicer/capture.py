"""Capture logic closed around the orbit model: camera → tracker → approach → IK → impedance.

Pure module (numpy + Pinocchio). Per control period T:

1. ``PoseCamera``: the client pose in the bus frame, with optional Gaussian noise (position
   σ_p, rotation vector σ_θ) and a latency of µ steps, seeded.
2. ``PoseTracker``: an α-β filter on SE(3) (pose + twist of the client in the bus frame),
   predicted µ·T ahead to compensate the latency.
3. ``CaptureController``: the commanded gripper pose is the estimated handle pose composed
   with an offset ``o`` (handle frame) that is rate-limited (‖ȯ_lin‖ ≤ v_max,
   ‖ȯ_ang‖ ≤ ω_max) from the start pose to the pre-grasp (d_pre in front of the handle,
   along −z_handle), then to the handle. ``DifferentialIk`` turns it into q_d by damped
   least squares on the gripper frame's Jacobian relative to the bus,
   Δq = Jᵀ(JJᵀ + λ²I)⁻¹·log6(FK(q_d)⁻¹·X_target) + (I − J⁺J)·k_n(q_rest − q_d)·T,
   and ``JointImpedance`` turns q_d into τ. Close when the measured gripper pose
   (encoders) is within (e_p, e_θ) of the estimated handle and the relative twist is small;
   the fingers close; when they reach the handle bar the loop activates the grasp
   constraint (``OrbitSimulator.close_grasp``).
4. After capture: q_d := q (no spring), τ = −(D(q) + Jᵀ·D_x·J)·q̇: the impedance's joint
   damping and a damper D_x on the relative twist J·q̇ of client and bus (J in bus axes).

``run_capture``: the whole scenario (a client tumbling about a non-principal axis), the
figures of docs/servicer.md; ``main()`` prints them:
``.venv/bin/python -m oossim_ros.blocks.servicer.capture``.
"""

from __future__ import annotations

import math
import time
from collections import deque
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from oossim_ros.blocks.rotation import cross
from oossim_ros.blocks.servicer.impedance import FingerServo, JointImpedance
from oossim_ros.blocks.servicer.orbit import OrbitModel, OrbitSimulator, ServicerArm


def toward(pose: pin.SE3, goal: pin.SE3, max_step: float,
           max_angle: float) -> tuple[pin.SE3, bool]:
    """One rate-limited step from ``pose`` to ``goal`` (translation and rotation apart);
    (new pose, goal reached)."""
    d = goal.translation - pose.translation
    n = float(np.linalg.norm(d))
    p = goal.translation.copy() if n <= max_step else pose.translation + d * (max_step / n)
    r = pin.log3(pose.rotation.T @ goal.rotation)
    a = float(np.linalg.norm(r))
    rot = goal.rotation.copy() if a <= max_angle else pose.rotation @ pin.exp3(r * (max_angle / a))
    return pin.SE3(rot, p), n <= max_step and a <= max_angle


def pose_error(a: pin.SE3, b: pin.SE3) -> tuple[float, float]:
    """(distance m, angle rad) between two poses."""
    return (float(np.linalg.norm(a.translation - b.translation)),
            float(np.linalg.norm(pin.log3(a.rotation.T @ b.rotation))))


class PoseCamera:
    """Measured pose every ``period_steps`` control steps: X_meas(k) = X(k − µ)·noise, noise
    Gaussian (σ_p m, σ_θ rad per axis, on the position and as a rotation vector);
    ``None`` between frames and until µ steps have passed."""

    def __init__(self, noise_position: float = 0.0, noise_angle: float = 0.0,
                 latency_steps: int = 0, period_steps: int = 1, seed: int = 0):
        self.noise_position = float(noise_position)
        self.noise_angle = float(noise_angle)
        self.latency_steps = int(latency_steps)
        self.period_steps = int(period_steps)
        self._rng = np.random.default_rng(seed)
        self._fifo: deque[pin.SE3] = deque()
        self._k = 0

    def measure(self, true_pose: pin.SE3) -> pin.SE3 | None:
        self._fifo.append(true_pose.copy())
        if len(self._fifo) <= self.latency_steps:
            return None
        x = self._fifo.popleft()
        self._k += 1
        if (self._k - 1) % self.period_steps:
            return None
        if self.noise_position == 0.0 and self.noise_angle == 0.0:
            return x
        dp = self._rng.normal(0.0, self.noise_position, 3)
        dr = self._rng.normal(0.0, self.noise_angle, 3)
        return pin.SE3(x.rotation @ pin.exp3(dr), x.translation + dp)


class PoseTracker:
    """α-β filter on SE(3): position p, velocity ṗ, rotation R, angular rate ω (all in the
    observer's frame). Every control period T predict p += T·ṗ, R = exp(T·ω)·R; on a
    frame (every T_m) correct with r = (z_p − p, log(z_R·Rᵀ)): p += α·r_p,
    ṗ += β/T_m·r_p (the same for R, ω); β = α²/(2 − α) unless given."""

    def __init__(self, dt: float, frame_period: float | None = None, alpha: float = 0.05,
                 beta: float | None = None):
        self.dt = float(dt)
        self.frame_period = self.dt if frame_period is None else float(frame_period)
        self.alpha = float(alpha)
        self.beta = alpha * alpha / (2.0 - alpha) if beta is None else float(beta)
        self.pose: pin.SE3 | None = None
        self.velocity = np.zeros(3)
        self.angular_velocity = np.zeros(3)

    def update(self, z: pin.SE3 | None) -> None:
        if self.pose is None:
            if z is not None:
                self.pose = z.copy()
            return
        t = self.dt
        p = self.pose.translation + t * self.velocity
        r = pin.exp3(t * self.angular_velocity) @ self.pose.rotation
        if z is not None:
            rp = z.translation - p
            rr = pin.log3(z.rotation @ r.T)
            p = p + self.alpha * rp
            r = pin.exp3(self.alpha * rr) @ r
            g = self.beta / self.frame_period
            self.velocity = self.velocity + g * rp
            self.angular_velocity = self.angular_velocity + g * rr
        self.pose = pin.SE3(r, p)

    def predict(self, horizon: float) -> pin.SE3:
        return pin.SE3(pin.exp3(horizon * self.angular_velocity) @ self.pose.rotation,
                       self.pose.translation + horizon * self.velocity)


class DifferentialIk:
    """Damped least squares on the gripper frame, relative to the bus; one iteration per
    control period, |Δq_i| ≤ q̇_max,i·T, q_d kept ``margin`` inside the joint limits."""

    def __init__(self, arm: ServicerArm, q_rest, *, damping: float = 0.02,
                 null_gain: float = 1.0, margin: float = math.radians(5.0)):
        self.arm = arm
        self.q_rest = np.asarray(q_rest, float)
        self.damping = float(damping)
        self.null_gain = float(null_gain)
        limits = arm.orbit.arm
        self.lower = limits.lower + margin
        self.upper = limits.upper - margin
        self.velocity_limit = limits.velocity_limit

    def step(self, q_d, target: pin.SE3, dt: float) -> np.ndarray:
        """One DLS update of q_d toward the target gripper pose (bus frame)."""
        e = pin.log6(self.arm.tcp_pose(q_d).actInv(target)).vector
        j = self.arm.jacobian(q_d)
        j_pinv = j.T @ np.linalg.inv(j @ j.T + self.damping ** 2 * np.eye(6))
        dq = j_pinv @ e + (np.eye(7) - j_pinv @ j) @ (
            self.null_gain * dt * (self.q_rest - q_d))
        dq = np.clip(dq, -self.velocity_limit * dt, self.velocity_limit * dt)
        return np.clip(q_d + dq, self.lower, self.upper)


@dataclass(frozen=True)
class CaptureParameters:
    """Approach, closure and stabilisation settings (SI units, angles rad)."""

    dt: float = 1e-3
    approach_speed: float = 0.05          # m/s, the offset's rate limit to the pre-grasp
    insert_speed: float = 0.02            # m/s, pre-grasp → handle
    rotation_rate: float = math.radians(3.0)   # rad/s
    pregrasp_distance: float = 0.10       # m in front of the handle (−z_handle)
    pregrasp_tolerance: tuple[float, float] = (0.005, math.radians(1.0))
    grasp_tolerance: tuple[float, float] = (0.003, math.radians(1.0))
    relative_velocity_tolerance: tuple[float, float] = (0.005, math.radians(0.5))
    handle_width: float = 0.03            # m, the bar the fingers close on
    finger_open: float = 0.04             # m half-opening during the approach
    finger_speed: float = 0.05            # m/s closing
    acquire_time: float = 0.5             # s of tracking before the approach starts
    tracker_alpha: float = 0.05
    ik_damping: float = 0.02
    null_gain: float = 1.0
    relative_damping: tuple[float, float] = (200.0, 50.0)   # N·s/m, N·m·s/rad on J·q̇


class ArmTorques:
    """The arm's joint controller: from the plan (q_d, finger target s_d, stabilising or
    not) and the encoders, the 7 joint torques and 2 finger forces. Before the grasp the
    joint impedance τ = K(q_d − q) − D(q)·q̇; after it τ = −(D(q) + Jᵀ·D_x·J)·q̇ (no
    spring, the relative twist J·q̇ damped); the fingers' servo on s_d. On the facility it
    is the LWR's own controller (in the plant, at its 1 kHz); in orbit the loop's."""

    def __init__(self, arm: ServicerArm, impedance: JointImpedance | None = None,
                 relative_damping=(200.0, 50.0), fingers: FingerServo | None = None):
        self.arm = arm
        self.impedance = JointImpedance() if impedance is None else impedance
        self.fingers = FingerServo() if fingers is None else fingers
        self.d_x = np.repeat(np.asarray(relative_damping, float), 3)

    def __call__(self, q, dq, s, ds, q_d, s_d, stabilise: bool) -> np.ndarray:
        if stabilise:
            j = self.arm.jacobian(q, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
            d_q = self.impedance.damping(self.arm.mass_matrix(q))
            tau = self.impedance.limit(-(d_q @ dq + j.T @ (self.d_x * (j @ dq))))
        else:
            tau = self.impedance.torque(q, dq, q_d, self.arm.mass_matrix(q))
        return np.concatenate([tau, self.fingers.force(s, ds, s_d)])


class CaptureController:
    """Phases ``acquire`` → ``approach`` → ``insert`` → ``close`` → ``stabilise``.

    ``plan`` reads only what the servicer measures: the arm and finger encoders and the
    camera's client pose (bus frame); it moves the arm's targets ``q_d``, ``s_d``.
    ``torques`` is the arm's controller (``ArmTorques``) on them; ``update`` both."""

    PHASES = ('acquire', 'approach', 'insert', 'close', 'stabilise')

    def __init__(self, orbit: OrbitModel, q_start, q_rest,
                 params: CaptureParameters = CaptureParameters(), *,
                 impedance: JointImpedance | None = None, latency_steps: int = 0,
                 frame_steps: int = 1):
        self.orbit = orbit
        self.params = params
        self.arm = ServicerArm(orbit)
        self.ik = DifferentialIk(self.arm, q_rest, damping=params.ik_damping,
                                 null_gain=params.null_gain)
        self.joints = ArmTorques(self.arm, impedance, self.params.relative_damping)
        self.impedance = self.joints.impedance
        self.tracker = PoseTracker(params.dt, frame_steps * params.dt, params.tracker_alpha)
        self.latency = latency_steps * params.dt
        self.q_d = np.array(q_start, float)
        self.s_d = params.finger_open
        self.phase = 'acquire'
        self.time = 0.0
        self.phase_times: dict[str, float] = {'acquire': 0.0}
        self.offset: pin.SE3 | None = None
        self.pregrasp = pin.SE3(np.eye(3), np.array([0.0, 0.0, -params.pregrasp_distance]))

    def _enter(self, phase: str) -> None:
        self.phase = phase
        self.phase_times[phase] = self.time

    def handle_estimate(self) -> tuple[pin.SE3, np.ndarray]:
        """Estimated handle pose and twist [v, ω] in the bus frame, latency compensated."""
        client = self.tracker.predict(self.latency)
        handle = client * self.orbit.handle_in_client
        w = self.tracker.angular_velocity
        v = self.tracker.velocity + cross(w, handle.translation - client.translation)
        return handle, np.concatenate([v, w])

    def on_grasped(self) -> None:
        """The gripper reports the bar held: stabilise."""
        self._enter('stabilise')

    def plan(self, q, dq, client_measured: pin.SE3 | None) -> None:
        """One control period: the tracker, the phase logic, q_d and s_d."""
        p = self.params
        self.tracker.update(client_measured)
        if self.phase == 'stabilise':
            self.q_d = np.array(q, float)
        elif self.tracker.pose is not None:
            self._plan(q, dq)
        if self.phase in ('close', 'stabilise'):
            self.s_d = max(p.handle_width / 2, self.s_d - p.finger_speed * p.dt)
        self.time += p.dt

    def torques(self, q, dq, s, ds) -> np.ndarray:
        """The arm's controller on the present targets: 7 torques, 2 finger forces."""
        return self.joints(q, dq, s, ds, self.q_d, self.s_d, self.phase == 'stabilise')

    def update(self, q, dq, s, ds, client_measured: pin.SE3 | None) -> np.ndarray:
        self.plan(q, dq, client_measured)
        return self.torques(q, dq, s, ds)

    def _plan(self, q, dq) -> None:
        p = self.params
        handle, handle_twist = self.handle_estimate()
        if self.phase == 'acquire':
            if self.time - self.phase_times['acquire'] < p.acquire_time:
                return
            self.offset = handle.actInv(self.arm.tcp_pose(self.q_d))
            self._enter('approach')
        if self.phase == 'approach':
            self.offset, reached = toward(self.offset, self.pregrasp, p.approach_speed * p.dt,
                                          p.rotation_rate * p.dt)
            if reached:
                e = pose_error(self.arm.tcp_pose(q), handle * self.pregrasp)
                if e[0] < p.pregrasp_tolerance[0] and e[1] < p.pregrasp_tolerance[1]:
                    self._enter('insert')
        elif self.phase == 'insert':
            self.offset, reached = toward(self.offset, pin.SE3.Identity(),
                                          p.insert_speed * p.dt, p.rotation_rate * p.dt)
            if reached:
                e = pose_error(self.arm.tcp_pose(q), handle)
                rel = self.arm.tcp_twist(q, dq) - handle_twist
                vt, wt = p.relative_velocity_tolerance
                if (e[0] < p.grasp_tolerance[0] and e[1] < p.grasp_tolerance[1]
                        and np.linalg.norm(rel[:3]) < vt and np.linalg.norm(rel[3:]) < wt):
                    self._enter('close')
        self.q_d = self.ik.step(self.q_d, handle * self.offset, p.dt)


@dataclass(frozen=True)
class CaptureScenario:
    """Client tumbling at ``tumble_rate`` about ``tumble_axis`` (world = bus axes at t = 0),
    its COM drifting at ``client_velocity``; the gripper starts ``start_offset`` (handle
    frame) from the pre-grasp point, arm and bus at rest."""

    tumble_rate: float = math.radians(2.0)
    tumble_axis: tuple[float, float, float] = (1.0, 1.0, 0.5)
    client_velocity: tuple[float, float, float] = (0.0, 0.001, 0.0)
    q_grasp: tuple[float, ...] = (0.0, 0.7, 0.0, 1.7, 0.0, 1.0, 0.0)   # nominal grasp
    start_offset: tuple[float, float, float] = (0.45, 0.0, -0.2)      # m, |·| = 0.49
    start_rotation: tuple[float, float, float] = (0.0, math.radians(20.0), 0.0)
    after_capture: float = 5.0            # s simulated after the grasp
    max_time: float = 40.0
    noise_position: float = 0.0
    noise_angle: float = 0.0
    latency_steps: int = 0
    frame_steps: int = 1                  # camera frame period in control steps
    seed: int = 0


@dataclass
class CaptureResult:
    captured: bool
    capture_time: float                   # s, constraint activation
    phase_times: dict
    misalignment: np.ndarray              # log6(handle⁻¹·tcp) at closure [m, rad]
    peak_force: float                     # N, max ‖f_c‖ after capture
    peak_torque: float                    # N·m, max ‖τ_c‖ after capture
    constraint_error: float               # max ‖log6 error‖ of the lock after capture
    relative_rate_capture: float          # rad/s, ‖ω_client − ω_bus‖ at capture
    relative_rate_after: float            # rad/s, the same at capture + after
    settle_time: float                    # s after capture until it stays < 0.1 °/s
    kinetic_energy: tuple[float, float]   # J, at capture and at capture + after
    linear_drift: float                   # N·s, max ‖p(t) − p(0)‖
    angular_drift: float                  # N·m·s, max ‖L_G(t) − L_G(0)‖
    origin_drift: float                   # N·m·s, the same for L_O (world origin)
    linear_momentum: float                # ‖p(0)‖
    angular_momentum: float               # ‖L_G(0)‖
    max_torque_ratio: float               # max |τ_i|/τ_max,i applied
    max_demand_ratio: float               # the same for the unclipped demand
    max_velocity_ratio: float             # max |q̇_i|/q̇_max,i
    steps: int
    wall_time: float
    series: dict = field(default_factory=dict)


def start_state(orbit: OrbitModel, scenario: CaptureScenario, params: CaptureParameters):
    """(q0, v0, q_start): the client placed so that its handle is at the nominal grasp
    pose at t = 0, the arm at the IK solution of the start pose."""
    arm = ServicerArm(orbit)
    ik = DifferentialIk(arm, scenario.q_grasp, damping=1e-3)
    tcp_grasp = arm.tcp_pose(np.asarray(scenario.q_grasp))
    client = tcp_grasp * orbit.handle_in_client.inverse()
    pregrasp = pin.SE3(np.eye(3), np.array([0.0, 0.0, -params.pregrasp_distance]))
    start = tcp_grasp * pregrasp * pin.SE3(pin.exp3(np.asarray(scenario.start_rotation)),
                                           np.asarray(scenario.start_offset, float))
    q_start = np.array(scenario.q_grasp, float)
    for _ in range(2000):
        q_start = ik.step(q_start, start, 0.02)
    if max(pose_error(arm.tcp_pose(q_start), start)) > 1e-6:
        raise ValueError('start pose out of reach')
    s = np.full(2, params.finger_open)
    q0 = orbit.configuration(pin.SE3.Identity(), q_start, s, client)
    axis = np.asarray(scenario.tumble_axis, float)
    omega = scenario.tumble_rate * axis / np.linalg.norm(axis)
    v0 = orbit.velocity(q0, client_twist=np.concatenate([scenario.client_velocity, omega]))
    return q0, v0, q_start


def run_capture(scenario: CaptureScenario = CaptureScenario(),
                params: CaptureParameters = CaptureParameters(),
                orbit: OrbitModel | None = None, record_every: int = 10,
                simulator=OrbitSimulator, start=None,
                impedance: JointImpedance | None = None, substeps: int = 1) -> CaptureResult:
    """Simulate the capture; the loop, not the controller, decides physically whether the
    closing fingers catch the bar (true pose within 10 mm / 5° when they reach it).
    Momentum and the series are sampled every ``record_every`` steps. ``simulator``:
    ``OrbitSimulator`` or a factory of another world of its interface (same call).
    ``start``: (q0, v0) of a given start (the arm's q_d starts at its q; default
    ``start_state``); ``scenario.q_grasp`` is the IK's rest posture. ``substeps``: the
    arm's controller (``ArmTorques``) and the simulator run that many steps per control
    period ``params.dt`` (the plan); ``record_every`` counts their steps."""
    orbit = OrbitModel() if orbit is None else orbit
    if start is None:
        q0, v0, q_start = start_state(orbit, scenario, params)
    else:
        q0, v0 = (np.asarray(x, float) for x in start)
        q_start = q0[orbit.arm_q]
    sim = simulator(orbit, q0, v0, dt=params.dt / substeps)
    ctl = CaptureController(orbit, q_start, scenario.q_grasp, params, impedance=impedance,
                            latency_steps=scenario.latency_steps,
                            frame_steps=scenario.frame_steps)
    camera = PoseCamera(scenario.noise_position, scenario.noise_angle,
                        scenario.latency_steps, scenario.frame_steps, scenario.seed)
    m0 = sim.momentum()
    arm = orbit.arm
    tau_lim, vel_lim = arm.torque_limit, arm.velocity_limit
    series = {k: [] for k in ('t', 'phase', 'p', 'L', 'relative_rate', 'tau', 'force',
                              'bus', 'client', 'q', 'v')}
    lin_drift = ang_drift = origin_drift = tau_ratio = demand_ratio = vel_ratio = 0.0
    peak_f = peak_t = lock_error = 0.0
    energy = [math.nan, math.nan]
    capture_time = math.nan
    rel_after = rel_capture = math.nan
    half = params.handle_width / 2
    model, data = orbit.model, sim.data
    t0 = time.perf_counter()
    k = 0
    while sim.time < scenario.max_time:
        q, v = sim.q, sim.v
        if k % substeps == 0:
            client_in_bus = orbit.bus_pose(q).actInv(orbit.client_pose(q))
            ctl.plan(q[orbit.arm_q], v[orbit.arm_v], camera.measure(client_in_bus))
        u = ctl.torques(q[orbit.arm_q], v[orbit.arm_v], q[orbit.finger_q], v[orbit.finger_v])
        tau_ratio = max(tau_ratio, float(np.max(np.abs(u[:7]) / tau_lim)))
        demand_ratio = max(demand_ratio, float(np.max(np.abs(ctl.impedance.demand) / tau_lim)))
        vel_ratio = max(vel_ratio, float(np.max(np.abs(v[orbit.arm_v]) / vel_lim)))
        if not sim.grasped and ctl.phase == 'close' and np.all(q[orbit.finger_q] < half + 5e-4):
            pin.framesForwardKinematics(model, data, q)
            e = pose_error(data.oMf[orbit.tcp_frame], data.oMf[orbit.handle_frame])
            if e[0] > 0.01 or e[1] > math.radians(5.0):
                break                                        # the fingers missed the bar
            sim.close_grasp()
            ctl.on_grasped()
            capture_time = sim.time
            energy[0] = sim.kinetic_energy()
            w_bus, w_client = orbit.body_angular_velocities(q, v)
            rel_capture = float(np.linalg.norm(w_client - w_bus))
        sim.step(u)
        k += 1
        if sim.grasped:
            f = sim.constraint_wrench
            peak_f = max(peak_f, float(np.linalg.norm(f[:3])))
            peak_t = max(peak_t, float(np.linalg.norm(f[3:])))
            lock_error = max(lock_error, float(np.linalg.norm(sim.constraint_error)))
        if k % record_every == 0:
            mom = sim.momentum()
            lin_drift = max(lin_drift, float(np.linalg.norm(mom.linear - m0.linear)))
            ang_drift = max(ang_drift, float(np.linalg.norm(mom.angular - m0.angular)))
            origin_drift = max(origin_drift, float(np.linalg.norm(
                mom.angular_origin - m0.angular_origin)))
            w_bus, w_client = orbit.body_angular_velocities(sim.q, sim.v)
            series['t'].append(sim.time)
            series['phase'].append(CaptureController.PHASES.index(ctl.phase))
            series['p'].append(mom.linear)
            series['L'].append(mom.angular)
            series['relative_rate'].append(float(np.linalg.norm(w_client - w_bus)))
            series['tau'].append(u[:7].copy())
            series['force'].append(sim.constraint_wrench.copy() if sim.grasped else np.zeros(6))
            series['bus'].append(sim.q[orbit.bus_q].copy())          # xyz, quaternion xyzw
            series['client'].append(sim.q[orbit.client_q].copy())
            series['q'].append(sim.q.copy())
            series['v'].append(sim.v.copy())
        if sim.grasped and sim.time >= capture_time + scenario.after_capture - 1e-9:
            w_bus, w_client = orbit.body_angular_velocities(sim.q, sim.v)
            rel_after = float(np.linalg.norm(w_client - w_bus))
            energy[1] = sim.kinetic_energy()
            break
    series = {key: np.array(val) for key, val in series.items()}
    above = np.flatnonzero(series['relative_rate'] >= math.radians(0.1))
    settle = (series['t'][above[-1]] - capture_time if above.size and sim.grasped
              else math.nan)
    return CaptureResult(
        captured=sim.grasped, capture_time=capture_time, phase_times=dict(ctl.phase_times),
        misalignment=(np.full(6, np.nan) if sim.grasp_misalignment is None
                      else sim.grasp_misalignment),
        peak_force=peak_f, peak_torque=peak_t, constraint_error=lock_error,
        relative_rate_capture=rel_capture, relative_rate_after=rel_after, settle_time=settle,
        kinetic_energy=(energy[0], energy[1]),
        linear_drift=lin_drift, angular_drift=ang_drift, origin_drift=origin_drift,
        linear_momentum=float(np.linalg.norm(m0.linear)),
        angular_momentum=float(np.linalg.norm(m0.angular)),
        max_torque_ratio=tau_ratio, max_demand_ratio=demand_ratio, max_velocity_ratio=vel_ratio,
        steps=k, wall_time=time.perf_counter() - t0, series=series)


NOISY_CAMERA = CaptureScenario(noise_position=5e-4, noise_angle=math.radians(0.1),
                               latency_steps=60, frame_steps=40, seed=1)
NOISY_CAMERA_PARAMETERS = CaptureParameters(tracker_alpha=0.3)


def main() -> None:
    """The figures of docs/servicer.md, for the ideal and a noisy, late camera."""
    deg = math.degrees
    for name, scenario, params in (
            ('ideal camera (1 kHz, exact, no latency)', CaptureScenario(), CaptureParameters()),
            ('camera 25 Hz, 60 ms latency, noise 0.5 mm / 0.1 deg', NOISY_CAMERA,
             NOISY_CAMERA_PARAMETERS)):
        r = run_capture(scenario, params)
        print(f'--- {name}')
        print(f'captured {r.captured} at t = {r.capture_time:.3f} s; phases from '
              + ', '.join(f'{k} {v:.3f}' for k, v in r.phase_times.items()) + ' s')
        print(f'misalignment at closure {1e3 * np.linalg.norm(r.misalignment[:3]):.2f} mm, '
              f'{deg(np.linalg.norm(r.misalignment[3:])):.3f} deg; lock error after '
              f'{r.constraint_error:.1e}')
        print(f'peak constraint force {r.peak_force:.2f} N, torque {r.peak_torque:.2f} N·m')
        print(f'relative rate {deg(r.relative_rate_capture):.3f} deg/s at capture, '
              f'{deg(r.relative_rate_after):.1e} deg/s at capture + '
              f'{scenario.after_capture:.0f} s, < 0.1 deg/s from capture + '
              f'{r.settle_time:.2f} s')
        print(f'kinetic energy {1e3 * r.kinetic_energy[0]:.3f} mJ at capture, '
              f'{1e3 * r.kinetic_energy[1]:.3f} mJ at capture + {scenario.after_capture:.0f} s')
        print(f'momentum drift (max over the run): |Δp| {r.linear_drift:.1e} N·s of '
              f'{r.linear_momentum:.3f} ({r.linear_drift / r.linear_momentum:.1e}), '
              f'|ΔL_G| {r.angular_drift:.1e} N·m·s of {r.angular_momentum:.3f} '
              f'({r.angular_drift / r.angular_momentum:.1e}), |ΔL_O| {r.origin_drift:.1e}')
        print(f'max |τ|/τ_max {r.max_torque_ratio:.3f} (demand {r.max_demand_ratio:.3f}), '
              f'max |q̇|/q̇_max {r.max_velocity_ratio:.3f}')
        print(f'{r.steps} steps of {1e3 * CaptureParameters().dt:.0f} ms in '
              f'{r.wall_time:.1f} s wall')


if __name__ == '__main__':
    main()
