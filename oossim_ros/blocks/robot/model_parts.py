"""What the robot descriptions (the KR-120 arm, the servicer's LWR) share: inertia,
the per-joint limit arrays, pieces of URDF and MJCF text."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Inertial:
    """Rigid-body inertia: mass (kg), COM (m) in the link frame, inertia about the COM in
    the link axes (kg·m²)."""

    mass: float
    com: tuple[float, float, float]
    inertia: tuple[tuple[float, float, float], ...]

    def matrix(self) -> np.ndarray:
        return np.array(self.inertia, float).reshape(3, 3)


class JointLimits:
    """Per-joint arrays of a description whose ``joints`` have name, lower, upper (rad or
    m) and velocity (rad/s or m/s)."""

    joints: tuple

    @property
    def joint_names(self) -> list[str]:
        return [j.name for j in self.joints]

    @property
    def lower(self) -> np.ndarray:
        return np.array([j.lower for j in self.joints])

    @property
    def upper(self) -> np.ndarray:
        return np.array([j.upper for j in self.joints])

    @property
    def velocity_limit(self) -> np.ndarray:
        return np.array([j.velocity for j in self.joints])


def num(x) -> str:
    """A number as text that reads back to the same float."""
    return repr(float(x))


def nums(v) -> str:
    return ' '.join(repr(float(x)) for x in np.asarray(v, float).reshape(-1))


def box_inertia(mass: float, size) -> np.ndarray:
    """Solid box about its centre: I = m/12 · diag(y² + z², x² + z², x² + y²)."""
    sx, sy, sz = size
    return np.diag([sy * sy + sz * sz, sx * sx + sz * sz, sx * sx + sy * sy]) * mass / 12.0


def urdf_inertial(inr: Inertial) -> str:
    i = inr.matrix()
    return (f'<inertial><origin xyz="{nums(inr.com)}" rpy="0 0 0"/>'
            f'<mass value="{num(inr.mass)}"/>'
            f'<inertia ixx="{num(i[0, 0])}" ixy="{num(i[0, 1])}" ixz="{num(i[0, 2])}" '
            f'iyy="{num(i[1, 1])}" iyz="{num(i[1, 2])}" izz="{num(i[2, 2])}"/></inertial>')


def mjcf_inertial(inr: Inertial) -> str:
    i = inr.matrix()
    return (f'<inertial pos="{nums(inr.com)}" mass="{num(inr.mass)}" '
            f'fullinertia="{nums([i[0, 0], i[1, 1], i[2, 2], i[0, 1], i[0, 2], i[1, 2]])}"/>')
