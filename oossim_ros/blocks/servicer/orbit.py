"""The orbit reference of a capture: servicer and client as one free-floating multibody model.

Pure module (numpy + Pinocchio). One ``pin.Model``, two free-flyer joints under the
universe, no gravity:

* servicer: bus (free-flyer ``servicer_root``; mass, inertia about its COM = frame origin)
  carrying the LWR4+-class arm + gripper (``lwr_description``) at ``arm_mount``;
* client: one rigid body (free-flyer ``client_root`` at its COM) with the ``handle``
  frame at a known placement.

Configuration q = [bus (xyz, quat), arm (7), fingers (2), client (xyz, quat)], velocity
v = [bus twist (6, body axes), q̇_arm, ṡ_fingers, client twist (6, body axes)].
Free motion: M(q)·v̇ + C(q, v) = τ (``pin.aba``). Grasped: a 6-D rigid constraint between
``gripper_tcp`` and the handle, locking the relative pose at closure,
  J_c·v̇ + J̇_c·v = −K_d·ν_c − K_p·log6(c1Mc2)  (Baumgarte),
solved with the dynamics by ``pin.constraintDynamics`` (KKT, Cholesky). Integration:
RK4 on the Lie group (stages q ⊕ h·v through ``pin.integrate``), torques held over a step
(zero-order hold, as the 1 kHz controller). Joint torques and the constraint wrench are
internal: the total linear momentum p and the angular momentum L_G about the system COM
(world axes, ``pin.computeCentroidalMomentum``) are conserved; their drift is the
integration error. Equations and figures: docs/servicer.md#orbit-model
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from oossim_ros.blocks.robot.arm.description import rpy_matrix
from oossim_ros.blocks.robot.model_parts import Inertial, urdf_inertial
from oossim_ros.blocks.servicer.lwr_description import BASE_LINK, TCP_FRAME, LwrDescription

HANDLE_FRAME = 'handle'
SERVICER_ROOT = 'servicer_root'
CLIENT_ROOT = 'client_root'


def placement(xyz=(0.0, 0.0, 0.0), rpy=(0.0, 0.0, 0.0)) -> pin.SE3:
    return pin.SE3(rpy_matrix(rpy), np.asarray(xyz, float))


def _inertia_matrix(inertia) -> np.ndarray:
    a = np.asarray(inertia, float)
    return np.diag(a) if a.shape == (3,) else a.reshape(3, 3)


@dataclass(frozen=True)
class Momentum:
    """Total momentum of the system: p (N·s), L_G about the system COM c (N·m·s), both in
    world axes; L_O = L_G + c × p about the world origin."""

    linear: np.ndarray
    angular: np.ndarray
    com: np.ndarray

    @property
    def angular_origin(self) -> np.ndarray:
        return self.angular + np.cross(self.com, self.linear)


class OrbitModel:
    """Servicer (bus + arm + gripper) and client in one Pinocchio model; the indices into q
    and v and the frame ids the other modules use. ``fixed``: the servicer alone with the bus
    as the fixed base (the arm's kinematics relative to the bus, for the IK)."""

    def __init__(self, servicer_mass: float = 300.0, servicer_inertia=(40.0, 45.0, 35.0),
                 client_mass: float = 100.0, client_inertia=(6.0, 8.0, 10.0),
                 handle: pin.SE3 | None = None, arm_mount: pin.SE3 | None = None,
                 arm: LwrDescription = LwrDescription()):
        self.arm = arm
        self.servicer_mass = float(servicer_mass)
        self.servicer_inertia = _inertia_matrix(servicer_inertia)
        self.client_mass = float(client_mass)
        self.client_inertia = _inertia_matrix(client_inertia)
        # handle 0.55 m from the client COM on its −x face, z pointing into the client (the
        # approach direction of a grasp); arm base on the bus's +x face, its z along bus x
        self.handle_in_client = (placement((-0.55, 0.0, 0.0), (0.0, math.pi / 2, 0.0))
                                 if handle is None else handle)
        self.arm_mount = (placement((0.6, 0.0, 0.0), (0.0, math.pi / 2, 0.0))
                          if arm_mount is None else arm_mount)

        self.fixed = pin.buildModelFromXML(self.servicer_urdf())
        model = pin.buildModelFromXML(self.servicer_urdf(), pin.JointModelFreeFlyer())
        model.names[1] = SERVICER_ROOT
        self.client_joint = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(),
                                           CLIENT_ROOT)
        model.appendBodyToJoint(self.client_joint,
                                pin.Inertia(self.client_mass, np.zeros(3), self.client_inertia),
                                pin.SE3.Identity())
        model.addFrame(pin.Frame('client', self.client_joint, 0, pin.SE3.Identity(),
                                 pin.FrameType.BODY))
        model.addFrame(pin.Frame(HANDLE_FRAME, self.client_joint, 0, self.handle_in_client,
                                 pin.FrameType.OP_FRAME))
        model.gravity = pin.Motion.Zero()
        self.fixed.gravity = pin.Motion.Zero()
        self.model = model
        self.bus_joint = 1

        def idx(m, names):
            ids = [m.getJointId(n) for n in names]
            return (np.array([m.idx_qs[i] for i in ids]), np.array([m.idx_vs[i] for i in ids]))

        self.arm_q, self.arm_v = idx(model, arm.joint_names)
        self.finger_q, self.finger_v = idx(model, arm.finger_names)
        self.actuated_v = np.concatenate([self.arm_v, self.finger_v])
        self.fixed_arm_q, self.fixed_arm_v = idx(self.fixed, arm.joint_names)
        self.fixed_finger_q, _ = idx(self.fixed, arm.finger_names)
        self.tcp_frame = model.getFrameId(TCP_FRAME)
        self.handle_frame = model.getFrameId(HANDLE_FRAME)
        self.fixed_tcp_frame = self.fixed.getFrameId(TCP_FRAME)
        self.bus_q = slice(model.idx_qs[self.bus_joint], model.idx_qs[self.bus_joint] + 7)
        self.bus_v = slice(model.idx_vs[self.bus_joint], model.idx_vs[self.bus_joint] + 6)
        self.client_q = slice(model.idx_qs[self.client_joint],
                              model.idx_qs[self.client_joint] + 7)
        self.client_v = slice(model.idx_vs[self.client_joint],
                              model.idx_vs[self.client_joint] + 6)
        self.total_mass = float(sum(i.mass for i in model.inertias))

    def servicer_urdf(self) -> str:
        """Bus link (inertia about its origin) with the arm fixed at ``arm_mount``."""
        bus = Inertial(self.servicer_mass, (0.0, 0.0, 0.0),
                       tuple(map(tuple, self.servicer_inertia)))
        m = self.arm_mount
        rpy = pin.rpy.matrixToRpy(m.rotation)
        xyz = ' '.join(repr(float(x)) for x in m.translation)
        rpy_s = ' '.join(repr(float(x)) for x in rpy)
        return '\n'.join([
            '<?xml version="1.0"?>', '<robot name="servicer">',
            f'  <link name="bus">{urdf_inertial(bus)}</link>',
            f'  <joint name="bus-arm" type="fixed"><parent link="bus"/>'
            f'<child link="{BASE_LINK}"/><origin xyz="{xyz}" rpy="{rpy_s}"/></joint>',
            *self.arm.urdf_elements(), '</robot>']) + '\n'

    # --- state ---------------------------------------------------------------------------
    def configuration(self, bus_pose: pin.SE3, arm_q, finger_q, client_pose: pin.SE3):
        q = pin.neutral(self.model)
        q[self.bus_q] = pin.SE3ToXYZQUAT(bus_pose)
        q[self.arm_q] = arm_q
        q[self.finger_q] = finger_q
        q[self.client_q] = pin.SE3ToXYZQUAT(client_pose)
        return q

    def velocity(self, q, bus_twist=np.zeros(6), arm_dq=np.zeros(7), finger_ds=np.zeros(2),
                 client_twist=np.zeros(6)) -> np.ndarray:
        """v from the bodies' twists [v_COM, ω] in world axes (the joint origins are the
        bodies' COMs, so body axes are R^T of them)."""
        v = np.zeros(self.model.nv)
        for sl_q, sl_v, tw in ((self.bus_q, self.bus_v, bus_twist),
                               (self.client_q, self.client_v, client_twist)):
            r = pin.XYZQUATToSE3(q[sl_q]).rotation
            tw = np.asarray(tw, float)
            v[sl_v] = np.concatenate([r.T @ tw[:3], r.T @ tw[3:]])
        v[self.arm_v] = arm_dq
        v[self.finger_v] = finger_ds
        return v

    def bus_pose(self, q) -> pin.SE3:
        return pin.XYZQUATToSE3(q[self.bus_q])

    def client_pose(self, q) -> pin.SE3:
        return pin.XYZQUATToSE3(q[self.client_q])

    def body_angular_velocities(self, q, v) -> tuple[np.ndarray, np.ndarray]:
        """(ω_bus, ω_client) in world axes."""
        return (self.bus_pose(q).rotation @ v[self.bus_v][3:],
                self.client_pose(q).rotation @ v[self.client_v][3:])

    def momentum(self, data: pin.Data, q, v) -> Momentum:
        h = pin.computeCentroidalMomentum(self.model, data, q, v)
        return Momentum(h.linear.copy(), h.angular.copy(), data.com[0].copy())

    def kinetic_energy(self, data: pin.Data, q, v) -> float:
        return float(pin.computeKineticEnergy(self.model, data, q, v))


