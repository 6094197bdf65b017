"""Quaternion and rotation helpers (w, x, y, z; Hamilton product; body-to-world)."""

from __future__ import annotations

import numpy as np


def cross(a, b) -> np.ndarray:
    """a × b of two 3-vectors (np.cross costs ~10 µs a call: this is the loop's)."""
    a0, a1, a2 = float(a[0]), float(a[1]), float(a[2])
    b0, b1, b2 = float(b[0]), float(b[1]), float(b[2])
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def normalize(q: np.ndarray) -> np.ndarray:
    n = float(np.linalg.norm(q))
    if not np.isfinite(n) or n < 1e-12:
        raise ValueError(f'quaternion {q} has no direction')
    return q / n


def multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.array([aw * bw - ax * bx - ay * by - az * bz,
                     aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw])


def to_matrix(q: np.ndarray) -> np.ndarray:
    w, x, y, z = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def from_matrix(r: np.ndarray) -> np.ndarray:
    """Unit quaternion (w ≥ 0) of a rotation matrix (Shepperd's method)."""
    r = np.asarray(r, float).reshape(3, 3)
    t = np.trace(r)
    if t > 0:
        s = 2.0 * np.sqrt(1.0 + t)
        q = np.array([0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s,
                      (r[1, 0] - r[0, 1]) / s])
    else:
        i = int(np.argmax(np.diag(r)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + r[i, i] - r[j, j] - r[k, k])
        q = np.empty(4)
        q[0] = (r[k, j] - r[j, k]) / s
        q[1 + i] = 0.25 * s
        q[1 + j] = (r[j, i] + r[i, j]) / s
        q[1 + k] = (r[k, i] + r[i, k]) / s
    q = q / np.linalg.norm(q)
    return q if q[0] >= 0 else -q


def exp(rotation_vector: np.ndarray) -> np.ndarray:
    """Quaternion of a rotation by |r| about r/|r|."""
    angle = float(np.linalg.norm(rotation_vector))
    if angle < 1e-12:
        return normalize(np.concatenate(([1.0], 0.5 * rotation_vector)))
    axis = rotation_vector / angle
    return np.concatenate(([np.cos(angle / 2)], np.sin(angle / 2) * axis))


def integrate_body(q: np.ndarray, omega_body: np.ndarray, dt: float) -> np.ndarray:
    """Attitude after rotating at constant body rate ω for dt: q ⊗ exp(ω·dt)."""
    return normalize(multiply(q, exp(omega_body * dt)))


def integrate_world(q: np.ndarray, omega_world: np.ndarray, dt: float) -> np.ndarray:
    """Attitude after rotating at constant world-axes rate ω for dt: exp(ω·dt) ⊗ q."""
    return normalize(multiply(exp(omega_world * dt), q))
