"""MuJoCo carrier plant: a position-servoed 6-DoF mechanism carrying the mock-up.

Pure module (numpy + mujoco, no ROS). The MJCF is generated from the parameters: slides
x, y, z and hinges yaw, pitch, roll, all at the FT sensor origin S (flange attitude
R = Rz(yaw)·Ry(pitch)·Rx(roll), sensor frame R·R0, R0 = initial_orientation; pitch held
within ±85°); the mock-up box hangs below S; the wall is the plane x = ``contact_position``
(normal -x, frictionless, solref as in ``mujoco_mockup``). Servo per physics substep
h = T/substeps on the setpoint pose integrated from the held command twist:
    tau = Kp (q_d - q) + Kd (q̇_d - q̇) + qfrc_bias,   q_d by analytic IK
Sign: ``flange_wrench`` is the wrench of the mock-up on the flange.
Model, servo realisation and default modes: docs/physics.md#carrier-plant
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import mujoco
import numpy as np

from oossim_ros.blocks import rotation
from oossim_ros.blocks.robot.latency import LatencyFifo
from oossim_ros.blocks.robot.mujoco_mockup import MujocoMockup
from oossim_ros.blocks.robot.plant import Plant, as_twist, mockup_payload
from oossim_ros.config.blocks import CarrierConfig

JOINT_NAMES = ['carrier_x', 'carrier_y', 'carrier_z',
               'carrier_yaw', 'carrier_pitch', 'carrier_roll']
GRAVITY = np.array([0.0, 0.0, -9.81])
LINK_MASS = 1.0                # kg, each carrier link
LINK_INERTIA = 0.01            # kg·m², each carrier link (diagonal)
CONTACT_IMPEDANCE = 1e-3       # constant solimp d of the wall contact
PITCH_LIMIT = math.radians(85.0)

_MJCF = """<mujoco model="oossim_carrier">
  <option timestep="{h!r}" integrator="implicitfast" gravity="{g}"/>
  <default><geom contype="0" conaffinity="0" condim="1"/></default>
  <worldbody>
    <geom name="wall" type="plane" size="0 0 1" pos="{wall_x!r} 0 0" zaxis="-1 0 0"
          conaffinity="{wall_on}" solimp="{imp!r} {imp!r} 0.001 0.5 2"/>
    <body name="link_x">
      <joint name="carrier_x" type="slide" axis="1 0 0"/>{link}
      <body name="link_y">
        <joint name="carrier_y" type="slide" axis="0 1 0"/>{link}
        <body name="link_z">
          <joint name="carrier_z" type="slide" axis="0 0 1"/>{link}
          <body name="link_yaw">
            <joint name="carrier_yaw" type="hinge" axis="0 0 1"/>{link}
            <body name="link_pitch">
              <joint name="carrier_pitch" type="hinge" axis="0 1 0"/>{link}
              <body name="flange">
                <joint name="carrier_roll" type="hinge" axis="1 0 0"/>{link}
                <body name="mockup" quat="{quat}">
                  <inertial pos="{com}" mass="{mass!r}" fullinertia="{inertia}"/>
                  <geom name="mockup_box" type="box" size="{half}" pos="0 0 {box_z!r}"
                        contype="1" solimp="{imp!r} {imp!r} 0.001 0.5 2"/>
                  <site name="ft_sensor"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>{actuators}
  </actuator>
  <sensor>
    <force name="ft_force" site="ft_sensor"/>
    <torque name="ft_torque" site="ft_sensor"/>
  </sensor>
