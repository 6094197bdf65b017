"""The loop's messages as serialized CDR (``oossim_ros.wire.cdr``): rclpy publishes the bytes as
they are and the subscriptions take them raw, so no Python message object is built on
the hot path. Input validity checks."""

from __future__ import annotations

import importlib

from oossim_ros.wire import cdr, topics

MAX_ABS = 1e6   # larger magnitudes (N, m/s, m, ...) are absurd in every field of the graph


def message_class(type_name: str):
    """The rclpy message class of a ROS type name ``pkg/msg/Type`` (or ``pkg/Type``)."""
    parts = type_name.split('/')
    pkg, name = parts[0], parts[-1]
    return getattr(importlib.import_module(f'{pkg}.msg'), name)


def valid(values) -> bool:
    """Finite and of sane magnitude: anything else is rejected, never integrated
    (NaN compares false, so one comparison covers NaN, ±Inf and the magnitude)."""
    return all(-MAX_ABS < x < MAX_ABS for x in values)


def read(data: bytes, type_name: str) -> cdr.Stamped:
    """Stamp, frame_id and fields of a raw stamped message (CdrError if malformed)."""
    return cdr.decode_stamped(data, len(topics.LAYOUTS[type_name]))


def read_fields(data: bytes, n: int) -> tuple[float, ...]:
    """The first ``n`` float64 fields of a raw stamped message (CdrError if malformed)."""
    return cdr.decode_stamped(data, n).values


