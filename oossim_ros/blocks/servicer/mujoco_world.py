"""The capture's two free bodies in MuJoCo: the first step toward the facility's world.

Pure module (numpy + mujoco; the numbers from ``orbit.OrbitModel``, no ROS). ``mjcf(orbit)``
writes, from the same ``LwrDescription`` and the same bus / client parameters as the
Pinocchio orbit reference (read from an ``OrbitModel``, never restated):

* ``bus``: free body (free joint ``servicer_root``, frame origin = bus COM) carrying the arm
  base ``lwr_link_0`` at ``arm_mount``, the 7 hinge joints ``lwr_a1..7``, the gripper body
  on the flange (site ``gripper_tcp``) and the two slide fingers;
* ``client``: free body (free joint ``client_root`` at its COM) with the site ``handle``;
* one ``motor`` per actuated joint (gear 1, ctrlrange = the description's torque / force
  limit), joint armature, damping and friction 0 (the description has none);
* no gravity, RK4 at 1 ms (both configurable), no contact (no geoms; the grasp comes later).

State: qpos = [bus (xyz, quat w x y z), arm (7), fingers (2), client (xyz, quat)], the order
of the Pinocchio q; qvel = [bus (v world, ω body), q̇, ṡ, client (v world, ω body)].
Pinocchio's free-flyer: q quaternion x y z w, v = (Rᵀ·v, ω) both in body axes.
``to_pinocchio`` / ``from_pinocchio`` map one to the other.
``momentum(model, data)``: p and L_G about the system COM (world axes) from MuJoCo's own
``mj_subtreeVel`` of the world body. Figures: docs/servicer.md#mujoco-world
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from oossim_ros.blocks import rotation
from oossim_ros.blocks.servicer.lwr_description import BASE_LINK, FLANGE_FRAME, TCP_FRAME
from oossim_ros.blocks.servicer.orbit import (CLIENT_ROOT, HANDLE_FRAME, SERVICER_ROOT, Momentum,
                                              OrbitModel)

BUS_BODY = 'bus'
CLIENT_BODY = 'client'
GRIPPER_BODY = 'gripper_base'
BAR_GEOM = 'handle_bar'
PAD_GEOMS = ('pad_left', 'pad_right')
GRASP_WELD = 'grasp'


@dataclass(frozen=True)
class GraspGeometry:
    """The only collision geometry: a finger pad box on each finger (inner face at the
    finger's half-opening s, centred on the TCP height) and the handle bar, a box centred on
    the ``handle`` frame, long along its x, ``width`` across its y (the fingers' closing
    axis) and z. Contact only pad–bar (contype 2 / conaffinity 2), pyramidal friction cone,
    ``condim`` 6 (tangential, torsional, rolling). ``weld_solref``: the grasp weld's
    (time constant s, damping ratio)."""

    width: float = 0.03               # m, across the bar (CaptureParameters.handle_width)
    bar_half_length: float = 0.04     # m, along the handle x
    pad_half: tuple[float, float, float] = (0.012, 0.004, 0.02)   # m, x, thickness, z
    friction: tuple[float, float, float] = (1.0, 0.02, 0.002)     # slide, torsion, roll
    condim: int = 6
    contact_solref: tuple[float, float] = (0.004, 1.0)
    contact_solimp: tuple[float, float, float] = (0.95, 0.99, 0.001)
    weld_solref: tuple[float, float] = (0.004, 1.0)


def _f(v) -> str:
    return ' '.join(repr(float(x)) for x in np.asarray(v, float).reshape(-1))


def _inertial(inr=None, *, mass=None, com=(0.0, 0.0, 0.0), inertia=None) -> str:
    """``<inertial>`` of an ``Inertial`` (mass, COM, inertia about the COM) or of the numbers."""
    if inr is not None:
        mass, com, inertia = inr.mass, inr.com, inr.matrix()
    i = np.asarray(inertia, float).reshape(3, 3)
    return (f'<inertial pos="{_f(com)}" mass="{float(mass)!r}" '
            f'fullinertia="{_f([i[0, 0], i[1, 1], i[2, 2], i[0, 1], i[0, 2], i[1, 2]])}"/>')


def _quat(r) -> str:
    return _f(rotation.from_matrix(np.asarray(r, float)))


def mjcf(orbit: OrbitModel, *, timestep: float = 1e-3, integrator: str = 'RK4',
         joint_limits: bool = True, grasp: GraspGeometry | None = GraspGeometry()) -> str:
    """MJCF of the servicer (bus + arm + gripper) and the client of ``orbit``.
    ``joint_limits``: the description's joint ranges as MuJoCo limit constraints (the
    Pinocchio reference has none: off to compare them). ``grasp``: the pad / bar geoms
    (contact on) and the inactive weld ``grasp`` (gripper_base–client); ``None``: no geoms,
    contact disabled, no equality."""
    arm = orbit.arm
    g = arm.gripper
    lim = 'true' if joint_limits else 'false'
    mount, handle = orbit.arm_mount, orbit.handle_in_client
    ind = '  '
    lines = [f'{ind * 2}<body name="{BUS_BODY}">',
             f'{ind * 3}<freejoint name="{SERVICER_ROOT}"/>',
             f'{ind * 3}{_inertial(mass=orbit.servicer_mass, inertia=orbit.servicer_inertia)}',
             f'{ind * 3}<body name="{BASE_LINK}" pos="{_f(mount.translation)}" '
             f'quat="{_quat(mount.rotation)}">',
             f'{ind * 4}{_inertial(arm.base)}']
    depth = 4
    for j in arm.joints:              # every LWR frame parallel to its parent: no rotation
        lines += [f'{ind * depth}<body name="{j.link}" pos="{_f(j.origin)}">',
                  f'{ind * (depth + 1)}{_inertial(j.inertial)}',
                  f'{ind * (depth + 1)}<joint name="{j.name}" type="hinge" axis="{_f(j.axis)}" '
                  f'limited="{lim}" range="{j.lower!r} {j.upper!r}"/>']
        depth += 1
    d = ind * depth
    lines += [f'{d}<site name="{FLANGE_FRAME}" pos="0 0 {arm.flange_offset!r}"/>',
              f'{d}<body name="{GRIPPER_BODY}" pos="0 0 {arm.flange_offset!r}">',
              f'{d}{ind}{_inertial(g.body)}',
              f'{d}{ind}<site name="{TCP_FRAME}" pos="0 0 {g.tcp_z!r}"/>']
    for fj in g.finger_joints():
        lines += [f'{d}{ind}<body name="{fj.link}" pos="{_f(fj.origin)}">',
                  f'{d}{ind * 2}{_inertial(fj.inertial)}',
                  f'{d}{ind * 2}<joint name="{fj.name}" type="slide" axis="{_f(fj.axis)}" '
                  f'limited="{lim}" range="{fj.lower!r} {fj.upper!r}"/>']
        if grasp is not None:          # inner face at the finger frame origin (y = ±s)
            sign = float(np.sign(fj.axis[1]))
            pos = (0.0, sign * grasp.pad_half[1], g.tcp_z - fj.origin[2])
            lines.append(f'{d}{ind * 2}<geom name="pad_{fj.link.split("_")[-1]}" '
                         f'class="pad" type="box" size="{_f(grasp.pad_half)}" pos="{_f(pos)}"/>')
        lines.append(f'{d}{ind}</body>')
    lines.append(f'{d}</body>')
    for k in range(depth, 2, -1):
        lines.append(f'{ind * k}</body>')
    lines += [f'{ind * 2}<body name="{CLIENT_BODY}">',
              f'{ind * 3}<freejoint name="{CLIENT_ROOT}"/>',
              f'{ind * 3}{_inertial(mass=orbit.client_mass, inertia=orbit.client_inertia)}',
              f'{ind * 3}<site name="{HANDLE_FRAME}" pos="{_f(handle.translation)}" '
              f'quat="{_quat(handle.rotation)}"/>']
    if grasp is not None:
        half = (grasp.bar_half_length, grasp.width / 2, grasp.width / 2)
        lines.append(f'{ind * 3}<geom name="{BAR_GEOM}" class="bar" type="box" '
                     f'size="{_f(half)}" pos="{_f(handle.translation)}" '
                     f'quat="{_quat(handle.rotation)}"/>')
    lines.append(f'{ind * 2}</body>')
    motors = [f'{ind * 2}<motor name="{j.name}" joint="{j.name}" gear="1" ctrllimited="true" '
              f'ctrlrange="{-j.effort!r} {j.effort!r}"/>'
              for j in (*arm.joints, *g.finger_joints())]
    contact = 'disable' if grasp is None else 'enable'
    classes, equality = [], []
    if grasp is not None:
        gc = grasp
        common = (f'condim="{gc.condim}" friction="{_f(gc.friction)}" '
                  f'solref="{_f(gc.contact_solref)}" solimp="{_f(gc.contact_solimp)}"')
        classes = [f'<default class="pad"><geom contype="2" conaffinity="0" {common}/></default>',
                   f'<default class="bar"><geom contype="0" conaffinity="2" {common}/></default>']
        equality = ['  <equality>',
                    f'    <weld name="{GRASP_WELD}" body1="{GRIPPER_BODY}" body2="{CLIENT_BODY}" '
                    f'active="false" solref="{_f(gc.weld_solref)}" torquescale="1"/>',
                    '  </equality>']
    return '\n'.join([
        '<mujoco model="oossim_servicer_client">',
        '  <compiler angle="radian" autolimits="false"/>',
        f'  <option timestep="{float(timestep)!r}" integrator="{integrator}" gravity="0 0 0" '
        'cone="pyramidal">',
        f'    <flag contact="{contact}" energy="enable"/>',
        '  </option>',
        '  <default><geom contype="0" conaffinity="0"/>'
        '<joint armature="0" damping="0" frictionloss="0"/>', *classes, '</default>',
        '  <worldbody>', *lines, '  </worldbody>', *equality,
        '  <actuator>', *motors, '  </actuator>',
        '</mujoco>']) + '\n'


def momentum(model: mujoco.MjModel, data: mujoco.MjData) -> Momentum:
    """Total p and L_G about the system COM c, world axes, from MuJoCo's subtree quantities of
    the world body (``mj_subtreeVel``: subtree_linvel = ċ, subtree_angmom = L about c);
    needs the positions and velocities computed (after mj_forward or mj_step)."""
    mujoco.mj_subtreeVel(model, data)
    m = float(model.body_subtreemass[0])
    return Momentum(m * data.subtree_linvel[0].copy(), data.subtree_angmom[0].copy(),
                    data.subtree_com[0].copy())


def momentum_by_bodies(model: mujoco.MjModel, data: mujoco.MjData) -> Momentum:
    """The same from the bodies one by one (a cross-check of ``momentum``): Σ m·v_i and
    Σ R_i·I_i·R_iᵀ·ω_i + (x_i − c) × m_i·v_i, v_i / ω_i of each body's COM frame from
    ``mj_objectVelocity`` (world axes)."""
    c = data.subtree_com[0].copy()
    p, lg, vel = np.zeros(3), np.zeros(3), np.zeros(6)
    for b in range(1, model.nbody):
        mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_XBODY, b, vel, 0)
        # vel = [ω, v] of the body frame origin, world axes; shift v to the COM xipos
        w, v = vel[:3].copy(), vel[3:].copy()
        v = v + np.cross(w, data.xipos[b] - data.xpos[b])
        r = data.ximat[b].reshape(3, 3)
        mb = float(model.body_mass[b])
        p += mb * v
        lg += r @ (model.body_inertia[b] * (r.T @ w)) + np.cross(data.xipos[b] - c, mb * v)
    return Momentum(p, lg, c)


class MujocoWorld:
    """The compiled model, its data and the index map to and from ``orbit``'s q / v."""

    def __init__(self, orbit: OrbitModel | None = None, *, timestep: float = 1e-3,
                 integrator: str = 'RK4', joint_limits: bool = True,
                 grasp: GraspGeometry | None = GraspGeometry()):
        self.orbit = OrbitModel() if orbit is None else orbit
        self.grasp = grasp
        self.xml = mjcf(self.orbit, timestep=timestep, integrator=integrator,
                        joint_limits=joint_limits, grasp=grasp)
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        self.data = mujoco.MjData(self.model)
        m = self.model

        def adr(names):
            ids = [m.joint(n).id for n in names]
            return np.array([m.jnt_qposadr[i] for i in ids]), np.array([m.jnt_dofadr[i] for i in ids])

        arm = self.orbit.arm
        self.arm_qpos, self.arm_qvel = adr(arm.joint_names)
        self.finger_qpos, self.finger_qvel = adr(arm.finger_names)
        (bq,), (bv,) = adr([SERVICER_ROOT])
        (cq,), (cv,) = adr([CLIENT_ROOT])
        self.bus_qpos, self.bus_qvel = slice(bq, bq + 7), slice(bv, bv + 6)
        self.client_qpos, self.client_qvel = slice(cq, cq + 7), slice(cv, cv + 6)
        self.actuators = np.array([m.actuator(n).id for n in arm.joint_names + arm.finger_names])
        self.tcp_site = m.site(TCP_FRAME).id
        self.handle_site = m.site(HANDLE_FRAME).id
        self.bus_body = m.body(BUS_BODY).id
        self.client_body = m.body(CLIENT_BODY).id
        self.gripper_body = m.body(GRIPPER_BODY).id
        if grasp is not None:
            self.weld = m.equality(GRASP_WELD).id
            self.bar_geom = m.geom(BAR_GEOM).id
            self.pad_geoms = np.array([m.geom(n).id for n in PAD_GEOMS])
        self._free = ((self.bus_qpos, self.bus_qvel, self.orbit.bus_q, self.orbit.bus_v),
                      (self.client_qpos, self.client_qvel, self.orbit.client_q,
                       self.orbit.client_v))

    @property
    def total_mass(self) -> float:
        return float(self.model.body_subtreemass[0])

    # --- state maps ------------------------------------------------------------------------
    def to_pinocchio(self, qpos, qvel) -> tuple[np.ndarray, np.ndarray]:
        """(q, v) of ``orbit.model`` from MuJoCo's (qpos, qvel)."""
        o = self.orbit
        q, v = np.zeros(o.model.nq), np.zeros(o.model.nv)
        for mq, mv, pq, pv in self._free:
            pos, quat = qpos[mq][:3], rotation.normalize(np.asarray(qpos[mq][3:], float))
            r = rotation.to_matrix(quat)
            q[pq] = np.concatenate([pos, quat[1:], quat[:1]])          # w x y z → x y z w
            v[pv] = np.concatenate([r.T @ qvel[mv][:3], qvel[mv][3:]])  # v world → body
        q[o.arm_q], v[o.arm_v] = qpos[self.arm_qpos], qvel[self.arm_qvel]
        q[o.finger_q], v[o.finger_v] = qpos[self.finger_qpos], qvel[self.finger_qvel]
        return q, v

    def from_pinocchio(self, q, v) -> tuple[np.ndarray, np.ndarray]:
        """MuJoCo's (qpos, qvel) from (q, v) of ``orbit.model``."""
        o = self.orbit
        qpos, qvel = np.zeros(self.model.nq), np.zeros(self.model.nv)
        for mq, mv, pq, pv in self._free:
            pos, quat = q[pq][:3], np.concatenate([q[pq][6:7], q[pq][3:6]])
            quat = rotation.normalize(quat)
            r = rotation.to_matrix(quat)
            qpos[mq] = np.concatenate([pos, quat])
            qvel[mv] = np.concatenate([r @ v[pv][:3], v[pv][3:]])
        qpos[self.arm_qpos], qvel[self.arm_qvel] = q[o.arm_q], v[o.arm_v]
        qpos[self.finger_qpos], qvel[self.finger_qvel] = q[o.finger_q], v[o.finger_v]
        return qpos, qvel

    def set_state(self, q, v) -> None:
        """Set the MuJoCo state from Pinocchio (q, v) and compute the forward quantities."""
        self.data.qpos[:], self.data.qvel[:] = self.from_pinocchio(q, v)
        mujoco.mj_forward(self.model, self.data)

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """The current state as Pinocchio (q, v)."""
        return self.to_pinocchio(self.data.qpos, self.data.qvel)

    # --- simulation ------------------------------------------------------------------------
    def step(self, tau_actuated) -> None:
        """One timestep with the 9 actuated joints' torques / forces (arm 7, fingers 2) held
        (clipped to the ctrlrange by MuJoCo)."""
        self.data.ctrl[self.actuators] = tau_actuated
        mujoco.mj_step(self.model, self.data)

    def refresh(self) -> None:
        """Positions and velocities of the bodies at the current qpos / qvel (after mj_step
        they are those of the last RK4 stage)."""
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_comPos(self.model, self.data)
        mujoco.mj_comVel(self.model, self.data)

    def momentum(self) -> Momentum:
        self.refresh()
        return momentum(self.model, self.data)

    def pose(self, body: int) -> tuple[np.ndarray, np.ndarray]:
        """(position, rotation matrix) of a body frame in the world."""
        self.refresh()
        return self.data.xpos[body].copy(), self.data.xmat[body].reshape(3, 3).copy()

    # --- grasp ------------------------------------------------------------------------------
    def site_pose(self, site: int) -> tuple[np.ndarray, np.ndarray]:
        self.refresh()
        return self.data.site_xpos[site].copy(), self.data.site_xmat[site].reshape(3, 3).copy()

    def handle_in_tcp(self) -> tuple[np.ndarray, np.ndarray]:
        """(position, rotation) of the handle frame in the gripper_tcp frame: the slip of the
        grasp is its drift from the value at closure."""
        pt, rt = self.site_pose(self.tcp_site)
        ph, rh = self.site_pose(self.handle_site)
        return rt.T @ (ph - pt), rt.T @ rh

    @property
    def welded(self) -> bool:
        return self.grasp is not None and bool(self.data.eq_active[self.weld])

    def close_weld(self) -> None:
        """Activate the weld ``grasp`` at the current relative pose of the gripper body and
        the client: eq_data = (anchor: the handle point in the client frame; relpos: that
        point in the gripper_base frame; relquat: the client's orientation in the
        gripper_base frame), so that the residual is zero (``weld_residual``)."""
        self.refresh()
        d = self.data
        r1, p1 = d.xmat[self.gripper_body].reshape(3, 3), d.xpos[self.gripper_body]
        r2, p2 = d.xmat[self.client_body].reshape(3, 3), d.xpos[self.client_body]
        data = self.model.eq_data[self.weld]
        anchor = self.orbit.handle_in_client.translation
        data[0:3] = anchor
        data[3:6] = r1.T @ (p2 + r2 @ anchor - p1)
        data[6:10] = rotation.from_matrix(r1.T @ r2)
        d.eq_active[self.weld] = 1

    def open_weld(self) -> None:
        self.data.eq_active[self.weld] = 0

    def weld_residual(self) -> np.ndarray:
        """The weld's constraint violation rows (efc_pos) at the current state, after
        mj_forward: 6 zeros right after ``close_weld``."""
        mujoco.mj_forward(self.model, self.data)
        d = self.data
        rows = np.flatnonzero((d.efc_type[:d.nefc] == mujoco.mjtConstraint.mjCNSTR_EQUALITY)
                              & (d.efc_id[:d.nefc] == self.weld))
        return d.efc_pos[rows].copy()

    def grasp_wrench(self) -> np.ndarray:
        """[f, τ] that the gripper (pads and / or weld) applies to the client, in the
        gripper_tcp frame, τ about the TCP point: the constraint generalized force on the
        client's free joint (nothing else touches the client), after a step or mj_forward."""
        d = self.data
        q = d.qfrc_constraint[self.client_qvel]
        f_w = q[:3]                                    # world axes, at the client COM
        r_c = d.xmat[self.client_body].reshape(3, 3)
        pt, rt = d.site_xpos[self.tcp_site], d.site_xmat[self.tcp_site].reshape(3, 3)
        tau_w = r_c @ q[3:] + np.cross(d.xipos[self.client_body] - pt, f_w)
        return np.concatenate([rt.T @ f_w, rt.T @ tau_w])