class ServicerArm:
    """The servicer's own arm model, relative to its bus (``OrbitModel.fixed``): what its
    controller knows from the joint encoders: gripper pose, Jacobian, mass matrix."""

    def __init__(self, orbit: OrbitModel):
        self.orbit = orbit
        self.model = orbit.fixed
        self.data = self.model.createData()
        self._q = pin.neutral(self.model)
        self._arm_q = orbit.fixed_arm_q
        self._arm_v = orbit.fixed_arm_v
        self._tcp = orbit.fixed_tcp_frame

    def _full(self, q_arm) -> np.ndarray:
        self._q[self._arm_q] = q_arm
        return self._q

    def tcp_pose(self, q_arm) -> pin.SE3:
        pin.framesForwardKinematics(self.model, self.data, self._full(q_arm))
        return self.data.oMf[self._tcp].copy()

    def jacobian(self, q_arm, frame=pin.ReferenceFrame.LOCAL) -> np.ndarray:
        """6×7 gripper frame Jacobian relative to the bus (``frame``: LOCAL or
        LOCAL_WORLD_ALIGNED = bus axes)."""
        j = pin.computeFrameJacobian(self.model, self.data, self._full(q_arm), self._tcp, frame)
        return j[:, self._arm_v]

    def tcp_twist(self, q_arm, dq_arm) -> np.ndarray:
        """[v, ω] of the gripper frame relative to the bus, bus axes."""
        return self.jacobian(q_arm, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED) @ dq_arm

    def mass_matrix(self, q_arm) -> np.ndarray:
        m = pin.crba(self.model, self.data, self._full(q_arm))   # both triangles filled
        return m[np.ix_(self._arm_v, self._arm_v)]


