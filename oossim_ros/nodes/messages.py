"""Conversions between geometry messages and numpy vectors; input validity checks."""

from __future__ import annotations

import numpy as np
from geometry_msgs.msg import (AccelStamped, PoseStamped, TwistStamped, Vector3Stamped,
                               WrenchStamped)

_NS = 1_000_000_000
MAX_ABS = 1e6   # larger magnitudes (N, m/s, m, ...) are absurd in every field of the graph


def stamp_ns(msg) -> int:
    s = msg.header.stamp
    return s.sec * _NS + s.nanosec


def set_stamp(msg, ns: int, frame: str) -> None:
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(ns, _NS)
    msg.header.frame_id = frame


def valid(vec: np.ndarray) -> bool:
    """Finite and of sane magnitude: anything else is rejected, never integrated."""
    return bool(np.all(np.isfinite(vec)) and np.all(np.abs(vec) < MAX_ABS))


def _vec6(a, b) -> np.ndarray:
    return np.array([a.x, a.y, a.z, b.x, b.y, b.z])


def _set6(a, b, vec) -> None:
    a.x, a.y, a.z, b.x, b.y, b.z = (float(x) for x in vec)


def wrench_vec(msg: WrenchStamped) -> np.ndarray:
    return _vec6(msg.wrench.force, msg.wrench.torque)


def twist_vec(msg: TwistStamped) -> np.ndarray:
    return _vec6(msg.twist.linear, msg.twist.angular)


def accel_vec(msg: AccelStamped) -> np.ndarray:
    return _vec6(msg.accel.linear, msg.accel.angular)


def pose_vecs(msg: PoseStamped) -> tuple[np.ndarray, np.ndarray]:
    p, q = msg.pose.position, msg.pose.orientation
    return np.array([p.x, p.y, p.z]), np.array([q.w, q.x, q.y, q.z])


def wrench_msg(vec, ns: int, frame: str) -> WrenchStamped:
    m = WrenchStamped()
    set_stamp(m, ns, frame)
    _set6(m.wrench.force, m.wrench.torque, vec)
    return m


def twist_msg(vec, ns: int, frame: str) -> TwistStamped:
    m = TwistStamped()
    set_stamp(m, ns, frame)
    _set6(m.twist.linear, m.twist.angular, vec)
    return m


def accel_msg(vec, ns: int, frame: str) -> AccelStamped:
    m = AccelStamped()
    set_stamp(m, ns, frame)
    _set6(m.accel.linear, m.accel.angular, vec)
    return m


def pose_msg(position, quat_wxyz, ns: int, frame: str) -> PoseStamped:
    m = PoseStamped()
    set_stamp(m, ns, frame)
    p, q = m.pose.position, m.pose.orientation
    p.x, p.y, p.z = (float(x) for x in position)
    q.w, q.x, q.y, q.z = (float(x) for x in quat_wxyz)
    return m


def vector3_msg(x: float, y: float, z: float, ns: int, frame: str) -> Vector3Stamped:
    m = Vector3Stamped()
    set_stamp(m, ns, frame)
    m.vector.x, m.vector.y, m.vector.z = float(x), float(y), float(z)
    return m
