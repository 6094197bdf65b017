"""The plant's safety monitor and protective stop. Pure.

A command (COM twist of the mock-up, world) is checked against speed and acceleration
limits, the contact force against its limit; a crossing names its cause. A protective
stop brings the mock-up to rest with bounded deceleration (no jump): each step the
linear and the angular velocity lose at most a_stop·T of their magnitude.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


def _norm3(a, b, c) -> float:
    return math.sqrt(a * a + b * b + c * c)


@dataclass(frozen=True)
class SafetyLimits:
    max_speed: float                  # m/s
    max_angular_speed: float          # rad/s
    max_acceleration: float           # m/s²
    max_angular_acceleration: float   # rad/s²
    max_contact_force: float          # N
    stop_deceleration: float          # m/s²
    stop_angular_deceleration: float  # rad/s²

    def violation(self, cmd: np.ndarray, previous: np.ndarray, period: float,
                  contact_force: np.ndarray) -> str | None:
        """The first limit crossed by this command / contact force, or None."""
        c0, c1, c2, c3, c4, c5 = cmd
        p0, p1, p2, p3, p4, p5 = previous
        checks = (
            ('speed', _norm3(c0, c1, c2), self.max_speed, 'm/s'),
            ('angular speed', _norm3(c3, c4, c5), self.max_angular_speed, 'rad/s'),
            ('acceleration', _norm3(c0 - p0, c1 - p1, c2 - p2) / period,
             self.max_acceleration, 'm/s^2'),
            ('angular acceleration', _norm3(c3 - p3, c4 - p4, c5 - p5) / period,
             self.max_angular_acceleration, 'rad/s^2'),
            ('contact force', _norm3(*contact_force[:3]), self.max_contact_force, 'N'),
        )
        for what, value, limit, unit in checks:
            if value > limit:
                return f'{what} {value:.4g} {unit} above the limit {limit:g} {unit}'
        return None

    def ramp_to_rest(self, twist: np.ndarray, period: float) -> np.ndarray:
        """The next command of a protective stop."""
        out = np.array(twist, float)
        for sl, decel in ((slice(0, 3), self.stop_deceleration),
                          (slice(3, 6), self.stop_angular_deceleration)):
            speed = float(np.linalg.norm(out[sl]))
            out[sl] *= max(0.0, speed - decel * period) / speed if speed > 0 else 0.0
        return out
