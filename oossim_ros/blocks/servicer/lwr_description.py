"""One description of the servicer's 7R LWR4+-class arm and its parallel gripper; URDF from it.

Pure module (numpy only). ``LwrDescription`` holds every kinematic, inertial and limit
number once (the impedance controller, the IK and the orbit model read the limits here);
``urdf()`` / ``urdf_elements()`` write the URDF that Pinocchio builds.
Kinematics: the public KUKA LWR4+ figures, all joint axes through one line at q = 0 (arm
straight along the base z): base→J2 0.31 m, J2→J4 0.40 m, J4→J6 0.39 m, J6→flange
0.078 m; axes z, −y, z, y, z, −y, z. Masses: ~16.4 kg arm (base 2 kg), cylinder-shell
inertias of the link housings — plausible, not KUKA data. Gripper: a 0.8 kg body on the
flange, two 0.1 kg prismatic fingers closing along its y axis, the ``gripper_tcp`` frame
midway between the finger pads (z: approach direction, out of the flange).
Model and numbers: docs/servicer.md#arm-and-gripper
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from oossim_ros.blocks.robot.model_parts import (Inertial, JointLimits, box_inertia, nums,
                                                  urdf_inertial)

BASE_LINK = 'lwr_link_0'
FLANGE_FRAME = 'lwr_flange'
TCP_FRAME = 'gripper_tcp'


def cylinder(mass: float, radius: float, length: float, com) -> Inertial:
    """Solid cylinder along z (a link housing): I_xx = I_yy = m(3r² + L²)/12, I_zz = m r²/2."""
    t = mass * (3 * radius * radius + length * length) / 12.0
    a = mass * radius * radius / 2.0
    return Inertial(mass, tuple(map(float, com)), ((t, 0.0, 0.0), (0.0, t, 0.0), (0.0, 0.0, a)))


def box(mass: float, size, com) -> Inertial:
    i = box_inertia(mass, size)
    return Inertial(mass, tuple(map(float, com)), tuple(map(tuple, i)))


@dataclass(frozen=True)
class Joint:
    """A joint and the link it moves; ``origin``: joint frame in the parent link frame (no
    rotation: every LWR frame is parallel to the base at q = 0); ``axis`` unit, joint frame.
    Limits: position rad or m, ``velocity`` rad/s or m/s, ``effort`` N·m or N."""

    name: str
    parent: str
    link: str
    kind: str                       # 'revolute' | 'prismatic'
    origin: tuple[float, float, float]
    axis: tuple[float, float, float]
    lower: float
    upper: float
    velocity: float
    effort: float
    inertial: Inertial


def _deg(d: float) -> float:
    return math.radians(d)


def _lwr_joints() -> tuple[Joint, ...]:
    # (origin z in the parent link, axis, ±limit °, velocity °/s, torque N·m, link inertial)
    rows = (
        (0.11, (0, 0, 1), 170, 110, 176, cylinder(2.7, 0.065, 0.20, (0, -0.015, 0.12))),
        (0.20, (0, -1, 0), 120, 110, 176, cylinder(2.7, 0.065, 0.20, (0, 0.015, 0.08))),
        (0.20, (0, 0, 1), 170, 128, 100, cylinder(2.7, 0.065, 0.20, (0, 0.015, 0.12))),
        (0.20, (0, 1, 0), 120, 128, 100, cylinder(2.7, 0.065, 0.20, (0, -0.015, 0.08))),
        (0.20, (0, 0, 1), 170, 204, 100, cylinder(1.7, 0.055, 0.19, (0, 0.01, 0.11))),
        (0.19, (0, -1, 0), 120, 184, 38, cylinder(1.6, 0.055, 0.08, (0, 0.005, 0.01))),
        (0.0, (0, 0, 1), 170, 184, 38, cylinder(0.3, 0.04, 0.03, (0, 0, 0.065))),
    )
    out, parent = [], BASE_LINK
    for k, (z, axis, lim, vel, eff, inr) in enumerate(rows, start=1):
        link = f'lwr_link_{k}'
        out.append(Joint(f'lwr_a{k}', parent, link, 'revolute', (0.0, 0.0, z),
                         tuple(map(float, axis)), -_deg(lim), _deg(lim), _deg(vel), float(eff),
                         inr))
        parent = link
    return tuple(out)


LWR_JOINTS = _lwr_joints()


@dataclass(frozen=True)
class GripperSpec:
    """Parallel gripper on the flange. Finger joint value s: distance of each finger pad from
    the gripper's mid-plane (half-opening), s ∈ [0, ``stroke``]."""

    body: Inertial = box(0.8, (0.08, 0.14, 0.09), (0.0, 0.0, 0.045))
    finger: Inertial = box(0.1, (0.02, 0.015, 0.06), (0.0, 0.0, 0.03))
    finger_z: float = 0.09          # m, finger joints' origin along the gripper z
    tcp_z: float = 0.13             # m, gripper_tcp along the gripper z (mid-pads)
    stroke: float = 0.045           # m, fully open half-opening
    speed: float = 0.1              # m/s finger velocity limit
    force: float = 80.0             # N finger force limit

    def finger_joints(self) -> tuple[Joint, ...]:
        return tuple(
            Joint(f'finger_{side}', 'gripper_base', f'finger_{side}', 'prismatic',
                  (0.0, 0.0, self.finger_z), (0.0, sign, 0.0), 0.0, self.stroke, self.speed,
                  self.force, self.finger)
            for side, sign in (('left', 1.0), ('right', -1.0)))