class OrbitSimulator:
    """RK4 integration of the two-body model, free or grasped.

    ``step(tau)``: one control period T with the actuated joints' torques/forces τ (arm 7,
    fingers 2) held; ``substeps`` RK4 steps of T/substeps. ``close_grasp()`` activates the
    6-D constraint between gripper_tcp and the handle at their current relative pose;
    ``constraint_wrench``: the constraint's wrench [f, τ] (gripper_tcp frame) and
    ``constraint_error`` its pose error at the start of the last step."""

    def __init__(self, orbit: OrbitModel, q0, v0, *, dt: float = 1e-3, substeps: int = 1,
                 baumgarte=(100.0, 20.0)):
        self.orbit = orbit
        self.model = orbit.model
        self.data = self.model.createData()
        self.q = np.array(q0, float)
        self.v = np.array(v0, float)
        self.dt = float(dt)
        self.substeps = int(substeps)
        self.baumgarte = tuple(map(float, baumgarte))
        self.time = 0.0
        self._tau = np.zeros(self.model.nv)
        self._constraints = None
        self._constraint_data = None
        self._prox = pin.ProximalSettings(1e-12, 0.0, 1)
        self.constraint_wrench = np.zeros(6)
        self.constraint_error = np.zeros(6)  # −log6(c1⁻¹·c2): the lock's pose drift
        self.grasp_misalignment = None      # log6(handle⁻¹·tcp) at closure

    @property
    def grasped(self) -> bool:
        return self._constraints is not None

    def close_grasp(self) -> None:
        """Lock the handle to the gripper at their current relative pose (the fingers clamp
        it where it is): c1 = gripper_tcp, c2 = the same pose fixed in the client."""
        m, d = self.model, self.data
        pin.framesForwardKinematics(m, d, self.q)
        tcp = m.frames[self.orbit.tcp_frame]
        o_tcp = d.oMf[self.orbit.tcp_frame]
        o_client = d.oMi[self.orbit.client_joint]
        self.grasp_misalignment = pin.log6(
            d.oMf[self.orbit.handle_frame].actInv(o_tcp)).vector.copy()
        cm = pin.RigidConstraintModel(pin.ContactType.CONTACT_6D, m, tcp.parentJoint,
                                      tcp.placement, self.orbit.client_joint,
                                      o_client.actInv(o_tcp), pin.ReferenceFrame.LOCAL)
        cm.setBaumgarteCorrectorParameters(pin.BaumgarteCorrectorParameters(*self.baumgarte))
        self._constraints = pin.StdVec_RigidConstraintModel()
        self._constraints.append(cm)
        self._constraint_data = pin.StdVec_RigidConstraintData()
        self._constraint_data.append(cm.createData())
        pin.initConstraintDynamics(m, self.data, self._constraints, self._constraint_data)

    def acceleration(self, q, v) -> np.ndarray:
        if self._constraints is None:
            return pin.aba(self.model, self.data, q, v, self._tau)
        return pin.constraintDynamics(self.model, self.data, q, v, self._tau,
                                      self._constraints, self._constraint_data, self._prox)

    def step(self, tau_actuated) -> None:
        self._tau[self.orbit.actuated_v] = tau_actuated
        h = self.dt / self.substeps
        m = self.model
        for k in range(self.substeps):
            q, v = self.q, self.v
            a1 = self.acceleration(q, v)
            if k == 0 and self._constraints is not None:
                cd = self._constraint_data[0]
                self.constraint_wrench = cd.contact_force.vector.copy()
                self.constraint_error = cd.contact_placement_error.vector.copy()
            v2 = v + 0.5 * h * a1
            a2 = self.acceleration(pin.integrate(m, q, 0.5 * h * v), v2)
            v3 = v + 0.5 * h * a2
            a3 = self.acceleration(pin.integrate(m, q, 0.5 * h * v2), v3)
            v4 = v + h * a3
            a4 = self.acceleration(pin.integrate(m, q, h * v3), v4)
            self.q = pin.integrate(m, q, h / 6.0 * (v + 2.0 * v2 + 2.0 * v3 + v4))
            self.v = v + h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        self.time += self.dt

    def momentum(self) -> Momentum:
        return self.orbit.momentum(self.data, self.q, self.v)

    def kinetic_energy(self) -> float:
        return self.orbit.kinetic_energy(self.data, self.q, self.v)
