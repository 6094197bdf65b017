"""The operator's intention: reach-and-hold of a hand target. Pure, scalar.

A new target p₁ is approached from the current one p₀ along a minimum-jerk path
p(t) = p₀ + (p₁ − p₀)·s(τ), s = 10τ³ − 15τ⁴ + 6τ⁵, τ = (t − t₀)/D ∈ [0, 1] (Flash & Hogan
1985), then held.
"""

from __future__ import annotations


class MinJerkTarget:
    def __init__(self, target: tuple[float, float, float]):
        self._p0 = self._p1 = tuple(float(x) for x in target)
        self._t0, self._duration = 0.0, 0.0
        self.moving = False

    def set(self, target, now: float, duration: float) -> None:
        """Reach ``target`` from where the path is at ``now`` in ``duration`` s."""
        self._p0 = self.at(now)
        self._p1 = tuple(float(x) for x in target)
        self._t0, self._duration = now, max(duration, 1e-9)
        self.moving = True

    @property
    def goal(self) -> tuple[float, float, float]:
        return self._p1

    def at(self, t: float) -> tuple[float, float, float]:
        """p(t); ``moving`` turns False once the goal is reached."""
        if not self.moving:
            return self._p1
        tau = (t - self._t0) / self._duration
        if tau >= 1.0:
            self.moving = False
            return self._p1
        if tau <= 0.0:
            return self._p0
        s = tau * tau * tau * (10.0 + tau * (-15.0 + 6.0 * tau))
        a, b = self._p0, self._p1
        return (a[0] + (b[0] - a[0]) * s, a[1] + (b[1] - a[1]) * s, a[2] + (b[2] - a[2]) * s)
