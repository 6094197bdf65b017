"""The hall as the plant of the capture: both KR-120s and the servicer's LWR in one world.

Pure module (numpy + mujoco + pinocchio, no ROS). Each KR-120 is an ``ArmPlant`` (its
set-point, IK, latency FIFO and DC-motor servos, unchanged) whose physics is a
``HallRobot``: a view of its 6 joints and its FT-sensor site in the shared ``Hall`` model,
in that robot's own base frame (the client's base is the world; the servicer's stands at
``hall.SERVICER_BASE``): every block of a chain works in its robot's frame, as in the
one-robot graph. One period T (``advance``): both FIFOs give their servo targets, then per
physics substep h = T/substeps both servo banks' joint torques and the arm's held command
(7 joint torques + 2 finger forces, plus the arm's own gravity compensation g(q) on the
moving flange, MuJoCo's actuators, clipped to the torque limits) go into one ``mj_step``; then the output pass (``mj_forward``) and the grasp check: when the
command's phase is ``close``, both fingers are within 0.5 mm of the bar's half-width and
the gripper frame is within 10 mm / 5° of the handle, the weld holds the bar
(``Hall.close_weld``; contact alone did not hold: docs/servicer.md#grasp).
"""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
import pinocchio as pin

from oossim_ros.blocks.robot.arm.description import ArmDescription, rpy_matrix
from oossim_ros.blocks.robot.arm.plant import ArmPlant
from oossim_ros.blocks.robot.plant import as_vector, mockup_payload
from oossim_ros.blocks.servicer.capture import ArmTorques, CaptureController
from oossim_ros.blocks.servicer.hall import SENSOR_TO_BASE, SERVICER_BASE, Hall
from oossim_ros.blocks.servicer.mujoco_world import GraspGeometry
from oossim_ros.blocks.servicer.orbit import OrbitModel, ServicerArm
from oossim_ros.config.blocks import ArmConfig

CLOSE_PHASE = CaptureController.PHASES.index('close')
STABILISE_PHASE = CaptureController.PHASES.index('stabilise')
ARM_PERIOD = 1e-3                   # s, the LWR's joint controller (at most one physics step)
FINGER_MARGIN = 5e-4                 # m beyond the bar's half-width: the fingers are on it
GRASP_REACH = (0.01, math.radians(5.0))   # m, rad: farther off, the fingers miss the bar


class HallRobot:
    """One KR-120 of the hall as an ``ArmPlant``'s physics (``arm.plant._Physics``): its
    joints' q, q̇ and applied torque, its sensor site's outputs, in its base frame
    (position p_b, rotation R_b of the base in the world). ``integrate`` only sets the
    torque: ``HallPlant`` steps the world."""

    def __init__(self, hall: Hall, robot: str, base, averaged: bool = False):
        """``averaged``: ``flange_wrench`` is the mean of the sensor over the last period's
        physics substeps (``HallPlant`` feeds it), not its value at the state."""
        self.hall, self.model, self.data = hall, hall.model, hall.data
        self.averaged = averaged
        self._sum, self._n, self._mean = np.zeros(6), 0, None
        self.idx = getattr(hall, robot)
        m = self.model
        self._site = m.site(hall.sites[robot]).id
        self.body = int(m.site_bodyid[self._site])      # the carried body (client: mock-up)
        f, t = hall.sensors[robot]
        self._adr_f, self._adr_t = (int(m.sensor_adr[m.sensor(n).id]) for n in (f, t))
        self._p_b = np.asarray(base[0], float)
        self._r_b = rpy_matrix(base[1])
        self._ext = np.zeros(6)

    @property
    def q(self) -> np.ndarray:
        return self.data.qpos[self.idx]

    @property
    def v(self) -> np.ndarray:
        return self.data.qvel[self.idx]

    def set_state(self, q, v) -> None:
        self.data.qpos[self.idx] = q
        self.data.qvel[self.idx] = v

    def integrate(self, tau, h) -> None:
        self.data.qfrc_applied[self.idx] = tau

    def forward(self, tau) -> None:
        self.data.qfrc_applied[self.idx] = tau
        mujoco.mj_forward(self.model, self.data)

    def set_contact(self, stiffness: float, damping: float) -> None:
        """No wall in the hall."""

    def set_external_wrench(self, w) -> None:
        self._ext = np.asarray(w, float)          # pushes: not applied in the hall

    def sensor_pose(self) -> tuple[np.ndarray, np.ndarray]:
        d, rb = self.data, self._r_b
        return (rb.T @ (d.site_xpos[self._site] - self._p_b),
                rb.T @ d.site_xmat[self._site].reshape(3, 3))

    def _base_axes(self, six: np.ndarray) -> np.ndarray:
        return np.concatenate((self._r_b.T @ six[:3], self._r_b.T @ six[3:]))

    def tcp_twist(self) -> np.ndarray:
        out = np.empty(6)
        mujoco.mj_objectVelocity(self.model, self.data, mujoco.mjtObj.mjOBJ_SITE, self._site,
                                 out, 0)
        return self._base_axes(np.concatenate((out[3:], out[:3])))

    def tcp_acceleration(self) -> np.ndarray:
        out = np.empty(6)
        mujoco.mj_objectAcceleration(self.model, self.data, mujoco.mjtObj.mjOBJ_SITE,
                                     self._site, out, 0)
        return self._base_axes(np.concatenate((out[3:] + self.model.opt.gravity, out[:3])))

    def _reading(self) -> np.ndarray:
        s = self.data.sensordata
        return -np.concatenate((s[self._adr_f:self._adr_f + 3], s[self._adr_t:self._adr_t + 3]))

    def sample(self) -> None:
        """After an mj_step: its sensor data are those of the substep's start."""
        self._sum += self._reading()
        self._n += 1

    def end_period(self) -> None:
        if self._n:
            self._mean, self._sum, self._n = self._sum / self._n, np.zeros(6), 0

    def flange_wrench(self) -> np.ndarray:
        if self.averaged and self._mean is not None:
            return self._mean.copy()
        return self._reading()

    def mockup_com_world(self) -> np.ndarray:
        return self._r_b.T @ (self.data.xipos[self.body] - self._p_b)

    def contact_wrench_world(self) -> np.ndarray:
        """Not resolved per body in the hall: the client's FT chain measures the grasp."""
        return np.zeros(6)

    def contact_penetration(self) -> tuple[float, int]:
        return 0.0, 0


