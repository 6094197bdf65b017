"""The facility hall as one MuJoCo model: the client KR-120 and the servicer KR-120 with the LWR.

Pure module (numpy + mujoco + the description modules, no ROS). ``hall_spec`` builds the
world with ``mujoco.MjSpec`` from the models the other modules already generate (nothing
restated by hand):

* ``client/``: ``ArmDescription.mjcf`` (6 hinges ``client/joint_a1..6``, the FT adapter, the
  mock-up body ``client/mockup`` with its box and the site ``client/ft_sensor`` at S), its
  base at ``client_base``; the mock-up carries the grasp bar of
  ``mujoco_world.GraspGeometry`` (geom ``client/handle_bar``, same size / contact
  parameters as ``mujoco_world.mjcf``'s) centred on the site ``client/handle`` at
  ``handle`` (xyz, rpy in S; default: 5 cm off the centre of the box's +x face, handle z
  pointing into the box, the bar vertical);
* ``servicer/``: the same description at ``servicer_base`` (default 3.8 m along x, turned
  180° about z: facing the client), its mock-up box deleted and its mock-up body made
  massless, so that ``servicer/mockup`` is the sensor's tool side; on it, at
  ``sensor_to_base`` (xyz, rpy of the LWR base in S; default: base z = −S z, the arm
  hanging where the mock-up hung; the sensor site moves onto the LWR base, same pose),
  the LWR + gripper bodies of ``mujoco_world.mjcf``
  (``servicer/lwr_link_0..7``, ``servicer/lwr_a1..7``, ``servicer/gripper_base``, the
  fingers ``servicer/finger_left|right``, pads, site ``servicer/gripper_tcp``, the 9 motors);
  no bus, no free joint;
* ``force`` / ``torque`` sensors ``<prefix>ft_force`` / ``<prefix>ft_torque`` at both
  ``<prefix>ft_sensor`` sites (ArmDescription's own): MuJoCo reports the wrench the parent
  (flange side) exerts on the child subtree (tool side), site axes, torque about the site;
  the payload's wrench on the sensor is its opposite (``Hall.sensor_wrench``), the
  convention of ``ft_sensor.arm_payload``;
* the weld ``grasp`` (inactive) between ``servicer/gripper_base`` and ``client/mockup``:
  ``Hall.close_weld`` fixes their relative pose of the moment (the grasp, as in
  ``mujoco_world``);
* gravity on, no wall; contact only pad–bar (the mock-up box has contype 1 and nothing has
  conaffinity 1; pads contype 2, bar conaffinity 2).

qpos = qvel = [client (6), servicer (6), LWR (7), fingers (2)]. Figures:
docs/servicer.md#the-hall
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from oossim_ros.blocks import rotation
from oossim_ros.blocks.robot.arm.description import GRAVITY, ArmDescription, rpy_matrix
from oossim_ros.blocks.servicer.lwr_description import BASE_LINK, TCP_FRAME
from oossim_ros.blocks.servicer.mujoco_world import (BAR_GEOM, CLIENT_BODY, GRASP_WELD,
                                                     GRIPPER_BODY, GraspGeometry, mjcf)
from oossim_ros.blocks.servicer.orbit import HANDLE_FRAME, OrbitModel
from oossim_ros.wire import topics as t

CLIENT = 'client/'
SERVICER = f'{t.SERVICER}/'       # the servicer robot's names in the model: its namespace
KR_ROOT = 'link_1'
MOCKUP_BODY = 'mockup'
SENSOR_SITE = 'ft_sensor'
FORCE_SENSOR, TORQUE_SENSOR = 'ft_force', 'ft_torque'
SERVICER_BASE = ((3.8, 0.0, 0.0), (0.0, 0.0, math.pi))
SENSOR_TO_BASE = ((0.0, 0.0, 0.0), (math.pi, 0.0, 0.0))


def default_handle(mockup_size, standoff: float = 0.05):
    """(xyz, rpy) in S: ``standoff`` off the centre of the +x face of the mock-up box of
    edges ``mockup_size``, handle z = −S x (into the box), handle x = S z (the bar
    vertical), y = S y (the closing axis)."""
    sx, _, sz = mockup_size
    return (sx / 2 + standoff, 0.0, -sz / 2), (0.0, -math.pi / 2, 0.0)


def _quat(rpy) -> np.ndarray:
    return rotation.from_matrix(rpy_matrix(rpy))


def _sync_options(child: mujoco.MjSpec, parent: mujoco.MjSpec) -> None:
    """The parent's options on the child (no attach conflict warnings)."""
    child.option.gravity = parent.option.gravity
    child.option.timestep = parent.option.timestep
    child.option.integrator = parent.option.integrator


