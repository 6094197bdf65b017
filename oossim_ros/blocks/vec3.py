"""3-vectors and 3×3 matrices on Python floats: the per-step form of the blocks' math. Pure.

A numpy call on a 3-vector costs ~1 µs, a float operation ~50 ns, so the 1 kHz paths
use these. Vectors are tuples (or any sequence) of 3 floats, matrices 9 floats row-major;
``quat_matrix`` takes a unit quaternion w, x, y, z.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

Vec = Sequence[float]


def cross(a: Vec, b: Vec) -> tuple[float, float, float]:
    """a × b."""
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def dot(a: Vec, b: Vec) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def norm(a: Vec) -> float:
    return math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])


def mat_vec(m: Vec, v: Vec) -> tuple[float, float, float]:
    """M·v."""
    x, y, z = v[0], v[1], v[2]
    return (m[0] * x + m[1] * y + m[2] * z, m[3] * x + m[4] * y + m[5] * z,
            m[6] * x + m[7] * y + m[8] * z)


def mat_t_vec(m: Vec, v: Vec) -> tuple[float, float, float]:
    """Mᵀ·v."""
    x, y, z = v[0], v[1], v[2]
    return (m[0] * x + m[3] * y + m[6] * z, m[1] * x + m[4] * y + m[7] * z,
            m[2] * x + m[5] * y + m[8] * z)


def quat_matrix(q: Vec) -> tuple[float, ...]:
    """Rotation matrix (row-major) of the unit quaternion q = (w, x, y, z)."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    return (1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
            2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
            2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y))


def unit_quat(q: Vec) -> tuple[float, float, float, float]:
    """q / |q| (ValueError if it has no direction)."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if not n > 1e-12 or not math.isfinite(n):
        raise ValueError(f'quaternion {tuple(q)} has no direction')
    return (w / n, x / n, y / n, z / n)


def rotated_inertia_times(r: Vec, inertia: Vec, v: Vec) -> tuple[float, float, float]:
    """I_w·v with I_w = R·I·Rᵀ (I in the rotated frame, row-major): R·(I·(Rᵀ·v))."""
    return mat_vec(r, mat_vec(inertia, mat_t_vec(r, v)))


def quat_multiply(a: Vec, b: Vec) -> tuple[float, float, float, float]:
    """Hamilton product a ⊗ b."""
    aw, ax, ay, az = a[0], a[1], a[2], a[3]
    bw, bx, by, bz = b[0], b[1], b[2], b[3]
    return (aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw)


def quat_exp(r: Vec) -> tuple[float, float, float, float]:
    """Unit quaternion of a rotation by |r| about r/|r|."""
    angle = norm(r)
    if angle < 1e-12:
        return unit_quat((1.0, 0.5 * r[0], 0.5 * r[1], 0.5 * r[2]))
    s = math.sin(angle / 2) / angle
    return (math.cos(angle / 2), s * r[0], s * r[1], s * r[2])


def quat_integrate_body(q: Vec, omega_body: Vec, dt: float) -> tuple[float, float, float, float]:
    """Attitude after rotating at constant body rate ω for dt: q ⊗ exp(ω·dt), unit."""
    return unit_quat(quat_multiply(q, quat_exp((omega_body[0] * dt, omega_body[1] * dt,
                                                omega_body[2] * dt))))
