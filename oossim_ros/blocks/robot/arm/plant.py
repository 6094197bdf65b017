"""Industrial-arm robot plant: KR-120-class 6R arm + DC-motor servos + mock-up, two back-ends.

Pure module (numpy + pinocchio + mujoco, no ROS). Same ``Plant`` interface and
conventions as ``CarrierPlant``: world z up; S = FT sensor origin (fixed to the mock-up,
the box hangs below it, top face centre at S); twists [v_S, ω] in world axes.
One control period T (``step``): the set-point of S integrates the held command
(p_d += v·T, R_d = exp([ω]·T)·R_d) → damped-least-squares IK on the joint target q_t,
Δq = Jsᵀ(Js·Jsᵀ + λ²I)⁻¹·e (joint limits, speed scaling, no wind-up: ``limit_events``) →
latency FIFO (``latency_periods``) → DC-motor joint servos at h = T/substeps
(``dc_motor``) → semi-implicit Euler physics: ``mujoco`` (MJCF, wall contact) or
``pinocchio`` (ABA, penalty contact). Outputs: the state at the end of the period;
``flange_wrench`` is the wrench the mock-up exerts on the flange (sensor axes, about S).
Model in full: docs/physics.md#arm-plant
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import mujoco
import numpy as np
import pinocchio as pin

from oossim_ros.blocks import rotation
from oossim_ros.blocks.robot.arm.description import GRAVITY, ArmDescription
from oossim_ros.blocks.robot.arm.dc_motor import DCMotorBank, MotorParams, design_gains, kr120_motor_params
from oossim_ros.blocks.robot.latency import LatencyFifo
from oossim_ros.blocks.robot.mujoco_mockup import FACE_CONTACTS, MujocoMockup
from oossim_ros.blocks.robot.plant import (Plant, PlantOutputs, as_twist, as_vector, mockup_payload,
                                          twist_floats)
from oossim_ros.config.blocks import ArmConfig

CONTACT_IMPEDANCE = 1e-4         # constant solimp d of the MuJoCo wall contact (see below)
ANGULAR_SCALE = 1.0              # m, angular rows of the IK Jacobian/error
LIMIT_KEYS = ('workspace', 'joint_position', 'joint_velocity', 'singularity')


def _given(value: Sequence[float] | None, default: np.ndarray) -> np.ndarray:
    """A config's optional vector, or ``default`` (the model's) for None."""
    return default if value is None else np.asarray(value, dtype=float)


def _exp_so3(w: np.ndarray) -> np.ndarray:
    return pin.exp3(np.asarray(w, float))


# --- physics back-ends -----------------------------------------------------------------------
class _Physics:
    """Common state of a back-end: joint positions/velocities and the output pass."""

    q: np.ndarray
    v: np.ndarray

    def set_state(self, q: np.ndarray, v: np.ndarray) -> None: ...
    def integrate(self, tau: np.ndarray, h: float) -> None: ...
    def forward(self, tau: np.ndarray) -> None: ...


class _MujocoPhysics(MujocoMockup, _Physics):
    """Outputs and wall calibration: ``mujoco_mockup``."""

    def __init__(self, desc: ArmDescription, h: float, armature: np.ndarray, wall_x: float,
                 wall_on: bool, stiffness: float, damping: float):
        xml = desc.mjcf(timestep=h, armature=armature, wall_x=wall_x, wall_on=wall_on,
                        solimp=CONTACT_IMPEDANCE)
        self.model = mujoco.MjModel.from_xml_string(xml)
        self.data = mujoco.MjData(self.model)
        self._bind_mockup(CONTACT_IMPEDANCE)
        self.set_contact(stiffness, damping)

    @property
    def q(self) -> np.ndarray:
        return self.data.qpos

    @property
    def v(self) -> np.ndarray:
        return self.data.qvel

    def set_state(self, q, v) -> None:
        self.data.qpos[:] = q
        self.data.qvel[:] = v
        self.data.qfrc_applied[:] = 0.0

    def integrate(self, tau, h) -> None:
        self.data.qfrc_applied[:] = tau
        mujoco.mj_step(self.model, self.data)

    def forward(self, tau) -> None:
        self.data.qfrc_applied[:] = tau
        mujoco.mj_forward(self.model, self.data)

    def set_external_wrench(self, w: np.ndarray) -> None:
        self.data.xfrc_applied[self._body] = w


class _PinocchioPhysics(_Physics):
    def __init__(self, desc: ArmDescription, armature: np.ndarray, wall_x: float,
                 wall_on: bool, stiffness: float, damping: float):
        self.model = pin.buildModelFromXML(desc.urdf())
        self.model.armature[:] = armature
        self.data = self.model.createData()
        self._fid = self.model.getFrameId('ft_sensor')
        self._jid = self.model.getJointId(desc.joints[-1].name)
        self._fext = pin.StdVec_Force()
        self._fext.extend([pin.Force.Zero() for _ in range(self.model.njoints)])
        self._corners = desc.box_corners()
        self.payload = desc.payload
        self.wall_x, self.wall_on = wall_x, wall_on
        self.set_contact(stiffness, damping)
        self.q = np.zeros(self.model.nq)
        self.v = np.zeros(self.model.nv)
        self._ext = np.zeros(6)
        self._a = np.zeros(self.model.nv)
        self._contacts: list[tuple[np.ndarray, float, float]] = []   # (point, force, depth)
        self._contact_force = np.zeros(3)
        self._contact_torque_com = np.zeros(3)

    def set_contact(self, stiffness: float, damping: float) -> None:
        self.k_corner = stiffness / FACE_CONTACTS
        self.d_corner = damping / FACE_CONTACTS

    def set_state(self, q, v) -> None:
        self.q = np.array(q, float)
        self.v = np.array(v, float)

    def set_external_wrench(self, w: np.ndarray) -> None:
        self._ext = np.array(w, float)

    def _accel(self, tau: np.ndarray) -> np.ndarray:
        """Contact + external wrench at the present state, then ABA."""
        m, d = self.model, self.data
        pin.forwardKinematics(m, d, self.q, self.v)
        pin.updateFramePlacement(m, d, self._fid)
        o_s = d.oMf[self._fid]
        r_s, p_s = o_s.rotation, o_s.translation
        com = p_s + r_s @ self.payload.com
        f_tot = np.zeros(3)
        t_com = np.zeros(3)
        self._contacts = []
        if self.wall_on:
            pts = p_s + self._corners @ r_s.T
            depth = pts[:, 0] - self.wall_x
            hit = depth > 0
            if hit.any():
                tw = pin.getFrameVelocity(m, d, self._fid, pin.LOCAL_WORLD_ALIGNED)
                v_s, w = tw.linear, tw.angular
                rel = pts[hit] - p_s
                dep = depth[hit]
                rate = v_s[0] + w[1] * rel[:, 2] - w[2] * rel[:, 1]      # ẋ of each corner
                fn = np.maximum(0.0, self.k_corner * dep + self.d_corner * rate)
                point = pts[hit].copy()
                point[:, 0] -= 0.5 * dep          # midway between the corner and the wall
                arm = point - com
                f_tot = np.array([-fn.sum(), 0.0, 0.0])
                t_com = np.array([0.0, -(arm[:, 2] * fn).sum(), (arm[:, 1] * fn).sum()])
                self._contacts = list(zip(point, fn, dep))
        self._contact_force, self._contact_torque_com = f_tot, t_com
        f = f_tot + self._ext[:3]
        t = t_com + self._ext[3:]                      # about the COM
        o6 = d.oMi[self._jid]
        t_o = t + rotation.cross(com - o6.translation, f)      # about the link-6 origin
        rt = o6.rotation.T
        self._fext[self._jid] = pin.Force(rt @ f, rt @ t_o)
        return pin.aba(m, d, self.q, self.v, tau, self._fext)

    def integrate(self, tau, h) -> None:
        a = self._accel(np.asarray(tau, float))
        self.v = self.v + h * a
        self.q = self.q + h * self.v

    def forward(self, tau) -> None:
        m, d = self.model, self.data
        self._a = np.array(self._accel(np.asarray(tau, float)))
        pin.forwardKinematics(m, d, self.q, self.v, self._a)
        pin.updateFramePlacement(m, d, self._fid)
        o_s = d.oMf[self._fid]
        self._r, self._p = o_s.rotation.copy(), o_s.translation.copy()
        tw = pin.getFrameVelocity(m, d, self._fid, pin.LOCAL_WORLD_ALIGNED)
        ac = pin.getFrameClassicalAcceleration(m, d, self._fid, pin.LOCAL_WORLD_ALIGNED)
        self._twist = np.concatenate((tw.linear, tw.angular))
        self._acc = np.concatenate((ac.linear, ac.angular))
        # Newton–Euler of the mock-up: the flange's wrench on it (world, about the COM)
        pay = self.payload
        r = self._r @ pay.com
        w, a_s, alpha = self._twist[3:], self._acc[:3], self._acc[3:]
        a_c = a_s + rotation.cross(alpha, r) + rotation.cross(w, rotation.cross(w, r))
        i_w = self._r @ pay.inertia @ self._r.T
        g = np.asarray(GRAVITY)
        f_fl = pay.mass * a_c - pay.mass * g - self._contact_force - self._ext[:3]
        t_fl = i_w @ alpha + rotation.cross(w, i_w @ w) - self._contact_torque_com - self._ext[3:]
        t_fl_s = t_fl + rotation.cross(r, f_fl)                # about S
        rt = self._r.T
        self._wrench = -np.concatenate((rt @ f_fl, rt @ t_fl_s))
        self._com = self._p + r

    def sensor_pose(self) -> tuple[np.ndarray, np.ndarray]:
        return self._p.copy(), self._r.copy()

    def tcp_twist(self) -> np.ndarray:
        return self._twist.copy()

    def tcp_acceleration(self) -> np.ndarray:
        return self._acc.copy()

    def flange_wrench(self) -> np.ndarray:
        return self._wrench.copy()

    def mockup_com_world(self) -> np.ndarray:
        return self._com.copy()

    def contact_wrench_world(self) -> np.ndarray:
        return np.concatenate((self._contact_force, self._contact_torque_com))

    def contact_penetration(self) -> tuple[float, int]:
        depth = [c[2] for c in self._contacts]
        return (float(np.mean(depth)) if depth else 0.0), len(depth)


# --- the plant -------------------------------------------------------------------------------
class ArmPlant(Plant):
    """KR-120-class arm carrying the mock-up; see the module docstring."""

    def __init__(self, config: ArmConfig, motors: MotorParams | None = None,
                 physics=None) -> None:
        """``motors``: the joint drives (None: ``kr120_motor_params`` of the rated speeds);
        ``physics``: None (the back-end of ``config.backend``) or a factory
        ``physics(description, h, armature)`` of a ``_Physics`` (a robot in a shared world)."""
        c = self.config = config
        self.backend = c.backend
        self.control_period, self.substeps = c.control_period, c.substeps
        self._h = self.control_period / self.substeps
        size = np.asarray(c.mockup_size, dtype=float)
        self.payload = mockup_payload(c.mockup_mass, size, c.mockup_com, c.mockup_inertia)
        self.mockup_size = size
        self.description = ArmDescription().with_payload(self.payload, size)
        self.joint_names = self.description.joint_names

        self.contact_enabled = c.contact_enabled
        wall_x = c.contact_position
        self.contact_stiffness, self.contact_damping = c.contact_stiffness, c.contact_damping
        self.contact_position = wall_x
        pos0 = np.asarray(c.initial_position, dtype=float)
        quat0 = np.asarray(c.initial_orientation, dtype=float)
        quat0 = quat0 / np.linalg.norm(quat0)
        seed = np.asarray(c.initial_joints, dtype=float)
        self.latency_periods = c.latency_periods
        bw, zeta = c.servo_bandwidth, c.servo_damping
        self.gravity_feedforward = c.gravity_feedforward
        self.friction_feedforward = c.friction_feedforward
        if motors is None:
            motors = kr120_motor_params(self.description.velocity_limit)
        if not isinstance(motors, MotorParams) or motors.n != 6:
            raise ValueError(f'parameter motors={motors!r} must be a MotorParams of 6 joints')
        self.motor_params = motors
        self.workspace_min = np.asarray(c.workspace_min, dtype=float)
        self.workspace_max = np.asarray(c.workspace_max, dtype=float)
        self.joint_margin, self.velocity_scale = c.joint_margin, c.velocity_scale
        self.ik_damping, w_rel = c.ik_damping, c.ik_manipulability_threshold
        d = self.description
        lower, upper = _given(c.joint_lower, d.lower), _given(c.joint_upper, d.upper)
        if np.any(upper - lower <= 2 * self.joint_margin):
            raise ValueError(f'parameters joint_lower/joint_upper: need upper - lower > '
                             f'2*joint_margin on every joint (got {lower.tolist()} .. '
                             f'{upper.tolist()})')
        qd_lim = _given(c.joint_velocity_limit, d.velocity_limit)
        self.joint_lower, self.joint_upper, self.joint_velocity_limit = lower, upper, qd_lim
        self._lo = lower + self.joint_margin
        self._hi = upper - self.joint_margin
        self._qd_max = qd_lim * self.velocity_scale
        self._lo_list, self._hi_list = self._lo.tolist(), self._hi.tolist()
        self._qd_max_list = self._qd_max.tolist()
        self._ws_lo, self._ws_hi = self.workspace_min.tolist(), self.workspace_max.tolist()
        # IK work arrays: pose error, Js·Jsᵀ, its Cholesky factor, A⁻¹·e
        self._e, self._y = np.zeros(6), np.zeros(6)
        self._jjt, self._chol = np.zeros((6, 6)), np.zeros((6, 6))

        # controller model (nominal payload = the true one), Pinocchio
        self._cm = pin.buildModelFromXML(d.urdf())
        self._cm.armature[:] = motors.armature
        self._cd = self._cm.createData()
        self._cfid = self._cm.getFrameId('ft_sensor')

        q0 = self._solve_ik(pos0, rotation.to_matrix(quat0), seed)
        self._r0_quat = quat0
        corners = pos0 + d.box_corners() @ rotation.to_matrix(quat0).T
        front = float(np.max(corners[:, 0]))
        if self.contact_enabled and wall_x < front:
            raise ValueError(f'parameter contact_position={wall_x!r} is inside the mock-up at '
                             f'start; allowed: >= {front:g} m (front face x)')
        self._w0 = w_rel * self._manipulability(self._jacobian(q0))

        # servo gains
        mass_q0 = pin.crba(self._cm, self._cd, q0)
        mass_q0 = np.triu(mass_q0) + np.triu(mass_q0, 1).T
        kp_d, kd_d = design_gains(motors, np.diag(mass_q0), bw, zeta)
        kp, kd = _given(c.servo_kp, kp_d), _given(c.servo_kd, kd_d)
        if np.any(kp <= 0) or np.any(motors.emf_constant * motors.gear_ratio + kd <= 0):
            raise ValueError('servo gains: need servo_kp > 0 and servo_kd > -Ke*N (positive '
                             'total velocity gain)')
        self.motors = DCMotorBank(motors, kp, kd)
        self._check_servo_stability(mass_q0)

        # physics
        if physics is not None:
            self.physics: _Physics = physics(d, self._h, motors.armature)
        elif self.backend == 'mujoco':
            self.physics = _MujocoPhysics(d, self._h, motors.armature, wall_x,
                                                    self.contact_enabled,
                                                    self.contact_stiffness,
                                                    self.contact_damping)
        else:
            self.physics = _PinocchioPhysics(d, motors.armature, wall_x, self.contact_enabled,
                                             self.contact_stiffness, self.contact_damping)
        self.limit_events: dict[str, int] = {k: 0 for k in LIMIT_KEYS}
        self._k = 0
        self._ext = np.zeros(6)
        self._start(q0, np.zeros(6))

    @classmethod
    def from_params(cls, motors: MotorParams | None = None, **values: Any) -> ArmPlant:
        """The plant of ``ArmConfig.from_values(values)`` (the schema's defaults)."""
        return cls(ArmConfig.from_values(values), motors)

    # --- kinematics helpers (controller model) ----------------------------------------------
    def _fk(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        pin.forwardKinematics(self._cm, self._cd, q)
        pin.updateFramePlacement(self._cm, self._cd, self._cfid)
        o = self._cd.oMf[self._cfid]
        return o.translation.copy(), o.rotation.copy()

    def _jacobian(self, q: np.ndarray) -> np.ndarray:
        """(6, 6) [v_S; ω] world-axes Jacobian of S (also updates the placement)."""
        pin.computeJointJacobians(self._cm, self._cd, q)
        pin.updateFramePlacement(self._cm, self._cd, self._cfid)
        return pin.getFrameJacobian(self._cm, self._cd, self._cfid, pin.LOCAL_WORLD_ALIGNED)

    @staticmethod
    def _scaled(j: np.ndarray) -> np.ndarray:
        if ANGULAR_SCALE == 1.0:
            return j
        js = j.copy()
        js[3:] *= ANGULAR_SCALE
        return js

    def _manipulability(self, j: np.ndarray) -> float:
        return abs(float(np.linalg.det(self._scaled(j))))

    def _pose_error(self, p_d, r_d, q=None) -> np.ndarray:
        """[p_d − p; log(R_d·Rᵀ)] of S at q (None: the placement last computed)."""
        if q is None:
            o = self._cd.oMf[self._cfid]
            p, r = o.translation, o.rotation
        else:
            p, r = self._fk(q)
        return np.concatenate((p_d - p, ANGULAR_SCALE * pin.log3(r_d @ r.T)))

    def _solve_ik(self, p_d, r_d, seed) -> np.ndarray:
        """Full IK of S from ``seed`` (Levenberg–Marquardt, damping ∝ |e|², kept inside the
        joint ranges); ValueError if it does not converge there."""
        q = np.clip(np.asarray(seed, float), self._lo, self._hi)
        for _ in range(300):
            js = self._scaled(self._jacobian(q))
            e = self._pose_error(p_d, r_d, None)
            if np.linalg.norm(e) < 1e-13:
                break
            lam2 = 1e-3 * float(e @ e) + 1e-12
            q = np.clip(q + js.T @ np.linalg.solve(js @ js.T + lam2 * np.eye(6), e),
                        self._lo, self._hi)
        err = float(np.linalg.norm(self._pose_error(p_d, r_d, q)))
        if err > 1e-9:
            raise ValueError(f'initial_position/initial_orientation not reachable from '
                             f'initial_joints within the joint limits (IK error {err:.2e}, '
                             f'stopped at q = {np.round(np.degrees(q), 2).tolist()} deg)')
        return q

    def _ik_step(self, q, p_d, r_d: np.ndarray) -> tuple[list[float], bool]:
        """One DLS step from target q toward the set-point; (q_new, exact). Fast path:
        Cholesky of A = Js·Jsᵀ (|det Js| = Π diag L: the manipulability) reused for
        Δq = Jsᵀ·A⁻¹·e when no damping is needed and no limit is hit."""
        js = self._scaled(self._jacobian(np.array(q)))
        o = self._cd.oMf[self._cfid]
        t = o.translation
        rot_err = pin.log3(r_d @ o.rotation.T)
        e = self._e
        e[0], e[1], e[2] = p_d[0] - t[0], p_d[1] - t[1], p_d[2] - t[2]
        e[3:] = ANGULAR_SCALE * rot_err
        a, chol = self._jjt, self._chol
        mujoco.mju_mulMatMatT(a, js, js)
        chol[:] = a
        mujoco.mju_cholFactor(chol, 0.0)
        d0, d1, d2, d3, d4, d5 = chol.diagonal().tolist()
        w = d0 * d1 * d2 * d3 * d4 * d5            # |det Js| = Π diag L
        lam2 = 0.0
        if w < self._w0:
            lam2 = self.ik_damping ** 2 * (1.0 - (w / self._w0) ** 2)
            self.limit_events['singularity'] += 1
            chol[:] = a
            chol.flat[::7] += lam2
            mujoco.mju_cholFactor(chol, 0.0)
        y = self._y
        mujoco.mju_cholSolve(y, chol, e)
        dq = (js.T @ y).tolist()
        q_new = [x + d for x, d in zip(q, dq)]
        exact = lam2 == 0.0
        if any(x < a or x > b for x, a, b in zip(q_new, self._lo_list, self._hi_list)):
            q_new = self._limited_ik(np.array(q), np.array(q_new), js, e.copy()).tolist()
            exact = False
        T = self.control_period
        ratio = max(abs(b - a) / (m * T) for a, b, m in zip(q, q_new, self._qd_max_list))
        if ratio > 1.0:
            self.limit_events['joint_velocity'] += 1
            q_new = [a + (b - a) / ratio for a, b in zip(q, q_new)]
            exact = False
        return q_new, exact

    def _limited_ik(self, q: np.ndarray, q_new: np.ndarray, js: np.ndarray,
                    e: np.ndarray) -> np.ndarray:
        """Clip the joints past their limits and re-solve the others (least squares)."""
        free = np.ones(6, bool)
        for _ in range(6):
            out = free & ((q_new < self._lo) | (q_new > self._hi))
            if not out.any():
                break
            self.limit_events['joint_position'] += 1
            q_new[out] = np.clip(q_new[out], self._lo[out], self._hi[out])
            free &= ~out
            if not free.any():
                break
            rest = e - js[:, ~free] @ (q_new[~free] - q[~free])
            q_new[free] = q[free] + np.linalg.lstsq(js[:, free], rest, rcond=None)[0]
        return np.clip(q_new, self._lo, self._hi)

    # --- start / reset ------------------------------------------------------------------
    def _start(self, q: np.ndarray, qd: np.ndarray) -> None:
        """State (q, q̇) now, IK/FIFO consistent with moving on at q̇, motor currents at the
        steady values, outputs computed."""
        n, T = self.latency_periods, self.control_period
        self.physics.set_state(q, qd)
        tau = pin.rnea(self._cm, self._cd, q, qd, np.zeros(6))
        self.motors.set_current_for_torque(tau, qd)
        p, r = self._fk(q)
        if np.any(qd):
            twist = self._jacobian(q) @ qd
            p_d = p + twist[:3] * n * T
            r_d = _exp_so3(twist[3:] * n * T) @ r
            q_t = self._solve_ik(p_d, r_d, q + qd * n * T) if n else q.copy()
        else:
            p_d, r_d, q_t = p, r, q.copy()
        self._p_d, self._r_d, self._q_t = p_d.tolist(), r_d, q_t.tolist()
        rate = ((q_t - q) / (n * T) if n else qd).tolist()
        self.fifo = LatencyFifo(n)
        self.fifo.fill_with([((q + (q_t - q) * (j / n)).tolist(), rate) for j in range(n)])
        self._servo_target = (q.tolist(), qd.tolist())
        self.physics.forward(self.motors.joint_torque_list(qd.tolist()))

    def _check_servo_stability(self, mass: np.ndarray) -> None:
        """The sampled servo loop (linearised at the initial pose: motor, exact electrical
        update, mean torque, semi-implicit Euler, Coulomb slope) must be stable with Kp
        doubled."""
        mp, bank, h = self.motor_params, self.motors, self._h
        x = h / mp.electrical_time_constant
        phi = np.exp(-x)
        frac = -np.expm1(-x) / x
        minv = np.linalg.inv(mass)
        z = np.zeros((6, 6))
        for kp_scale in (1.0, 2.0):
            iq = -np.diag(kp_scale * bank.kp / mp.resistance)
            iv = -np.diag((bank.kd + mp.emf_constant * mp.gear_ratio) / mp.resistance)
            g = np.diag(mp.torque_gain)
            b = np.diag(mp.viscous + mp.coulomb / mp.coulomb_velocity)
            # torque = g·(frac·i + (1−frac)·(iq·q + iv·v)) − b·v
            tq = g @ np.diag(1 - frac) @ iq
            tv = g @ np.diag(1 - frac) @ iv - b
            ti = g @ np.diag(frac)
            vq, vv, vi = h * minv @ tq, np.eye(6) + h * minv @ tv, h * minv @ ti
            a = np.block([
                [np.eye(6) + h * vq, h * vv, h * vi],
                [vq, vv, vi],
                [np.diag(1 - phi) @ iq, np.diag(1 - phi) @ iv, np.diag(phi) + z]])
            rho = float(np.max(np.abs(np.linalg.eigvals(a))))
            if rho >= 1.0:
                raise ValueError(f'servo gains servo_kp/servo_kd (or servo_bandwidth) unstable '
                                 f'for the physics step {h:g} s with Kp x{kp_scale:g} '
                                 f'(spectral radius {rho:.4f}); lower the gains or raise '
                                 'substeps')

    # --- Plant API ------------------------------------------------------------------------
    @property
    def servo_gains(self) -> dict[str, np.ndarray]:
        return dict(kp=self.motors.kp.copy(), kd=self.motors.kd.copy())

    def set_velocity(self, twist6: Sequence[float]) -> None:
        """Joints move so that S has ``twist6`` now; set-point, IK and latency pipeline are
        restarted consistently (moving on at that twist), motor currents steady."""
        twist = as_twist('twist6', twist6)
        q = np.array(self.physics.q)
        qd = np.linalg.solve(self._jacobian(q), twist)
        if np.any(np.abs(qd) > self._qd_max):
            raise ValueError(f'set_velocity: twist {twist.tolist()} needs joint speeds '
                             f'{np.round(qd, 3).tolist()} rad/s beyond the limits '
                             f'{np.round(self._qd_max, 3).tolist()}')
        self._start(q, qd)

    def servo_substeps(self, q_s, qd_s):
        """The servos over one period from target q_s at rate qd_s (float sequences):
        yields the joint torques of each physics substep (the caller integrates them,
        h = T/substeps), then counts the period. A shared world (``servicer.hall_plant``)
        steps several of these together."""
        ph, bank, h, T = self.physics, self.motors, self._h, self.control_period
        tau_ff = [0.0] * 6
        if self.gravity_feedforward:
            mid = np.array([q + w * 0.5 * T for q, w in zip(q_s, qd_s)])
            tau_ff = pin.computeGeneralizedGravity(self._cm, self._cd, mid).tolist()
        if self.friction_feedforward:
            tau_ff = [a + b for a, b in zip(tau_ff, bank.friction_list(qd_s))]
        v_ff = bank.holding_voltage_list(tau_ff)
        for j in range(self.substeps):
            t = j * h
            yield bank.drive([q + w * t for q, w in zip(q_s, qd_s)], qd_s, ph.q.tolist(),
                             ph.v.tolist(), v_ff, h)
        self._servo_target = ([q + w * T for q, w in zip(q_s, qd_s)], list(qd_s))
        self._k += 1

    def output_torque(self) -> list[float]:
        """The motors' joint torque at the present velocity (the outputs' forward pass)."""
        return self.motors.joint_torque_list(self.physics.v.tolist())

    def _servo_period(self, q_s: np.ndarray, qd_s: np.ndarray) -> None:
        """Run the servos and physics for one period from target q_s at rate qd_s."""
        ph, h = self.physics, self._h
        for tau in self.servo_substeps(q_s, qd_s):
            ph.integrate(tau, h)
        ph.forward(self.output_torque())

    def step(self, cmd_twist6: Sequence[float]) -> None:
        """Advance one control period T with the command twist of S held."""
        self.command(cmd_twist6)
        self.advance()

    def command(self, cmd_twist6: Sequence[float]) -> None:
        """The controller takes the command twist of S for its next period: set-point, IK
        step, joint target into the latency FIFO (the servos get it ``latency_periods``
        advances later). Depends on the commands only, never on the measured state."""
        c = twist_floats('cmd_twist6', cmd_twist6)
        T = self.control_period
        p_d = [self._p_d[0] + c[0] * T, self._p_d[1] + c[1] * T, self._p_d[2] + c[2] * T]
        r_d = _exp_so3(np.array((c[3] * T, c[4] * T, c[5] * T))) @ self._r_d
        lo, hi = self._ws_lo, self._ws_hi
        if any(x < a or x > b for x, a, b in zip(p_d, lo, hi)):
            self.limit_events['workspace'] += 1
            p_d = [min(max(x, a), b) for x, a, b in zip(p_d, lo, hi)]
        q_old = self._q_t
        q_new, exact = self._ik_step(q_old, p_d, r_d)
        if not exact:                      # the set-point follows what is achievable
            p_d, r_d = self._fk(np.array(q_new))
            p_d = p_d.tolist()
        self._p_d, self._r_d, self._q_t = p_d, r_d, q_new
        self.fifo.append((q_old, [(b - a) / T for a, b in zip(q_old, q_new)]))

    def advance(self) -> None:
        """Run the servos and physics for one period on the oldest FIFO target."""
        q_s, qd_s = self.fifo.pop()
        self._servo_period(q_s, qd_s)

    def step_joints(self, q_target: Sequence[float], qd_target: Sequence[float] | None = None
                    ) -> None:
        """Advance one period with a direct joint target (bypassing the IK, through the
        latency FIFO): the servos track q_target (held, rate qd_target, default 0). Targets
        beyond the joint limits are clipped and counted; the Cartesian set-point follows."""
        qt = as_vector('q_target', q_target, 6, 100.0)
        qdt = np.zeros(6) if qd_target is None else as_vector('qd_target', qd_target, 6, 1e3)
        clipped = np.clip(qt, self._lo, self._hi)
        if np.any(clipped != qt):
            self.limit_events['joint_position'] += 1
        self._q_t = clipped.tolist()
        p_d, self._r_d = self._fk(clipped)
        self._p_d = p_d.tolist()
        q_s, qd_s = self.fifo.push((self._q_t, qdt.tolist()))
        self._servo_period(q_s, qd_s)

    def set_contact(self, stiffness: float, damping: float) -> None:
        """The wall's stiffness (N/m) and damping (N·s/m) from the next period on."""
        self.contact_stiffness, self.contact_damping = float(stiffness), float(damping)
        self.physics.set_contact(self.contact_stiffness, self.contact_damping)

    def set_external_wrench(self, wrench_world: Sequence[float]) -> None:
        """Extra push on the mock-up COM, [f, τ] world axes (held until changed)."""
        self._ext = as_twist('wrench_world', wrench_world)
        self.physics.set_external_wrench(self._ext)

    def joint_positions(self) -> np.ndarray:
        return np.array(self.physics.q)

    def joint_velocities(self) -> np.ndarray:
        return np.array(self.physics.v)

    def joint_targets(self) -> tuple[np.ndarray, np.ndarray]:
        """Servo target at the end of the last period (after the latency) and its rate."""
        return np.array(self._servo_target[0]), np.array(self._servo_target[1])

    def motor_currents(self) -> np.ndarray:
        return self.motors.current.copy()

    def motor_voltages(self) -> np.ndarray:
        return self.motors.voltage.copy()

    def tcp_pose(self) -> tuple[np.ndarray, np.ndarray]:
        p, r = self.physics.sensor_pose()
        return p, rotation.from_matrix(r)

    def outputs(self) -> PlantOutputs:
        fast = getattr(self.physics, 'outputs', None)       # the MuJoCo back-end's
        return fast() if fast is not None else super().outputs()

    def tcp_twist(self) -> np.ndarray:
        return self.physics.tcp_twist()

    def tcp_acceleration(self) -> np.ndarray:
        """[a_S; α] of S (world axes), gravity excluded, at the instant of flange_wrench()."""
        return self.physics.tcp_acceleration()

    def setpoint_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Integrated Cartesian set-point of S: position (3,) m, quaternion w, x, y, z."""
        return np.array(self._p_d), rotation.from_matrix(self._r_d)

    def flange_wrench(self) -> np.ndarray:
        return self.physics.flange_wrench()

    def mockup_com_world(self) -> np.ndarray:
        return self.physics.mockup_com_world()

    def contact_wrench_world(self) -> np.ndarray:
        return self.physics.contact_wrench_world()

    def contact_penetration(self) -> tuple[float, int]:
        """Mean penetration (m) of the active mock-up contacts and their number."""
        return self.physics.contact_penetration()


__all__ = ['ArmPlant', 'LIMIT_KEYS']
