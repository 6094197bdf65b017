"""Time-domain passivity approach (TDPA) for the delay two-port. Pure.

F(k): contact wrench ON the mock-up (what the FT node publishes), v1: the satellite's
twist, v1d(k) = v1(k−µ): the delayed twist, v2: the command sent to the robot, T: the
period. Passivity observer and dissipated energy, passive while W + E_d ≥ 0:
    W(k) = Σ T·F(k)ᵀ(v1d(k) − v1(k)),   E_d(k) = Σ T·Σ_i β_i(k)·F_i(k)²
standard: scalar β = −(W(k) + E_d(k−1))/(T·‖F(k)‖²) if that deficit is negative, else 0,
at most β_max, v2 = v1d + β·F. optimal: diagonal β closest to v1, ``optimal_beta``.
observer='channel': W_c(k) = Σ T·F(k)ᵀ(v_m(k) − v1(k)) with the mock-up's measured twist
v_m; a rate-limited correction c_c on top, v2 = v1d + c_c + β∘F.
Derivation: docs/physics.md#tdpa. DESIGN.md writes v2 = v1d − β·Fc with Fc = −F.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

PC_MODES = ('off', 'standard', 'optimal')
OBSERVERS = ('delay', 'channel')


@dataclass
class PassivityOutput:
    command: np.ndarray      # v2(k)
    beta: np.ndarray         # β per axis (6), equal entries for the scalar controller
    observed: float          # W(k)
    dissipated: float        # E_d(k)
    saturated: bool          # β hit β_max: part of the active energy left pending
    channel: float = 0.0     # W_c(k) (0 without a measured twist)
    plant: float = 0.0       # W_p(k) = W_c − (W + E_d)
    channel_correction: np.ndarray | None = None   # c_c(k), part of v2 − v1d (6)

    @property
    def passivity(self) -> float:
        """W + E_d: ≥ 0 while the two-port is passive."""
        return self.observed + self.dissipated


class PassivityController:
    def __init__(self, period: float, mode: str = 'standard', beta_max: float = 1.0,
                 force_epsilon: float = 1e-3, observer: str = 'delay',
                 plant_lag_periods: int = 5, correction_rate: float = 2.0,
                 channel_force_min: float = 2.0, correction_angular_rate: float = 0.2):
        if mode not in PC_MODES:
            raise ValueError(f'pc_mode must be one of {PC_MODES}, got {mode!r}')
        if observer not in OBSERVERS:
            raise ValueError(f'observer must be one of {OBSERVERS}, got {observer!r}')
        self.period = period
        self.mode = mode
        self.observer = observer
        self.beta_max = beta_max
        self.force_epsilon = force_epsilon
        self.correction_step = correction_rate * period   # ‖Δc_c‖ per cycle: m/s
        self.correction_angular_step = correction_angular_rate * period   # ... rad/s
        self.channel_force_min = channel_force_min
        self.observed = 0.0
        self.dissipated = 0.0
        self.channel = 0.0       # W_c: delay + controller + plant, from the measured twist
        self.saturations = 0
        self.written_off = 0.0   # deficit left from a time the controller was off (J)
        self._in_flight: deque[float] = deque(maxlen=plant_lag_periods)
        self._channel = np.zeros(6)      # c_c: the channel's correction of v2
        self._last_u: np.ndarray | None = None     # u = v2 − v1d of the last cycle
        self._fade: tuple[np.ndarray | None, int, int] | None = None   # (offset, left, n)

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

    def _channel_correction(self, wrench: np.ndarray, norm2: float) -> np.ndarray:
        """c_c(k): moves by at most ``correction_step`` (angular part:
        ``correction_angular_step``) towards the damper β_c·F that
        would remove the channel deficit −(W_c + in-flight dissipation) this cycle, in
        contact only (‖F‖ ≥ channel_force_min: white sensor noise never shows in v_m, so
        damping it would never end); towards 0 otherwise."""
        target = np.zeros(6)
        pending = -(self.channel + sum(self._in_flight))
        if pending > 0 and norm2 >= max(self.channel_force_min, self.force_epsilon) ** 2:
            target = min(pending / (self.period * norm2), self.beta_max) * wrench
        move = target - self._channel
        for part, step in ((slice(0, 3), self.correction_step),
                           (slice(3, 6), self.correction_angular_step)):
            size = float(np.linalg.norm(move[part]))
            if size > step:
                move[part] *= step / size
        return self._channel + move

    def step(self, wrench: np.ndarray, v1: np.ndarray, v1_delayed: np.ndarray,
             v_measured: np.ndarray | None = None) -> PassivityOutput:
        """One cycle: observe, then damp. ``v_measured`` (the mock-up's measured COM
        twist, same stamp) feeds the channel observer; with ``observer='channel'`` its
        correction c_c is added to the command, and the delay-port damper restores
        W + E_d ≥ 0 on top of it."""
        T = self.period
        self.observed += T * float(wrench @ (v1_delayed - v1))
        norm2 = float(wrench @ wrench)
        if v_measured is not None:
            self.channel += T * float(wrench @ (v_measured - v1))
            if self.observer == 'channel' and self.mode != 'off':
                self._channel = self._channel_correction(wrench, norm2)
            elif self.observer == 'channel':         # off: the correction ramps out
                self._channel = self._channel_correction(wrench, -1.0)
        before = self.dissipated
        self.dissipated += T * float(wrench @ self._channel)
        energy = -(self.observed + self.dissipated + self.written_off)   # −(W + E_d)
        saturated = False
        if self.mode == 'standard' and energy > 0 and norm2 > self.force_epsilon ** 2:
            beta = energy / (T * norm2)
            if beta > self.beta_max:
                beta, saturated = self.beta_max, True
                self.saturations += 1
            self.dissipated += T * beta * norm2
            beta_vec = np.full(6, beta)
        elif self.mode == 'optimal' and energy > 0:
            force = wrench.tolist()
            error = (v1_delayed + self._channel - v1).tolist()
            betas, saturated = optimal_beta(force, error, energy, T, self.beta_max,
                                            self.force_epsilon)
            self.saturations += int(saturated)
            self.dissipated += T * sum(b * f * f for b, f in zip(betas, force))
            beta_vec = np.array(betas)
        else:
            beta_vec = np.zeros(6)
        u = beta_vec * wrench + self._channel
        if self._fade is not None:                   # bumpless after a mode switch
            offset, left, n = self._fade
            if offset is None:
                offset = self._last_u - u
            extra = offset * (left / n)
            work = T * float(wrench @ extra)
            self.dissipated += work
            if work < 0 and self.mode != 'off':   # what the fade held back is written off:
                self.written_off -= work          # the controller asks it back no later
            u = u + extra
            self._fade = (offset, left - 1, n) if left > 1 else None
        self._last_u = u
        self._in_flight.append(self.dissipated - before)
        plant = self.channel - self.observed - self.dissipated if v_measured is not None else 0.0
        return PassivityOutput(v1_delayed + u, beta_vec, self.observed, self.dissipated,
                               saturated, self.channel, plant, self._channel.copy())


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