def _fixed(name: str, parent: str, child: str, xyz) -> str:
    return (f'  <joint name="{name}" type="fixed"><parent link="{parent}"/>'
            f'<child link="{child}"/><origin xyz="{nums(xyz)}" rpy="0 0 0"/></joint>')


def _moving(joints) -> list[str]:
    lines = []
    for j in joints:
        lines.append(f'  <link name="{j.link}">{urdf_inertial(j.inertial)}</link>')
        lines.append(
            f'  <joint name="{j.name}" type="{j.kind}"><parent link="{j.parent}"/>'
            f'<child link="{j.link}"/><origin xyz="{nums(j.origin)}" rpy="0 0 0"/>'
            f'<axis xyz="{nums(j.axis)}"/><limit lower="{j.lower!r}" upper="{j.upper!r}" '
            f'velocity="{j.velocity!r}" effort="{j.effort!r}"/></joint>')
    return lines


@dataclass(frozen=True)
class LwrDescription(JointLimits):
    """LWR4+-class arm + parallel gripper; the one home of its numbers and limits."""

    joints: tuple[Joint, ...] = LWR_JOINTS
    base: Inertial = cylinder(2.0, 0.07, 0.11, (0.0, 0.0, 0.055))
    flange_offset: float = 0.078    # m, J6/J7 → flange along link 7's z
    gripper: GripperSpec = GripperSpec()


    @property
    def finger_names(self) -> list[str]:
        return [j.name for j in self.gripper.finger_joints()]


    @property
    def torque_limit(self) -> np.ndarray:
        return np.array([j.effort for j in self.joints])

    @property
    def arm_mass(self) -> float:
        return self.base.mass + sum(j.inertial.mass for j in self.joints)

    @property
    def mass(self) -> float:
        """Arm + gripper (kg)."""
        g = self.gripper
        return self.arm_mass + g.body.mass + 2 * g.finger.mass

    def urdf_elements(self) -> list[str]:
        """The links and joints, rooted at ``BASE_LINK`` (to be mounted by a parent URDF)."""
        g = self.gripper
        lines = [f'  <link name="{BASE_LINK}">{urdf_inertial(self.base)}</link>']
        lines += _moving(self.joints)
        lines += [f'  <link name="{FLANGE_FRAME}"/>',
                  _fixed('lwr_link_7-flange', self.joints[-1].link, FLANGE_FRAME,
                         (0, 0, self.flange_offset)),
                  f'  <link name="gripper_base">{urdf_inertial(g.body)}</link>',
                  _fixed('flange-gripper_base', FLANGE_FRAME, 'gripper_base', (0, 0, 0)),
                  f'  <link name="{TCP_FRAME}"/>',
                  _fixed('gripper_base-tcp', 'gripper_base', TCP_FRAME, (0, 0, g.tcp_z))]
        return lines + _moving(g.finger_joints())

    def urdf(self) -> str:
        """Stand-alone URDF of the arm + gripper, fixed base ``BASE_LINK``."""
        return '\n'.join(['<?xml version="1.0"?>', '<robot name="lwr4_gripper">',
                          *self.urdf_elements(), '</robot>']) + '\n'
