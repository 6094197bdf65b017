"""One description of the KR-120-class 6R arm + FT sensor + mock-up; URDF and MJCF from it.

Pure module (numpy only). ``ArmDescription`` holds every kinematic and inertial number
once; ``urdf()`` (for ``pinocchio.buildModelFromXML``) and ``mjcf()`` (for MuJoCo) are
both written from it, so the two back-ends cannot disagree on geometry or inertia.
Kinematics: the KR 120 R2500 pro link offsets of ROS-Industrial's ``kuka_kr120_support``,
KUKA's axis senses (world = robot base frame, z up, x forward); frames flange (REP-199
tool0), FT sensor origin S (z back into the flange), ``ft_adapter``, ``mockup``; the
inertias are plausible, not KUKA data.
Joint table, frames and inertia: docs/physics.md#arm-description
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from oossim_ros.blocks import rotation
from oossim_ros.blocks.robot.model_parts import (Inertial, JointLimits, box_inertia,
                                                  mjcf_inertial, num, nums, urdf_inertial)
from oossim_ros.blocks.robot.plant import Payload

GRAVITY = (0.0, 0.0, -9.81)
JOINT_NAMES = ('joint_a1', 'joint_a2', 'joint_a3', 'joint_a4', 'joint_a5', 'joint_a6')
LINK_NAMES = ('link_1', 'link_2', 'link_3', 'link_4', 'link_5', 'link_6')
HOME = (0.0, -math.pi / 2, math.pi / 2, 0.0, 0.0, 0.0)
FLANGE_DOWN = (0.0, -math.pi / 2, math.pi / 2, 0.0, math.pi / 2, 0.0)


def rot_x(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1.0, 0], [-s, 0, c]])


def rot_z(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def rpy_matrix(rpy) -> np.ndarray:
    """URDF convention: R = Rz(yaw)·Ry(pitch)·Rx(roll)."""
    r, p, y = rpy
    return rot_z(y) @ rot_y(p) @ rot_x(r)


def matrix_rpy(m: np.ndarray) -> tuple[float, float, float]:
    """Inverse of ``rpy_matrix`` (pitch in [-π/2, π/2])."""
    pitch = math.atan2(-m[2, 0], math.hypot(m[0, 0], m[1, 0]))
    if abs(abs(pitch) - math.pi / 2) < 1e-12:          # gimbal lock: put it all in yaw
        return 0.0, pitch, math.atan2(-m[0, 1], m[1, 1])
    return math.atan2(m[2, 1], m[2, 2]), pitch, math.atan2(m[1, 0], m[0, 0])


@dataclass(frozen=True)
class ArmJoint:
    """A revolute joint and the link it moves. ``origin``/``rpy``: joint frame in the
    parent link frame; ``axis``: unit rotation axis in the joint frame."""

    name: str
    link: str
    origin: tuple[float, float, float]
    axis: tuple[float, float, float]
    lower: float            # rad
    upper: float            # rad
    velocity: float         # rad/s
    inertial: Inertial
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)


def _sym(diag, ixy=0.0, ixz=0.0, iyz=0.0) -> tuple:
    a = np.diag(np.asarray(diag, float))
    a[0, 1] = a[1, 0] = ixy
    a[0, 2] = a[2, 0] = ixz
    a[1, 2] = a[2, 1] = iyz
    return tuple(map(tuple, a))


def _deg(d: float) -> float:
    return math.radians(d)


KR120_JOINTS: tuple[ArmJoint, ...] = (
    ArmJoint('joint_a1', 'link_1', (0.0, 0.0, 0.675), (0.0, 0.0, -1.0), _deg(-185), _deg(185),
             _deg(136), Inertial(300.0, (0.05, 0.0, -0.15), _sym((21.0, 25.0, 28.0), ixz=1.2))),
    ArmJoint('joint_a2', 'link_2', (0.35, 0.0, 0.0), (0.0, 1.0, 0.0), _deg(-155), _deg(35),
             _deg(130), Inertial(200.0, (0.52, -0.02, 0.04),
                                 _sym((3.5, 29.7, 30.2), ixy=0.3, ixz=-0.8))),
    ArmJoint('joint_a3', 'link_3', (1.15, 0.0, 0.0), (0.0, 1.0, 0.0), _deg(-130), _deg(154),
             _deg(120), Inertial(150.0, (0.2, 0.0, 0.08), _sym((3.5, 22.0, 22.0), ixz=0.5))),
    ArmJoint('joint_a4', 'link_4', (1.0, 0.0, -0.041), (-1.0, 0.0, 0.0), _deg(-350), _deg(350),
             _deg(292), Inertial(60.0, (-0.35, 0.0, 0.0), _sym((0.8, 3.0, 3.0), iyz=0.05))),
    ArmJoint('joint_a5', 'link_5', (0.0, 0.0, 0.0), (0.0, 1.0, 0.0), _deg(-130), _deg(130),
             _deg(258), Inertial(25.0, (0.08, 0.0, 0.0), _sym((0.25, 0.25, 0.2)))),
    ArmJoint('joint_a6', 'link_6', (0.0, 0.0, 0.0), (-1.0, 0.0, 0.0), _deg(-350), _deg(350),
             _deg(284), Inertial(4.0, (0.19, 0.0, 0.0), _sym((0.015, 0.012, 0.012)))),
)
FLANGE_XYZ = (0.215, 0.0, 0.0)                  # in link_6
FLANGE_RPY = (0.0, math.pi / 2, 0.0)            # flange z = link_6 x (tool0)
SENSOR_RPY = (0.0, math.pi, 0.0)                # S in the flange frame: z back into flange


def default_payload(mass: float = 100.0, size=(0.6, 0.6, 0.6)) -> Payload:
    """The CarrierPlant default: uniform box hanging below S (COM at its centre)."""
    size = np.asarray(size, float)
    com = np.array([0.0, 0.0, -size[2] / 2])
    return Payload(mass, com, box_inertia(mass, size))


@dataclass(frozen=True)
class ArmDescription(JointLimits):
    """KR-120-class arm + FT sensor + mock-up box; every number used by both back-ends."""

    joints: tuple[ArmJoint, ...] = KR120_JOINTS
    flange_xyz: tuple[float, float, float] = FLANGE_XYZ
    flange_rpy: tuple[float, float, float] = FLANGE_RPY
    sensor_offset: float = 0.06                  # m, S beyond the flange along its normal
    sensor_rpy: tuple[float, float, float] = SENSOR_RPY
    adapter: Inertial = Inertial(2.0, (0.0, 0.0, 0.03), _sym((0.004, 0.004, 0.006)))
    payload: Payload = field(default_factory=default_payload)
    mockup_size: tuple[float, float, float] = (0.6, 0.6, 0.6)   # box edges; top face at S

    def with_payload(self, payload: Payload, mockup_size=None) -> 'ArmDescription':
        size = self.mockup_size if mockup_size is None else tuple(map(float, mockup_size))
        return replace(self, payload=payload, mockup_size=size)

    # --- derived quantities --------------------------------------------------------------


    def sensor_in_flange(self) -> tuple[np.ndarray, np.ndarray]:
        """(position, rotation) of S in the flange frame."""
        return np.array([0.0, 0.0, self.sensor_offset]), rpy_matrix(self.sensor_rpy)

    def sensor_in_link6(self) -> tuple[np.ndarray, np.ndarray]:
        rf = rpy_matrix(self.flange_rpy)
        p, r = self.sensor_in_flange()
        return np.asarray(self.flange_xyz) + rf @ p, rf @ r

    def box_corners(self) -> np.ndarray:
        """(8, 3) mock-up box corners in S (top face through S, hanging along -z)."""
        sx, sy, sz = self.mockup_size
        return np.array([[x, y, z] for x in (-sx / 2, sx / 2) for y in (-sy / 2, sy / 2)
                         for z in (-sz, 0.0)])

    def forward_kinematics(self, q) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Reference FK in numpy (frames of the links, flange and S, in world)."""
        p, r = np.zeros(3), np.eye(3)
        out = {}
        for j, qi in zip(self.joints, np.asarray(q, float)):
            p = p + r @ np.asarray(j.origin)
            r = r @ rpy_matrix(j.rpy)
            ax = np.asarray(j.axis, float)
            k = np.array([[0, -ax[2], ax[1]], [ax[2], 0, -ax[0]], [-ax[1], ax[0], 0]])
            r = r @ (np.eye(3) + math.sin(qi) * k + (1 - math.cos(qi)) * k @ k)
            out[j.link] = (p.copy(), r.copy())
        rf = rpy_matrix(self.flange_rpy)
        pf, rfl = p + r @ np.asarray(self.flange_xyz), r @ rf
        out['flange'] = (pf, rfl)
        ps, rs = self.sensor_in_flange()
        out['ft_sensor'] = (pf + rfl @ ps, rfl @ rs)
        return out

    # --- URDF ----------------------------------------------------------------------------
    def urdf(self) -> str:
        pay = self.payload
        lines = ['<?xml version="1.0"?>', '<robot name="oossim_kr120">',
                 '  <link name="base_link"/>']
        parent = 'base_link'
        for j in self.joints:
            lines.append(f'  <link name="{j.link}">{urdf_inertial(j.inertial)}</link>')
            lines.append(
                f'  <joint name="{j.name}" type="revolute"><parent link="{parent}"/>'
                f'<child link="{j.link}"/><origin xyz="{nums(j.origin)}" rpy="{nums(j.rpy)}"/>'
                f'<axis xyz="{nums(j.axis)}"/><limit lower="{num(j.lower)}" upper="{num(j.upper)}" '
                f'velocity="{num(j.velocity)}" effort="1e5"/></joint>')
            parent = j.link
        ps, rs = self.sensor_in_flange()
        mock = Inertial(pay.mass, tuple(pay.com), tuple(map(tuple, pay.inertia)))
        lines += [
            '  <link name="flange"/>',
            f'  <joint name="link_6-flange" type="fixed"><parent link="link_6"/>'
            f'<child link="flange"/><origin xyz="{nums(self.flange_xyz)}" '
            f'rpy="{nums(self.flange_rpy)}"/></joint>',
            f'  <link name="ft_adapter">{urdf_inertial(self.adapter)}</link>',
            '  <joint name="flange-ft_adapter" type="fixed"><parent link="flange"/>'
            '<child link="ft_adapter"/><origin xyz="0 0 0" rpy="0 0 0"/></joint>',
            f'  <link name="ft_sensor">{urdf_inertial(mock)}</link>',
            f'  <joint name="ft_adapter-ft_sensor" type="fixed"><parent link="ft_adapter"/>'
            f'<child link="ft_sensor"/><origin xyz="{nums(ps)}" '
            f'rpy="{nums(matrix_rpy(rs))}"/></joint>',
            '</robot>']
        return '\n'.join(lines) + '\n'

    # --- MJCF ----------------------------------------------------------------------------
    def mjcf(self, *, timestep: float = 0.0005, armature=None, wall_x: float = 10.0,
             wall_on: bool = True, solimp: float = 1e-3) -> str:
        """MJCF of the same model. ``armature`` (6,) kg·m² of the motor rotors at the joint;
        the wall is an infinite plane x = ``wall_x`` (normal -x) touching only the box;
        its solref is set on the compiled model (it depends on the compiled inertia)."""
        arm = np.zeros(6) if armature is None else np.asarray(armature, float)
        ind = '  '
        body = []
        depth = 2
        for j, a in zip(self.joints, arm):
            quat = rotation.from_matrix(rpy_matrix(j.rpy))
            body.append(f'{ind * depth}<body name="{j.link}" pos="{nums(j.origin)}" '
                        f'quat="{nums(quat)}">')
            body.append(f'{ind * (depth + 1)}{mjcf_inertial(j.inertial)}')
            body.append(f'{ind * (depth + 1)}<joint name="{j.name}" type="hinge" '
                        f'axis="{nums(j.axis)}" armature="{float(a)!r}"/>')
            depth += 1
        rf = rpy_matrix(self.flange_rpy)
        ps, rs = self.sensor_in_flange()
        pay = self.payload
        i = np.asarray(pay.inertia, float)
        sx, sy, sz = self.mockup_size
        imp = f'{num(solimp)} {num(solimp)} 0.001 0.5 2'
        d = ind * depth
        body += [
            f'{d}<site name="flange" pos="{nums(self.flange_xyz)}" quat="{nums(rotation.from_matrix(rf))}"/>',
            f'{d}<body name="ft_adapter" pos="{nums(self.flange_xyz)}" '
            f'quat="{nums(rotation.from_matrix(rf))}">',
            f'{d}{ind}{mjcf_inertial(self.adapter)}',
            f'{d}{ind}<body name="mockup" pos="{nums(ps)}" quat="{nums(rotation.from_matrix(rs))}">',
            f'{d}{ind * 2}<inertial pos="{nums(pay.com)}" mass="{float(pay.mass)!r}" '
            f'fullinertia="{nums([i[0, 0], i[1, 1], i[2, 2], i[0, 1], i[0, 2], i[1, 2]])}"/>',
            f'{d}{ind * 2}<geom name="mockup_box" type="box" size="{nums([sx / 2, sy / 2, sz / 2])}" '
            f'pos="0 0 {num(-sz / 2)}" contype="1" solimp="{imp}"/>',
            f'{d}{ind * 2}<site name="ft_sensor"/>',
            f'{d}{ind}</body>',
            f'{d}</body>']
        for k in range(len(self.joints)):
            body.append(f'{ind * (depth - 1 - k)}</body>')
        return '\n'.join([
            '<mujoco model="oossim_kr120">',
            '  <compiler angle="radian"/>',
            f'  <option timestep="{float(timestep)!r}" integrator="Euler" '
            f'gravity="{nums(GRAVITY)}"/>',
            '  <default><geom contype="0" conaffinity="0" condim="1"/></default>',
            '  <worldbody>',
            f'    <geom name="wall" type="plane" size="0 0 1" pos="{float(wall_x)!r} 0 0" '
            f'zaxis="-1 0 0" conaffinity="{int(bool(wall_on))}" solimp="{imp}"/>',
            *body,
            '  </worldbody>',
            '  <sensor>',
            '    <force name="ft_force" site="ft_sensor"/>',
            '    <torque name="ft_torque" site="ft_sensor"/>',
            '  </sensor>',
            '</mujoco>']) + '\n'