class HallPlant:
    """The client's and the servicer's ``ArmPlant`` and the LWR in one ``Hall``.

    ``client`` / ``servicer``: the KR-120s' configs (their own base frames; the servicer's
    mock-up is the carried arm: its mass and COM serve the servo design and the gravity
    feed-forward only); ``arm_joints``: the LWR's initial joints (+ 2 finger openings)."""

    def __init__(self, client: ArmConfig, servicer: ArmConfig, arm_joints,
                 grasp: GraspGeometry = GraspGeometry(), joints: ArmTorques | None = None):
        if client.backend != 'mujoco' or servicer.backend != 'mujoco':
            raise ValueError("parameter plant_backend: the hall is a MuJoCo world ('mujoco')")
        if servicer.substeps != client.substeps or servicer.control_period != client.control_period:
            raise ValueError('the two robots of the hall step on one clock (same control_period '
                             'and substeps)')
        size = np.asarray(client.mockup_size, float)
        description = ArmDescription().with_payload(
            mockup_payload(client.mockup_mass, size, client.mockup_com, client.mockup_inertia),
            size)
        self.control_period, self.substeps = client.control_period, client.substeps
        self._h = self.control_period / self.substeps
        self._grasp_geometry = grasp
        self.hall: Hall | None = None

        def view(robot, base, averaged=False):
            def make(desc, h, armature):
                if self.hall is None:
                    self.hall = Hall(description, timestep=h, armature=armature, grasp=grasp)
                return HallRobot(self.hall, robot, base, averaged)
            return make

        self.client = ArmPlant(client, physics=view('client', ((0, 0, 0), (0, 0, 0))))
        arm = as_vector('arm_initial_joints', arm_joints, 9, 10.0)
        self.hall.set_joints(arm_q=arm)
        payload = self.hall.payload()
        servicer = dataclasses.replace(servicer, mockup_mass=payload.mass,
                                       mockup_com=tuple(payload.com(arm[:7])),
                                       contact_enabled=False)
        self.servicer = ArmPlant(servicer, physics=view('servicer', SERVICER_BASE,
                                                        averaged=True))
        self.robots = (self.client, self.servicer)
        h = self.hall
        self._torque_limit = np.concatenate([h.orbit.arm.torque_limit,
                                             [j.effort for j in h.orbit.arm.gripper.finger_joints()]])
        self._gravity = payload       # the LWR's own gravity compensation (its model on S)
        self.latency_periods = self.client.latency_periods
        # the LWR's joint controller on the command's targets, every ARM_PERIOD
        self.joints = ArmTorques(ServicerArm(OrbitModel())) if joints is None else joints
        self._arm_every = max(1, int(round(ARM_PERIOD / self._h)))
        self.targets = np.array(arm, float)            # q_d (7), s_d (2): hold the start
        self.phase = 0
        self.arm_command = np.zeros(9)                 # the controller's torques, forces
        self.grasp_misses = 0                          # closures off the bar
        self._k = 0
        self._forward()

    # --- inputs -----------------------------------------------------------------------------
    def command_arm(self, command) -> None:
        """The arm's command for the next period: q_d (7), finger targets (2), phase."""
        c = as_vector('arm command', command, 10, 100.0)
        self.targets = c[:9].copy()
        self.phase = int(round(c[9]))

    def _arm_torques(self) -> None:
        """The LWR's controller at the present state (``ArmTorques``)."""
        h, d = self.hall, self.hall.data
        s = d.qpos[h.fingers]
        self.arm_command = self.joints(d.qpos[h.arm], d.qvel[h.arm], s, d.qvel[h.fingers],
                                       self.targets[:7], self.targets[7], self.phase ==
                                       STABILISE_PHASE)

    def set_external_wrench(self, wrench_world) -> None:
        """Scripted pushes are not applied in the hall."""

    def gravity_torque(self) -> np.ndarray:
        """g(q): the joint torques (7 + 2 fingers) that hold the LWR against gravity on the
        servicer's flange as it is now: the arm's own controller adds them to the command
        (the capture controller is the orbit's, gravity-free)."""
        h = self.hall
        q = np.concatenate((h.data.qpos[h.arm], h.data.qpos[h.fingers]))
        return self._gravity.joint_gravity(q, h.sensor_attitude('servicer'), h.model.opt.gravity)

    # --- stepping ---------------------------------------------------------------------------
    def advance(self) -> None:
        """One period T of both robots and the arm (the robots' FIFOs give the targets)."""
        m, d = self.hall.model, self.hall.data
        servos = [(r.physics.idx, r.servo_substeps(*r.fifo.pop())) for r in self.robots]
        views = [r.physics for r in self.robots]
        for j in range(self.substeps):
            for idx, torques in servos:
                d.qfrc_applied[idx] = next(torques)
            if j % self._arm_every == 0:
                self._arm_torques()
                self._actuate()
            mujoco.mj_step(m, d)
            if j:                   # the sensors at t + j·h (mj_step's pre-step state)
                for view in views:
                    view.sample()
        for _, torques in servos:
            next(torques, None)                 # the period's end: targets, step count
        self._k += 1
        self._forward()
        for view in views:                      # and at t + T: the mean of S samples
            view.sample()
            view.end_period()
        if not self.hall.welded and self.phase == CLOSE_PHASE:
            self._try_grasp()

    def _actuate(self) -> None:
        """The arm's actuators for the next period: the command + g(q), limited."""
        self.hall.data.ctrl[self.hall.actuators] = np.clip(
            self.arm_command + self.gravity_torque(), -self._torque_limit, self._torque_limit)

    def _forward(self) -> None:
        """The output pass at the present state (the arm's actuators as they act next)."""
        d = self.hall.data
        self._actuate()
        for r in self.robots:
            d.qfrc_applied[r.physics.idx] = r.output_torque()
        mujoco.mj_forward(self.hall.model, d)

    def _try_grasp(self) -> None:
        h = self.hall
        half = self._grasp_geometry.width / 2
        if np.any(h.data.qpos[h.fingers] >= half + FINGER_MARGIN):
            return
        distance, angle = self.handle_error()
        if distance > GRASP_REACH[0] or angle > GRASP_REACH[1]:
            self.grasp_misses += 1
            return
        h.close_weld()

    # --- outputs ----------------------------------------------------------------------------
    def client_contact_force(self) -> list[float]:
        """[f; 0]: the force of the grasp (weld and contacts) on the client mock-up, world
        axes, N (MuJoCo's constraint forces on the body: what the contact-force limit sees)."""
        m, d = self.hall.model, self.hall.data
        mujoco.mj_rnePostConstraint(m, d)
        return [*d.cfrc_ext[self.client.physics.body, 3:].tolist(), 0.0, 0.0, 0.0]

    @property
    def grasped(self) -> bool:
        return self.hall.welded

    def arm_state(self) -> list[float]:
        """ArmState's fields: q (7), q̇ (7), finger openings (2) and rates (2), grasped."""
        h, d = self.hall, self.hall.data
        return [*d.qpos[h.arm], *d.qvel[h.arm], *d.qpos[h.fingers], *d.qvel[h.fingers],
                float(self.grasped)]

    @property
    def limit_events(self) -> dict[str, int]:
        """Both robots' IK limit counts (``client:…``, ``servicer:…``: robot_plant's
        diagnostics) and the closures that missed the bar."""
        out = {f'{name}:{k}': n for name, r in zip(('client', 'servicer'), self.robots)
               for k, n in r.limit_events.items()}
        out['grasp_misses'] = self.grasp_misses
        return out

    def handle_error(self) -> tuple[float, float]:
        """(m, rad) from the gripper frame to the handle frame, truth."""
        h = self.hall
        pt, rt = h.site_pose(h.tcp_site)
        ph, rh = h.site_pose(h.handle_site)
        return float(np.linalg.norm(pt - ph)), float(np.linalg.norm(pin.log3(rt.T @ rh)))


def bus_frame(bus_com) -> pin.SE3:
    """The rendered servicer bus's frame in the servicer's sensor frame S: origin at the bus
    COM ``bus_com`` (S), axes those of S."""
    return pin.SE3(np.eye(3), np.asarray(bus_com, float))


def arm_mount(bus_com) -> pin.SE3:
    """The LWR base in the bus frame (``OrbitModel.arm_mount`` of the facility's geometry)."""
    xyz, rpy = SENSOR_TO_BASE
    return bus_frame(bus_com).actInv(pin.SE3(rpy_matrix(rpy), np.asarray(xyz, float)))


__all__ = ['HallPlant', 'HallRobot', 'arm_mount', 'bus_frame']