def hall_spec(description: ArmDescription = ArmDescription(), orbit: OrbitModel | None = None,
              *, client_base=((0.0, 0.0, 0.0), (0.0, 0.0, 0.0)), servicer_base=SERVICER_BASE,
              sensor_to_base=SENSOR_TO_BASE, handle=None,
              grasp: GraspGeometry = GraspGeometry(), timestep: float = 5e-4,
              integrator: str = 'Euler', joint_limits: bool = True,
              gravity=GRAVITY, armature=None) -> mujoco.MjSpec:
    """The hall's spec (see the module doc); ``orbit`` supplies the LWR description;
    ``armature``: the KR-120s' motor rotor inertias at the joints (6,), as ``ArmPlant``'s."""
    orbit = OrbitModel() if orbit is None else orbit
    handle = default_handle(description.mockup_size) if handle is None else handle
    hall = mujoco.MjSpec()
    hall.modelname = 'oossim_hall'
    hall.compiler.degree = False
    hall.option.gravity = np.asarray(gravity, float)
    hall.option.timestep = float(timestep)
    hall.option.integrator = getattr(mujoco.mjtIntegrator, f'mjINT_{integrator.upper()}')
    hall.option.cone = mujoco.mjtCone.mjCONE_PYRAMIDAL

    # LWR + gripper (+ the bar's parameters) from mujoco_world
    world = mujoco.MjSpec.from_string(mjcf(orbit, joint_limits=joint_limits, grasp=grasp))
    _sync_options(world, hall)
    bar = world.geom(BAR_GEOM)
    bar_fields = {k: np.array(getattr(bar, k)) for k in
                  ('size', 'contype', 'conaffinity', 'condim', 'friction', 'solref', 'solimp')}
    bar_type = bar.type
    world.delete(world.equality(GRASP_WELD))
    world.delete(world.body(CLIENT_BODY))
    base = world.body(BASE_LINK)
    base.pos, base.quat = np.asarray(sensor_to_base[0], float), _quat(sensor_to_base[1])

    for prefix, pose in ((CLIENT, client_base), (SERVICER, servicer_base)):
        kr = mujoco.MjSpec.from_string(description.mjcf(wall_on=False, armature=armature))
        _sync_options(kr, hall)
        kr.delete(kr.geom('wall'))
        mock = kr.body(MOCKUP_BODY)
        if prefix == CLIENT:
            hxyz, hrpy = (np.asarray(a, float) for a in handle)
            mock.add_site(name=HANDLE_FRAME, pos=hxyz, quat=_quat(hrpy))
            g = mock.add_geom(name=BAR_GEOM, type=bar_type, pos=hxyz, quat=_quat(hrpy))
            for k, v in bar_fields.items():
                setattr(g, k, v if v.ndim else v.item())
        else:
            kr.delete(kr.geom('mockup_box'))
            mock.explicitinertial = False
            mock.mass = 0.0
        frame = hall.worldbody.add_frame(pos=np.asarray(pose[0], float), quat=_quat(pose[1]))
        frame.attach_body(kr.body(KR_ROOT), prefix, '')
    hall.body(SERVICER + MOCKUP_BODY).add_frame().attach_body(base, SERVICER, '')
    # the servicer's sensor site on the LWR base, at S: MuJoCo's torque sensor on the
    # massless mock-up body reads wrong once the flange rotates and accelerates (off by
    # N·m against the same site on the LWR base and against Pinocchio's RNEA, which agree
    # to 1e-13); the force and torque sensors follow the site by its name
    hall.delete(hall.site(SERVICER + SENSOR_SITE))
    xyz, rpy = (np.asarray(a, float) for a in sensor_to_base)
    r = rpy_matrix(rpy)
    hall.body(SERVICER + BASE_LINK).add_site(name=SERVICER + SENSOR_SITE, pos=-r.T @ xyz,
                                             quat=rotation.from_matrix(r.T))
    hall.add_equality(name=GRASP_WELD, type=mujoco.mjtEq.mjEQ_WELD,
                      objtype=mujoco.mjtObj.mjOBJ_BODY, name1=SERVICER + GRIPPER_BODY,
                      name2=CLIENT + MOCKUP_BODY, active=0, solref=list(grasp.weld_solref),
                      data=[0.0] * 10 + [1.0, 0.0])
    return hall


