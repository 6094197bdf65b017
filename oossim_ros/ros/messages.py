"""The loop's messages as serialized CDR (``oossim_ros.wire.cdr``): rclpy publishes the bytes as
they are and the subscriptions take them raw, so no Python message object is built on
the hot path. Input validity checks."""

from __future__ import annotations

import importlib
from typing import Sequence

import numpy as np

from oossim_ros.wire import cdr, topics

MAX_ABS = 1e6   # larger magnitudes (N, m/s, m, ...) are absurd in every field of the graph


def message_class(type_name: str):
    """The rclpy message class of a ROS type name ``pkg/msg/Type`` (or ``pkg/Type``)."""
    parts = type_name.split('/')
    pkg, name = parts[0], parts[-1]
    return getattr(importlib.import_module(f'{pkg}.msg'), name)


def valid(vec: np.ndarray) -> bool:
    """Finite and of sane magnitude: anything else is rejected, never integrated
    (NaN compares false, so one max covers NaN, ±Inf and the magnitude)."""
    return bool(np.abs(vec).max() < MAX_ABS)


def read(data: bytes, type_name: str) -> cdr.Stamped:
    """Stamp, frame_id and fields of a raw stamped message (CdrError if malformed)."""
    return cdr.decode_stamped(data, len(topics.LAYOUTS[type_name]))


def read_fields(data: bytes, n: int) -> np.ndarray:
    """The first ``n`` float64 fields of a raw stamped message (CdrError if malformed)."""
    return cdr.decode_stamped(data, n).values


def pose_quaternion(values: np.ndarray) -> np.ndarray:
    """PoseStamped fields -> attitude (w, x, y, z)."""
    return values[[6, 3, 4, 5]]


def _floats(vec) -> list[float]:
    return vec.tolist() if isinstance(vec, np.ndarray) else [float(x) for x in vec]


def wrench_msg(vec, ns: int, frame: str) -> bytes:
    return cdr.encode_stamped(ns, frame, _floats(vec))


twist_msg = accel_msg = wrench_msg     # the same layout: header + 6 float64 [linear; angular]


def pose_msg(position, quat_wxyz: Sequence[float], ns: int, frame: str) -> bytes:
    w, x, y, z = _floats(quat_wxyz)
    return cdr.encode_stamped(ns, frame, _floats(position) + [x, y, z, w])


def vector3_msg(x: float, y: float, z: float, ns: int, frame: str) -> bytes:
    return cdr.encode_stamped(ns, frame, [float(x), float(y), float(z)])
