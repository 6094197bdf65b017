"""The loop's messages as serialized CDR (``oossim_ros.wire.cdr``): rclpy publishes the bytes as
they are and the subscriptions take them raw, so no Python message object is built on
the hot path. Input validity checks."""

from __future__ import annotations

import importlib
import math

from oossim_ros.wire import cdr, topics

MAX_ABS = 1e6   # larger magnitudes (N, m/s, m, ...) are absurd in every field of the graph


def message_class(type_name: str):
    """The rclpy message class of a ROS type name ``pkg/msg/Type`` (or ``pkg/Type``)."""
    parts = type_name.split('/')
    pkg, name = parts[0], parts[-1]
    return getattr(importlib.import_module(f'{pkg}.msg'), name)


def valid(values) -> bool:
    """Finite and of sane magnitude: anything else is rejected, never integrated (a NaN
    or ±Inf makes the sum non-finite; min and max bound the magnitude)."""
    return -MAX_ABS < min(values) and max(values) < MAX_ABS and math.isfinite(sum(values))


def read(data: bytes, type_name: str) -> cdr.Stamped:
    """Stamp, frame_id and fields of a raw stamped message (CdrError if malformed)."""
    return cdr.decode_stamped(data, len(topics.LAYOUTS[type_name]))


def read_fields(data: bytes, n: int) -> tuple[float, ...]:
    """The first ``n`` float64 fields of a raw stamped message (CdrError if malformed)."""
    return cdr.decode_stamped(data, n).values


