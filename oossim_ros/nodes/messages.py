"""Conversions between geometry messages and numpy vectors; input validity checks."""

from __future__ import annotations

import numpy as np
from geometry_msgs.msg import (AccelStamped, PoseStamped, TwistStamped, Vector3Stamped,
                               WrenchStamped)

_NS = 1_000_000_000
MAX_ABS = 1e9   # larger magnitudes are absurd in every field of the graph


def stamp_ns(msg) -> int:
    s = msg.header.stamp
    return s.sec * _NS + s.nanosec


def set_stamp(msg, ns: int, frame: str) -> None:
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(ns, _NS)
    msg.header.frame_id = frame


def valid(vec: np.ndarray) -> bool:
    """Finite and of sane magnitude: anything else is rejected, never integrated."""
    return bool(np.all(np.isfinite(vec)) and np.all(np.abs(vec) < MAX_ABS))


def wrench_vec(msg: WrenchStamped) -> np.ndarray:
    f, t = msg.wrench.force, msg.wrench.torque
    return np.array([f.x, f.y, f.z, t.x, t.y, t.z])


def twist_vec(msg: TwistStamped) -> np.ndarray:
    v, w = msg.twist.linear, msg.twist.angular
    return np.array([v.x, v.y, v.z, w.x, w.y, w.z])


def accel_vec(msg: AccelStamped) -> np.ndarray:
    a, al = msg.accel.linear, msg.accel.angular
    return np.array([a.x, a.y, a.z, al.x, al.y, al.z])


def accel_msg(vec, ns: int, frame: str) -> AccelStamped:
    m = AccelStamped()
    set_stamp(m, ns, frame)
    a, al = m.accel.linear, m.accel.angular
    a.x, a.y, a.z, al.x, al.y, al.z = (float(x) for x in vec)
    return m


def pose_vecs(msg: PoseStamped) -> tuple[np.ndarray, np.ndarray]:
    p, q = msg.pose.position, msg.pose.orientation
    return np.array([p.x, p.y, p.z]), np.array([q.w, q.x, q.y, q.z])


def wrench_msg(vec, ns: int, frame: str) -> WrenchStamped:
    m = WrenchStamped()
    set_stamp(m, ns, frame)
    f, t = m.wrench.force, m.wrench.torque
    f.x, f.y, f.z, t.x, t.y, t.z = (float(x) for x in vec)
    return m


def twist_msg(vec, ns: int, frame: str) -> TwistStamped:
    m = TwistStamped()
    set_stamp(m, ns, frame)
    v, w = m.twist.linear, m.twist.angular
    v.x, v.y, v.z, w.x, w.y, w.z = (float(x) for x in vec)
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
