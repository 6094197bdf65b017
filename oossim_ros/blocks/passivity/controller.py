"""Time-domain passivity approach (TDPA) for the delay two-port. Pure.

F(k): contact wrench ON the mock-up (what the FT node publishes), v1: the satellite's
twist, v1d(k) = v1(k−µ): the delayed twist, v2: the command sent to the robot, T: the
period. Passivity observer and dissipated energy, passive while W + E_d ≥ 0:
    W(k) = Σ T·F(k)ᵀ(v1d(k) − v1(k)),   E_d(k) = Σ T·Σ_i β_i(k)·F_i(k)²
standard: scalar β = −(W(k) + E_d(k−1))/(T·‖F(k)‖²) if that deficit is negative, else 0,
at most β_max, v2 = v1d + β·F. optimal: diagonal β closest to v1, ``optimal_beta``.
observer='channel': W_c(k) = Σ T·F(k)ᵀ(v_m(k) − v1(k)) with the mock-up's measured twist
v_m; a rate-limited correction c_c on top, v2 = v1d + c_c + β∘F.
Derivation: docs/physics.md#tdpa (written there with Fc = −F: v2 = v1d − β·Fc).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from oossim_ros.config.blocks import PassivityConfig

PC_MODES = ('off', 'standard', 'optimal')
OBSERVERS = ('delay', 'channel')


@dataclass
class PassivityOutput:
    command_floats: list[float]   # v2(k)
    beta_floats: list[float]      # β per axis (6), equal entries for the scalar controller
    observed: float          # W(k)
    dissipated: float        # E_d(k)
    saturated: bool          # β hit β_max: part of the active energy left pending
    channel: float = 0.0     # W_c(k) (0 without a measured twist)
    plant: float = 0.0       # W_p(k) = W_c − (W + E_d)
    channel_floats: list[float] | None = None   # c_c(k), part of v2 − v1d (6)

    @property
    def command(self) -> np.ndarray:
        return np.array(self.command_floats)

    @property
    def beta(self) -> np.ndarray:
        return np.array(self.beta_floats)

    @property
    def channel_correction(self) -> np.ndarray | None:
        return None if self.channel_floats is None else np.array(self.channel_floats)

    @property
    def passivity(self) -> float:
        """W + E_d: ≥ 0 while the two-port is passive."""
        return self.observed + self.dissipated


def _dot(a: Sequence[float], b: Sequence[float]) -> float:
    return sum(x * y for x, y in zip(a, b))


class PassivityController:
    def __init__(self, config: PassivityConfig):
        c = self.config = config
        period = c.control_period
        self.period = period
        self.mode = c.pc_mode
        self.observer = c.observer
        self.beta_max = c.beta_max
        self.force_epsilon = c.force_epsilon
        self.correction_step = c.correction_rate * period   # ‖Δc_c‖ per cycle: m/s
        self.correction_angular_step = c.correction_angular_rate * period   # ... rad/s
        self.channel_force_min = c.channel_force_min
        self.observed = 0.0
        self.dissipated = 0.0
        self.channel = 0.0       # W_c: delay + controller + plant, from the measured twist
        self.saturations = 0
        self.written_off = 0.0   # deficit left from a time the controller was off (J)
        self._in_flight: deque[float] = deque(maxlen=c.plant_lag_periods)
        self._channel = [0.0] * 6        # c_c: the channel's correction of v2
        self._last_u: list[float] | None = None    # u = v2 − v1d of the last cycle
        self._fade: tuple[list[float] | None, int, int] | None = None   # (offset, left, n)

    @classmethod
    def from_params(cls, **values) -> PassivityController:
        """The controller of ``PassivityConfig.from_values(values)``."""
        return cls(PassivityConfig.from_values(values))

    def set_mode(self, mode: str, fade_steps: int) -> float:
        """Switch the controller between cycles, bumpless: the next command continues the
        last one's correction u = v2 − v1d, and the difference the switch makes fades out
        over ``fade_steps`` cycles (counted in E_d like any correction). Switched on, it
        keeps the port passive from the end of the fade: the deficit −(W + E_d) left
        while it was off, and what the fade holds back of its damping, are written off
        (``written_off``, J; the first part is returned)."""
        if mode not in PC_MODES:
            raise ValueError(f'pc_mode must be one of {PC_MODES}, got {mode!r}')
        gone = 0.0
        if self.mode == 'off' and mode != 'off':
            gone = max(0.0, -(self.observed + self.dissipated + self.written_off))
            self.written_off += gone
        self.mode = mode
        if fade_steps > 0 and self._last_u is not None:
            self._fade = (None, fade_steps, fade_steps)
        return gone

    def _channel_correction(self, wrench: Sequence[float], norm2: float) -> list[float]:
        """c_c(k): moves by at most ``correction_step`` (angular part:
        ``correction_angular_step``) towards the damper β_c·F that
        would remove the channel deficit −(W_c + in-flight dissipation) this cycle, in
        contact only (‖F‖ ≥ channel_force_min: white sensor noise never shows in v_m, so
        damping it would never end); towards 0 otherwise."""
        c = self._channel
        pending = -(self.channel + sum(self._in_flight))
        if pending > 0 and norm2 >= max(self.channel_force_min, self.force_epsilon) ** 2:
            b = min(pending / (self.period * norm2), self.beta_max)
            move = [b * f - x for f, x in zip(wrench, c)]
        else:
            move = [-x for x in c]
        for lo, step in ((0, self.correction_step), (3, self.correction_angular_step)):
            m0, m1, m2 = move[lo], move[lo + 1], move[lo + 2]
            size = math.sqrt(m0 * m0 + m1 * m1 + m2 * m2)
            if size > step:
                r = step / size
                move[lo], move[lo + 1], move[lo + 2] = m0 * r, m1 * r, m2 * r
        return [x + m for x, m in zip(c, move)]

    def step(self, wrench: Sequence[float], v1: Sequence[float], v1_delayed: Sequence[float],
             v_measured: Sequence[float] | None = None) -> PassivityOutput:
        """One cycle: observe, then damp. ``v_measured`` (the mock-up's measured COM
        twist, same stamp) feeds the channel observer; with ``observer='channel'`` its
        correction c_c is added to the command, and the delay-port damper restores
        W + E_d ≥ 0 on top of it. Sequences of 6 floats in."""
        T = self.period
        F = [float(x) for x in wrench]
        v1 = [float(x) for x in v1]
        v1d = [float(x) for x in v1_delayed]
        self.observed += T * _dot(F, [a - b for a, b in zip(v1d, v1)])
        norm2 = _dot(F, F)
        if v_measured is not None:
            self.channel += T * _dot(F, [float(a) - b for a, b in zip(v_measured, v1)])
            if self.observer == 'channel' and self.mode != 'off':
                self._channel = self._channel_correction(F, norm2)
            elif self.observer == 'channel':         # off: the correction ramps out
                self._channel = self._channel_correction(F, -1.0)
        cc = self._channel
        before = self.dissipated
        self.dissipated += T * _dot(F, cc)
        energy = -(self.observed + self.dissipated + self.written_off)   # −(W + E_d)
        saturated = False
        if self.mode == 'standard' and energy > 0 and norm2 > self.force_epsilon ** 2:
            beta = energy / (T * norm2)
            if beta > self.beta_max:
                beta, saturated = self.beta_max, True
                self.saturations += 1
            self.dissipated += T * beta * norm2
            betas = [beta] * 6
        elif self.mode == 'optimal' and energy > 0:
            error = [a + c - b for a, c, b in zip(v1d, cc, v1)]
            betas, saturated = optimal_beta(F, error, energy, T, self.beta_max,
                                            self.force_epsilon)
            self.saturations += int(saturated)
            self.dissipated += T * sum(b * f * f for b, f in zip(betas, F))
        else:
            betas = [0.0] * 6
        u = [b * f + c for b, f, c in zip(betas, F, cc)]
        if self._fade is not None:                   # bumpless after a mode switch
            offset, left, n = self._fade
            if offset is None:
                offset = [a - b for a, b in zip(self._last_u, u)]
            share = left / n
            extra = [x * share for x in offset]
            work = T * _dot(F, extra)
            self.dissipated += work
            if work < 0 and self.mode != 'off':   # what the fade held back is written off:
                self.written_off -= work          # the controller asks it back no later
            u = [a + b for a, b in zip(u, extra)]
            self._fade = (offset, left - 1, n) if left > 1 else None
        self._last_u = u
        self._in_flight.append(self.dissipated - before)
        plant = self.channel - self.observed - self.dissipated if v_measured is not None else 0.0
        return PassivityOutput([a + b for a, b in zip(v1d, u)], betas, self.observed,
                               self.dissipated, saturated, self.channel, plant, list(cc))


def optimal_beta(force: Sequence[float], error: Sequence[float], energy: float,
                 period: float, beta_max: float, force_epsilon: float
                 ) -> tuple[list[float], bool]:
    """Closed-form β = argmin ‖e + β∘F‖² s.t. T·Σ β_i F_i² = energy, 0 ≤ β_i ≤ β_max,
    with e = v1d − v1 and β_i = 0 where |F_i| ≤ force_epsilon. Returns (β, saturated).

    KKT (the problem is convex): β_i(μ) = clip(μ − a_i, 0, β_max), a_i = e_i/F_i, μ = λT/2.
    g(μ) = Σ w_i β_i(μ), w_i = T·F_i², is piecewise linear and nondecreasing with
    breakpoints a_i, a_i + β_max: walk them in order and solve g(μ) = energy on the
    segment that crosses it. If energy ≥ β_max·Σ w_i, β = β_max on all usable axes.
    """
    beta = [0.0] * len(force)
    if energy <= 0:
        return beta, False
    axes = [i for i, f in enumerate(force) if abs(f) > force_epsilon]
    if not axes:
        return beta, False            # no usable force: the energy stays pending
    w = {i: period * force[i] * force[i] for i in axes}
    capacity = beta_max * sum(w.values())
    if energy >= capacity:
        for i in axes:
            beta[i] = beta_max
        return beta, energy > capacity
    a = {i: error[i] / force[i] for i in axes}
    points = sorted([(a[i], w[i]) for i in axes] + [(a[i] + beta_max, -w[i]) for i in axes])
    mu, g, slope = points[0][0], 0.0, 0.0
    for b, dw in points:
        g_b = g + slope * (b - mu)
        if g_b >= energy and slope > 0:
            mu += (energy - g) / slope
            break
        mu, g, slope = b, g_b, slope + dw
    free_w = 0.0
    for i in axes:
        beta[i] = min(max(mu - a[i], 0.0), beta_max)
        if 0.0 < beta[i] < beta_max:
            free_w += w[i]
    if free_w > 0:                    # remove the rounding residual on the free axes
        delta = (energy - sum(w[i] * beta[i] for i in axes)) / free_w
        for i in axes:
            if 0.0 < beta[i] < beta_max:
                beta[i] = min(max(beta[i] + delta, 0.0), beta_max)
    return beta, False
