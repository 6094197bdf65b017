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
from oossim_ros.blocks.robot.arm.dc_motor import LatencyFifo
from oossim_ros.blocks.robot.mujoco_mockup import MujocoMockup
from oossim_ros.blocks.robot.plant import Payload, Plant
from oossim_ros.blocks.robot.plant import check_number as _number
from oossim_ros.blocks.robot.plant import check_inertia
from oossim_ros.blocks.robot.plant import check_vector as _vector

JOINT_NAMES = ['carrier_x', 'carrier_y', 'carrier_z',
               'carrier_yaw', 'carrier_pitch', 'carrier_roll']
GRAVITY = np.array([0.0, 0.0, -9.81])
LINK_MASS = 1.0                # kg, each carrier link
LINK_INERTIA = 0.01            # kg·m², each carrier link (diagonal)
CONTACT_IMPEDANCE = 1e-3       # constant solimp d of the wall contact
PITCH_LIMIT = math.radians(85.0)

DEFAULTS: dict[str, Any] = dict(
    control_period=0.001,          # s
    substeps=2,                    # physics steps per control period
    mockup_mass=100.0,             # kg
    mockup_size=(0.6, 0.6, 0.6),   # m, box edges (a scalar means a cube)
    mockup_com=(0.0, 0.0, -0.3),   # m, in S (box centre)
    mockup_inertia=None,           # kg·m² about COM; None: uniform box
    contact_enabled=True,
    contact_position=0.315,        # m, world x of the wall face (gap 0.015 m)
    contact_stiffness=2e4,         # N/m
    contact_damping=50.0,          # N·s/m
    servo_kp_lin=3e6,              # N/m
    servo_kd_lin=4e4,              # N·s/m
    servo_kp_rot=6e5,              # N·m/rad
    servo_kd_rot=8e3,              # N·m·s/rad
    initial_position=(0.0, 0.0, 1.5),        # m, S origin in world
    initial_orientation=(1.0, 0.0, 0.0, 0.0),  # S attitude, w, x, y, z
    latency_periods=0,             # command latency of the controller, periods
)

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

    def __init__(self, **params: Any) -> None:
        unknown = set(params) - set(DEFAULTS)
        if unknown:
            raise ValueError(f'unknown parameter(s) {sorted(unknown)}; known: {sorted(DEFAULTS)}')
        p = {**DEFAULTS, **params}
        self.control_period = _number('control_period', p['control_period'], 1e-5, 0.1)
        sub = p['substeps']
        if isinstance(sub, bool) or not isinstance(sub, (int, np.integer)) or not 1 <= sub <= 100:
            raise ValueError(f'parameter substeps={sub!r} must be an integer in [1, 100]')
        self.substeps = int(sub)
        mass = _number('mockup_mass', p['mockup_mass'], 0.0, 1e5, open_lo=True)
        size = p['mockup_size']
        size = _vector('mockup_size', [size] * 3 if np.ndim(size) == 0 else size, 3, 100.0)
        if np.any(size <= 0):
            raise ValueError(f'parameter mockup_size={p["mockup_size"]!r} must be > 0 (m)')
        com = _vector('mockup_com', p['mockup_com'], 3, 100.0)
        inertia = check_inertia(p['mockup_inertia'], mass, size)
        self.contact_enabled = p['contact_enabled']
        if not isinstance(self.contact_enabled, (bool, np.bool_)):
            raise ValueError(f'parameter contact_enabled={self.contact_enabled!r} must be a bool')
        self.contact_enabled = bool(self.contact_enabled)
        wall_x = _number('contact_position', p['contact_position'], -1e4, 1e4)
        self.contact_stiffness = _number('contact_stiffness', p['contact_stiffness'], 0.0, 1e9,
                                         open_lo=True)
        self.contact_damping = _number('contact_damping', p['contact_damping'], 0.0, 1e7)
        kp_lin = _number('servo_kp_lin', p['servo_kp_lin'], 0.0, 1e12, open_lo=True)
        kd_lin = _number('servo_kd_lin', p['servo_kd_lin'], 0.0, 1e12)
        kp_rot = _number('servo_kp_rot', p['servo_kp_rot'], 0.0, 1e12, open_lo=True)
        kd_rot = _number('servo_kd_rot', p['servo_kd_rot'], 0.0, 1e12)
        pos0 = _vector('initial_position', p['initial_position'], 3, 1e4)
        quat0 = _vector('initial_orientation', p['initial_orientation'], 4, 1e3)
        if np.linalg.norm(quat0) < 1e-9:
            raise ValueError('parameter initial_orientation must be a non-zero quaternion '
                             'w, x, y, z')
        quat0 = quat0 / np.linalg.norm(quat0)
        self._r0 = rotation.to_matrix(quat0)
        corners = np.array([[sx, sy, sz] for sx in (-.5, .5) for sy in (-.5, .5)
                            for sz in (-1.0, 0.0)]) * size
        front = float(np.max(pos0[0] + corners @ self._r0.T[:, 0]))
        if self.contact_enabled and wall_x < front:
            raise ValueError(f'parameter contact_position={wall_x!r} is inside the mock-up at '
                             f'start; allowed: >= {front:g} m (front face x)')
        self.contact_position = wall_x
        com.flags.writeable = inertia.flags.writeable = False
        self.payload = Payload(mass, com, inertia)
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
        lat = p['latency_periods']
        if isinstance(lat, bool) or not isinstance(lat, (int, np.integer)) or not 0 <= lat <= 1000:
            raise ValueError(f'parameter latency_periods={lat!r} must be an integer in [0, 1000]')
        self.latency_periods = int(lat)
        self._commands = LatencyFifo(self.latency_periods, np.zeros(6))
        self._p_d = pos0.copy()
        self._q_d = quat0.copy()            # setpoint attitude of S (w, x, y, z)
        self._ang_d = np.zeros(3)           # last hinge setpoint (for unwrapping)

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
    @property
    def time(self) -> float:
        return self._k * self.control_period

    @property
    def step_count(self) -> int:
        return self._k

    @staticmethod
    def _twist(value: Any, name: str) -> np.ndarray:
        t = np.asarray(value, dtype=float).reshape(-1)
        if t.size != 6 or not np.all(np.isfinite(t)):
            raise ValueError(f'{name} must be 6 finite numbers [vx, vy, vz, wx, wy, wz]')
        return t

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
        twist = self._twist(twist6, 'twist6')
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
        self._commands.append(self._twist(cmd_twist6, 'cmd_twist6'))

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
        self.data.xfrc_applied[self._body] = self._twist(wrench_world, 'wrench_world')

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
