"""Scripted external wrenches on the mock-up (a servicer's push, SDR impulses). Pure.

A schedule is a list of pulses (start s, duration s, wrench 6: force, torque, world axes,
at the COM), each ``constant`` or ``half_sine`` (w(t) = ŵ·sin(π(t − t0)/ε), impulse
P = 2ŵε/π). A plant step of length T applies the pulse's mean over [t, t + T], so the
impulse delivered is exact whatever T.
"""

from __future__ import annotations

import math

import numpy as np

PROFILES = ('constant', 'half_sine')
PULSE_FIELDS = 8   # start, duration, fx, fy, fz, tx, ty, tz


class PushSchedule:
    def __init__(self, flat: list[float], profile: str = 'constant'):
        if profile not in PROFILES:
            raise ValueError(f'push_profile must be one of {PROFILES}, got {profile!r}')
        if len(flat) % PULSE_FIELDS:
            raise ValueError(f'push_schedule needs groups of {PULSE_FIELDS} values '
                             f'(start, duration, fx, fy, fz, tx, ty, tz), got {len(flat)}')
        rows = np.asarray(flat, float).reshape(-1, PULSE_FIELDS)
        if np.any(rows[:, :2] < 0):
            raise ValueError('push_schedule: start and duration must be >= 0')
        self.pulses = [(r[0], r[1], r[2:]) for r in rows if r[1] > 0 and np.any(r[2:])]
        self.profile = profile

    def _fraction(self, start: float, duration: float, a: float, b: float) -> float:
        """∫ shape over [a, b] ∩ pulse, divided by (b − a)."""
        lo, hi = max(a, start), min(b, start + duration)
        if hi <= lo:
            return 0.0
        if self.profile == 'constant':
            return (hi - lo) / (b - a)
        w = math.pi / duration
        return (math.cos(w * (lo - start)) - math.cos(w * (hi - start))) / (w * (b - a))

    def mean_over(self, t: float, period: float) -> list[float]:
        """Mean external wrench over the step [t, t + period]."""
        out = [0.0] * 6
        for start, duration, wrench in self.pulses:
            share = self._fraction(start, duration, t, t + period)
            if share:
                out = [a + share * float(w) for a, w in zip(out, wrench)]
        return out

    def impulse(self, index: int) -> np.ndarray:
        """∫ w dt of one pulse (N·s, N·m·s)."""
        start, duration, wrench = self.pulses[index]
        return wrench * duration * (1.0 if self.profile == 'constant' else 2.0 / math.pi)