</mujoco>
"""


def _fmt(v: Sequence[float]) -> str:
    return ' '.join(repr(float(x)) for x in v)


def _zyx(r: np.ndarray) -> tuple[float, float, float]:
    """(yaw, pitch, roll) with r = Rz(yaw)·Ry(pitch)·Rx(roll)."""
    pitch = math.atan2(-r[2, 0], math.hypot(r[2, 1], r[2, 2]))
    return math.atan2(r[1, 0], r[0, 0]), pitch, math.atan2(r[2, 1], r[2, 2])


def _rates_from_omega(yaw: float, pitch: float, w: np.ndarray) -> tuple[float, float, float]:
    """ZYX angle rates giving world angular velocity w (inverse of J_ω)."""
    cy, sy, cp, sp = math.cos(yaw), math.sin(yaw), math.cos(pitch), math.sin(pitch)
    roll_rate = (cy * w[0] + sy * w[1]) / cp
    return w[2] + sp * roll_rate, -sy * w[0] + cy * w[1], roll_rate


def _unwrap(angle: float, near: float) -> float:
    return angle + 2.0 * math.pi * round((near - angle) / (2.0 * math.pi))


class CarrierPlant(MujocoMockup, Plant):
    """MuJoCo 6-DoF carrier + mock-up + wall; see the module docstring (outputs and wall
    calibration: ``mujoco_mockup``)."""

    joint_names: list[str]

    def __init__(self, config: CarrierConfig) -> None:
        c = self.config = config
        self.control_period, self.substeps = c.control_period, c.substeps
        mass = c.mockup_mass
        size = np.asarray(c.mockup_size, dtype=float)
        self.payload = mockup_payload(mass, size, c.mockup_com, c.mockup_inertia)
        com, inertia = self.payload.com, self.payload.inertia
        self.contact_enabled = c.contact_enabled
        wall_x = c.contact_position
        self.contact_stiffness, self.contact_damping = c.contact_stiffness, c.contact_damping
        kp_lin, kd_lin = c.servo_kp_lin, c.servo_kd_lin
        kp_rot, kd_rot = c.servo_kp_rot, c.servo_kd_rot
        pos0 = np.asarray(c.initial_position, dtype=float)
        quat0 = np.asarray(c.initial_orientation, dtype=float)
        quat0 = quat0 / np.linalg.norm(quat0)
        self._r0 = rotation.to_matrix(quat0)
        corners = np.array([[sx, sy, sz] for sx in (-.5, .5) for sy in (-.5, .5)
                            for sz in (-1.0, 0.0)]) * size
        front = float(np.max(pos0[0] + corners @ self._r0.T[:, 0]))
        if self.contact_enabled and wall_x < front:
            raise ValueError(f'parameter contact_position={wall_x!r} is inside the mock-up at '
                             f'start; allowed: >= {front:g} m (front face x)')
        self.contact_position = wall_x
        self.mockup_size = size

        self._h = self.control_period / self.substeps
        xml = _MJCF.format(
            h=float(self._h), g=_fmt(GRAVITY), wall_x=float(wall_x), wall_on=int(self.contact_enabled),
            imp=CONTACT_IMPEDANCE, quat=_fmt(quat0), com=_fmt(com), mass=float(mass),
            link=(f'\n<inertial pos="0 0 0" mass="{LINK_MASS!r}" '
                  f'diaginertia="{_fmt([LINK_INERTIA] * 3)}"/>'),
            half=_fmt(size / 2), box_z=float(-size[2] / 2),
            inertia=_fmt([inertia[0, 0], inertia[1, 1], inertia[2, 2],
                          inertia[0, 1], inertia[0, 2], inertia[1, 2]]),
            actuators=''.join(
                f'\n    <general name="servo_{j}" joint="{j}" gainprm="{kp!r}" '
                f'biastype="affine" biasprm="0 {-kp!r} {-kd!r}"/>'
                for j, kp, kd in zip(JOINT_NAMES, [kp_lin] * 3 + [kp_rot] * 3,
                                     [kd_lin] * 3 + [kd_rot] * 3)))
        self.model = mujoco.MjModel.from_xml_string(xml)
        self.data = mujoco.MjData(self.model)
        self.joint_names = list(JOINT_NAMES)
        self._bind_mockup(CONTACT_IMPEDANCE)
        self.set_contact(self.contact_stiffness, self.contact_damping)

        self.servo_gains = dict(kp_lin=kp_lin, kd_lin=kd_lin, kp_rot=kp_rot, kd_rot=kd_rot)
        self._kp = np.array([kp_lin] * 3 + [kp_rot] * 3)
        self._kd = np.array([kd_lin] * 3 + [kd_rot] * 3)
        self.data.qpos[:3] = pos0
        self._hold()
        self._check_servo_stability()
        self._k = 0
        self.latency_periods = c.latency_periods
        self._commands = LatencyFifo(self.latency_periods, np.zeros(6))
        self._p_d = pos0.copy()
        self._q_d = quat0.copy()            # setpoint attitude of S (w, x, y, z)
        self._ang_d = np.zeros(3)           # last hinge setpoint (for unwrapping)

    @classmethod
    def from_params(cls, **values: Any) -> CarrierPlant:
        """The plant of ``CarrierConfig.from_values(values)`` (the schema's defaults)."""
        return cls(CarrierConfig.from_values(values))

    # --- construction helpers -------------------------------------------------------------
    def _check_servo_stability(self) -> None:
        """The discretised servo (mass matrix at the start) must stay stable with both gains
        doubled (gain margin 2)."""
        mass = np.zeros((6, 6))
        mujoco.mj_fullM(self.model, self.data, mass)
        h, eye = self._h, np.eye(6)
        # implicitfast: v⁺ = v + h (M + h·Kd)⁻¹ (−Kp·x − Kd·v),  x⁺ = x + h·v⁺
        solve = np.linalg.inv(mass + h * np.diag(2 * self._kd))
        kp, kd = h * solve * (2 * self._kp), h * solve * (2 * self._kd)
        step = np.block([[eye - h * kp, h * (eye - kd)], [-kp, eye - kd]])
        rho = float(np.max(np.abs(np.linalg.eigvals(step))))
        if rho >= 1.0:
            raise ValueError(f'servo gains servo_kp_lin/kd_lin/kp_rot/kd_rot too stiff for the '
                             f'physics step {h:g} s (spectral radius {rho:.3f} with doubled '
                             'gains); allowed: stable with gain margin 2 '
                             '(lower the gains or raise substeps)')

    # --- Plant API --------------------------------------------------------------------------
    def _hinge_setpoint(self, r_sensor: np.ndarray) -> np.ndarray:
        yaw, pitch, roll = _zyx(r_sensor @ self._r0.T)
        if abs(pitch) > PITCH_LIMIT:
            raise RuntimeError(f'carrier pitch setpoint {math.degrees(pitch):.1f} deg beyond '
                               f'±{math.degrees(PITCH_LIMIT):.0f} deg (wrist singularity)')
        yaw = _unwrap(yaw, self._ang_d[0])
        roll = _unwrap(roll, self._ang_d[2])
        return np.array([yaw, pitch, roll])

    def _joint_rates(self, ang: np.ndarray, twist: np.ndarray) -> np.ndarray:
        return np.concatenate((twist[:3], _rates_from_omega(ang[0], ang[1], twist[3:])))

    def set_velocity(self, twist6: Sequence[float]) -> None:
        """Joints (and setpoint) move at ``twist6`` now; the setpoint restarts at the pose."""
        twist = as_twist('twist6', twist6)
        d = self.data
        self._ang_d = d.qpos[3:6].copy()
        d.qvel[:] = self._joint_rates(self._ang_d, twist)
        self._p_d = d.qpos[:3].copy()
        self._hold()
        self._q_d = rotation.from_matrix(self.sensor_pose()[1])
        self._commands.fill(twist.copy())      # steady motion: the pending commands too

    def _hold(self) -> None:
        """Forward the current state with the servo force of zero tracking error."""
        mujoco.mj_forward(self.model, self.data)
        self.data.ctrl[:] = self.data.qpos + self._kd / self._kp * self.data.qvel
        self.data.qfrc_applied[:] = self.data.qfrc_bias
        mujoco.mj_forwardSkip(self.model, self.data, mujoco.mjtStage.mjSTAGE_VEL, 0)

    def _servo(self, p_d: np.ndarray, quat_d: np.ndarray, cmd: np.ndarray) -> None:
        """Joint servo inputs for the setpoint (needs the position/velocity stages)."""
        ang = self._hinge_setpoint(rotation.to_matrix(quat_d))
        self._ang_d = ang
        q_d = np.concatenate((p_d, ang))
        self.data.ctrl[:] = q_d + self._kd / self._kp * self._joint_rates(ang, cmd)
        self.data.qfrc_applied[:] = self.data.qfrc_bias    # gravity + Coriolis compensation

    def command(self, cmd_twist6: Sequence[float]) -> None:
        """The command twist of the next period, applied ``latency_periods`` advances later."""
        self._commands.append(as_twist('cmd_twist6', cmd_twist6))

    def advance(self) -> None:
        """Advance one control period T with the oldest pending command twist held."""
        cmd = self._commands.pop()
        m, d, h = self.model, self.data, self._h
        v, w = cmd[:3], cmd[3:]
        q_end = rotation.multiply(rotation.exp(w * self.control_period), self._q_d)
        q_end /= np.linalg.norm(q_end)
        self._hinge_setpoint(rotation.to_matrix(q_end))     # raises before any state change
        for j in range(self.substeps):               # setpoint at the start of each substep
            self._servo(self._p_d + v * (j * h), rotation.multiply(rotation.exp(w * (j * h)), self._q_d),
                        cmd)
            mujoco.mj_step2(m, d)
            mujoco.mj_step1(m, d)
        self._p_d = self._p_d + v * self.control_period
        self._q_d = q_end
        self._servo(self._p_d, self._q_d, cmd)       # outputs: setpoint of now, command held
        mujoco.mj_forwardSkip(m, d, mujoco.mjtStage.mjSTAGE_VEL, 0)
        self._k += 1

    def set_contact(self, stiffness: float, damping: float) -> None:
        """The wall's stiffness (N/m) and damping (N·s/m) from the next period on."""
        self.contact_stiffness, self.contact_damping = float(stiffness), float(damping)
        super().set_contact(stiffness, damping)

    def set_external_wrench(self, wrench_world: Sequence[float]) -> None:
        """Extra push on the mock-up COM, [f, τ] world axes (held until changed)."""
        self.data.xfrc_applied[self._body] = as_twist('wrench_world', wrench_world)

    def joint_positions(self) -> np.ndarray:
        return self.data.qpos.copy()

    def joint_velocities(self) -> np.ndarray:
        return self.data.qvel.copy()

    def tcp_pose(self) -> tuple[np.ndarray, np.ndarray]:
        p, r = self.sensor_pose()
        return p, rotation.from_matrix(r)

    def setpoint_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Integrated Cartesian setpoint of S: position (3,) m, quaternion w, x, y, z."""
        return self._p_d.copy(), self._q_d.copy()