class Hall:
    """The compiled hall, its data, index arrays (qpos adr = dof adr: hinges / slides only)
    ``client``, ``servicer`` (6 each), ``arm`` (7), ``fingers`` (2), and the names."""

    ROBOTS = ('client', 'servicer')

    def __init__(self, description: ArmDescription = ArmDescription(),
                 orbit: OrbitModel | None = None, **kwargs):
        self.description = description
        self.orbit = OrbitModel() if orbit is None else orbit
        self.sensor_to_base = kwargs.get('sensor_to_base', SENSOR_TO_BASE)
        self.spec = hall_spec(description, self.orbit, **kwargs)
        self.model = self.spec.compile()
        self.data = mujoco.MjData(self.model)
        m = self.model
        assert m.nq == m.nv, 'no free or ball joint in the hall'

        def adr(names):
            return np.array([m.jnt_qposadr[m.joint(n).id] for n in names])

        kr = [j.name for j in description.joints]
        self.client = adr([CLIENT + n for n in kr])
        self.servicer = adr([SERVICER + n for n in kr])
        self.arm = adr([SERVICER + n for n in self.orbit.arm.joint_names])
        self.fingers = adr([SERVICER + n for n in self.orbit.arm.finger_names])
        self.sites = {r: p + SENSOR_SITE for r, p in zip(self.ROBOTS, (CLIENT, SERVICER))}
        self.sensors = {r: (p + FORCE_SENSOR, p + TORQUE_SENSOR)
                        for r, p in zip(self.ROBOTS, (CLIENT, SERVICER))}
        self.mockup_body = CLIENT + MOCKUP_BODY
        self.handle_site = CLIENT + HANDLE_FRAME
        self.tcp_site = SERVICER + TCP_FRAME
        self.bar_geom = CLIENT + BAR_GEOM
        self.gripper_body = SERVICER + GRIPPER_BODY
        self.weld = m.equality(GRASP_WELD).id
        self.pad_geoms = tuple(SERVICER + n for n in ('pad_left', 'pad_right'))
        self.actuators = np.array([m.actuator(SERVICER + n).id for n in
                                   self.orbit.arm.joint_names + self.orbit.arm.finger_names])

    def set_joints(self, client_q=None, servicer_q=None, arm_q=None) -> None:
        """Positions (None: unchanged); ``arm_q``: 7 LWR joints, optionally + 2 fingers.
        Then mj_forward (velocities as they are)."""
        qpos = self.data.qpos
        if client_q is not None:
            qpos[self.client] = client_q
        if servicer_q is not None:
            qpos[self.servicer] = servicer_q
        if arm_q is not None:
            a = np.asarray(arm_q, float)
            qpos[np.concatenate((self.arm, self.fingers))[:a.shape[0]]] = a
        mujoco.mj_forward(self.model, self.data)

    @property
    def welded(self) -> bool:
        return bool(self.data.eq_active[self.weld])

    def close_weld(self) -> None:
        """Activate the grasp weld at the present relative pose (anchor: the handle point,
        in the mock-up frame), zero residual; mj_forward after it."""
        m, d = self.model, self.data
        mujoco.mj_kinematics(m, d)
        g, c = m.body(self.gripper_body).id, m.body(self.mockup_body).id
        r1, p1 = d.xmat[g].reshape(3, 3), d.xpos[g]
        r2, p2 = d.xmat[c].reshape(3, 3), d.xpos[c]
        anchor = r2.T @ (d.site_xpos[m.site(self.handle_site).id] - p2)
        data = m.eq_data[self.weld]
        data[0:3] = anchor
        data[3:6] = r1.T @ (p2 + r2 @ anchor - p1)
        data[6:10] = rotation.from_matrix(r1.T @ r2)
        d.eq_active[self.weld] = 1
        mujoco.mj_forward(m, d)

    def hold(self) -> None:
        """Static hold: q̇ = q̈ = 0 and qfrc_applied = mj_inverse's forces (gravity, and any
        active constraint forces' balance), then mj_forward."""
        d = self.data
        d.qvel[:] = 0.0
        d.qacc[:] = 0.0
        mujoco.mj_inverse(self.model, d)
        d.qfrc_applied[:] = d.qfrc_inverse
        mujoco.mj_forward(self.model, d)

    def site_pose(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        s = self.data.site(name)
        return s.xpos.copy(), s.xmat.reshape(3, 3).copy()

    def sensor_attitude(self, robot: str) -> np.ndarray:
        """R_ws: the FT sensor site's axes in the world."""
        return self.site_pose(self.sites[robot])[1]

    def sensor_wrench(self, robot: str) -> np.ndarray:
        """[f; τ] the payload (client: mock-up + bar; servicer: LWR + gripper) exerts on the
        sensor of ``robot``, sensor axes, τ about S: minus MuJoCo's reading."""
        f, tq = self.sensors[robot]
        return -np.concatenate((self.data.sensor(f).data, self.data.sensor(tq).data))

    def payload(self):
        """``ArmPayload`` of the LWR on the servicer's sensor, same mount."""
        from oossim_ros.blocks.ft_sensor.arm_payload import ArmPayload
        return ArmPayload(self.orbit.arm, self.sensor_to_base)

    def contacts(self) -> list[tuple[str, str]]:
        """Names of the geom pairs in contact (after mj_forward)."""
        m, d = self.model, self.data
        return [(m.geom(c.geom1).name, m.geom(c.geom2).name) for c in d.contact[:d.ncon]]

    def reach_handle(self, arm_q0, *, iterations: int = 100, damping: float = 1e-3,
                     tol: float = 1e-10) -> tuple[np.ndarray, float]:
        """Damped least-squares IK on the 7 LWR joints (the KR-120s where they are): the
        ``servicer/gripper_tcp`` frame onto ``client/handle`` (position and axes), the joints
        kept in their ranges. Returns (q, final |error|: m and rad stacked); the data left at q."""
        m, d = self.model, self.data
        q = np.array(arm_q0, float)
        lo, hi = m.jnt_range[[m.dof_jntid[i] for i in self.arm]].T
        limited = m.jnt_limited[[m.dof_jntid[i] for i in self.arm]].astype(bool)
        jp, jr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
        tcp, hdl = m.site(self.tcp_site).id, m.site(self.handle_site).id
        err = np.inf
        for _ in range(iterations):
            d.qpos[self.arm] = q
            mujoco.mj_kinematics(m, d)
            mujoco.mj_comPos(m, d)
            rt, rh = d.site_xmat[tcp].reshape(3, 3), d.site_xmat[hdl].reshape(3, 3)
            e = np.concatenate((d.site_xpos[hdl] - d.site_xpos[tcp],
                                0.5 * sum(np.cross(rt[:, k], rh[:, k]) for k in range(3))))
            err = float(np.linalg.norm(e))
            if err < tol:
                break
            mujoco.mj_jacSite(m, d, jp, jr, tcp)
            j = np.vstack((jp, jr))[:, self.arm]
            q = q + j.T @ np.linalg.solve(j @ j.T + damping ** 2 * np.eye(6), e)
            q = np.where(limited, np.clip(q, lo, hi), q)
        mujoco.mj_forward(m, d)
        return q, err
