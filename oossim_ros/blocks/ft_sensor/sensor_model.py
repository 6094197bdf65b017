"""Measurement chain of a real 6-axis FT sensor (sensor frame, raw wrench). Pure.

``FtSensorModel.measure`` maps the true wrench the mock-up exerts on the flange,
[fx, fy, fz, τx, τy, τz] in the sensor frame (before payload compensation), once per
control period T, through, in this order: 1. bias b; 2. seeded white noise;
3. 2nd-order Butterworth low-pass (bilinear, pre-warped at ``cutoff_hz``, as Tustin
state space in increment form; ``filter_coefficients``); 4. clip to ±range per axis
(``saturated``, ``saturations``); 5. quantisation to the resolution; 6. output every
d = ``output_decimation`` samples (held in between, ``is_new`` False).
Tare (``start_tare(n, expected)``): the mean of the next n new outputs minus
``expected`` (the resting payload's own load) becomes ``tare_offset``, subtracted from
every later output (after quantisation).
The stages and the tare in full: docs/physics.md#ft-sensor-model
"""

from __future__ import annotations

import math
import operator
from typing import NamedTuple

import numpy as np

from oossim_ros.config.blocks import FtSensorConfig

_SQRT2 = math.sqrt(2.0)


class TareStatus(NamedTuple):
    state: str               # 'idle' | 'averaging' | 'done'
    offset: np.ndarray       # offset in use (zeros before the first completed tare)
    samples_remaining: int   # new outputs still to be averaged (0 unless averaging)


def _require(ok: bool, name: str, allowed: str, value) -> None:
    if not ok:
        raise ValueError(f'{name} must be {allowed}, got {value!r}')


def _integer(value, name: str, allowed: str, lo: int) -> int:
    ok = not isinstance(value, (bool, np.bool_))
    try:
        v = operator.index(value) if ok else None
    except TypeError:
        ok = False
    _require(ok and v >= lo, name, allowed, value)
    return v


def _vector6(value, name: str) -> np.ndarray:
    try:
        a = np.asarray(value, float)
        ok = a.shape == (6,) and bool(np.all(np.isfinite(a)))
    except (TypeError, ValueError):
        ok = False
    _require(ok, name, '6 finite numbers [fx, fy, fz, tx, ty, tz]', value)
    return a.copy()


class FtSensorModel:
    """See the module docstring for the stages and their order."""

    @property
    def bias(self) -> np.ndarray:
        return np.array(self._bias)

    @bias.setter
    def bias(self, value) -> None:
        self._bias = np.asarray(value, float).reshape(6).tolist()

    def __init__(self, config: FtSensorConfig):
        c = self.config = config
        self.period = c.control_period
        self.bias = np.array(c.bias, float)
        self.noise_std = np.array([c.noise_force_std] * 3 + [c.noise_torque_std] * 3)
        self._std = self.noise_std.tolist()
        self.cutoff_hz = c.cutoff_hz
        self.range = np.array(c.range_force + c.range_torque, float)
        self.resolution = np.array(c.resolution_force + c.resolution_torque, float)
        self.output_decimation = c.output_decimation
        self.seed = c.seed
        self._rng = np.random.default_rng(self.seed)

        self._noise = bool(np.any(self.noise_std > 0))
        self._quantise = bool(np.any(self.resolution > 0))
        q = self.resolution
        self._q_step = np.where(q > 0, q, 1.0)
        self._q_on = q > 0
        # largest multiple of the resolution within the range
        self._q_limit = np.where(q > 0, np.floor(self.range / self._q_step) * self._q_step,
                                 self.range)
        self._q_list, self._q_on_list = self._q_step.tolist(), self._q_on.tolist()
        self._q_lim_list, self._range = self._q_limit.tolist(), self.range.tolist()
        if self.cutoff_hz > 0:
            # Tustin step of x' = Wc[[0, 1], [-1, -√2]] x + Wc[0, 1]ᵀ u with
            # Wc = (2/T)·K, K = tan(π fc T) (pre-warped), in increment form:
            # Δ = (I − A T/2)⁻¹ · T · (A x + B ū), ū = (u[n] + u[n−1])/2.
            k = math.tan(math.pi * self.cutoff_hz * self.period)
            d = 1.0 + _SQRT2 * k + k * k
            self._c11, self._c12 = 2 * k * (1 + _SQRT2 * k) / d, 2 * k * k / d
            self._c21, self._c22 = -2 * k * k / d, 2 * k / d
            self._k = k
        self.reset()

    @classmethod
    def from_params(cls, **values) -> FtSensorModel:
        """The model of ``FtSensorConfig.from_values(values)`` (the schema's defaults)."""
        return cls(FtSensorConfig.from_values(values))

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        """Back to the state after construction (filter, counters, output, tare, noise)."""
        self._rng = np.random.default_rng(self.seed)
        self._z1 = self._z2 = self._u_prev = None  # filter state, set by the first sample
        self._count = 0
        self._held = [0.0] * 6
        self.is_new = False
        self.saturated = False
        self.saturations = np.zeros(6, dtype=np.int64)
        self.saturated_samples = 0
        self.tare_offset = np.zeros(6)
        self._tare_state = 'idle'
        self._tare_remaining = 0
        self._tare_sum = np.zeros(6)
        self._tare_n = 0
        self._tare_expected = np.zeros(6)

    @property
    def sample_count(self) -> int:
        """Number of ``measure`` calls so far."""
        return self._count

    @property
    def filter_coefficients(self) -> tuple[np.ndarray, np.ndarray] | None:
        """(b, a) of the filter's transfer function, a[0] = 1; None if the filter is off."""
        if self.cutoff_hz == 0:
            return None
        k = self._k
        d = 1.0 + _SQRT2 * k + k * k
        g = k * k / d
        return (np.array([g, 2 * g, g]),
                np.array([1.0, 2 * (k * k - 1) / d, (1 - _SQRT2 * k + k * k) / d]))

    # ------------------------------------------------------------------- tare
    def start_tare(self, n_samples: int, expected=(0.0,) * 6) -> None:
        """Average the next ``n_samples`` new outputs (before the tare subtraction);
        then ``tare_offset`` = average − ``expected`` (the static wrench known to act
        during the tare, e.g. the resting payload's load). Restarts a running tare."""
        n = _integer(n_samples, 'n_samples', 'an integer >= 1', 1)
        self._tare_expected = _vector6(expected, 'expected')
        self._tare_state, self._tare_remaining = 'averaging', n
        self._tare_sum = np.zeros(6)
        self._tare_n = n

    @property
    def tare_samples_remaining(self) -> int:
        return self._tare_remaining

    @property
    def tare_status(self) -> TareStatus:
        return TareStatus(self._tare_state, self.tare_offset.copy(), self._tare_remaining)

    # ---------------------------------------------------------------- measure
    def measure(self, true_wrench, tare_reference=None) -> np.ndarray:
        """One sample: the sensor output for the true wrench (6,), sensor frame.
        Sets ``is_new`` and ``saturated``. ``tare_reference``: the wrench known to act in
        this sample (e.g. the payload's load in the current motion, or a function giving
        it: called only while a tare averages); while a tare averages, it is subtracted
        per sample (on top of ``expected``), so a tare need not be taken at rest."""
        return np.array(self.measure_list(true_wrench, tare_reference))

    def measure_list(self, true_wrench, tare_reference=None) -> list[float]:
        """``measure`` on floats (the per-step path): a list of 6 floats."""
        try:
            w = [float(x) for x in true_wrench]
        except TypeError:
            w = []
        if len(w) != 6:
            raise ValueError(f'true_wrench must be 6 numbers, got {true_wrench!r}')
        v = [a + b for a, b in zip(w, self._bias)]                 # 1. bias
        if self._noise:                                            # 2. noise
            z = self._rng.standard_normal(6).tolist()
            v = [a + s * n for a, s, n in zip(v, self._std, z)]
        if self.cutoff_hz > 0:                                     # 3. low-pass
            if self._z1 is None:
                self._z1, self._z2, self._u_prev = list(v), [0.0] * 6, v
            z1, z2, u = self._z1, self._z2, self._u_prev
            c11, c12, c21, c22 = self._c11, self._c12, self._c21, self._c22
            for j in range(6):
                e = 0.5 * (v[j] + u[j]) - z1[j] - _SQRT2 * z2[j]
                d1 = c11 * z2[j] + c12 * e
                z2[j] += c21 * z2[j] + c22 * e
                z1[j] += d1
            self._u_prev = v
            v = list(z1)
        rng = self._range                                          # 4. range
        over = [abs(a) > r for a, r in zip(v, rng)]
        self.saturated = any(over)
        if self.saturated:
            self.saturations += over
            self.saturated_samples += 1
            v = [min(max(a, -r), r) for a, r in zip(v, rng)]
        if self._quantise:                                         # 5. quantisation
            v = [min(max(round(a / q) * q, -lim), lim) if on else min(max(a, -lim), lim)
                 for a, q, on, lim in zip(v, self._q_list, self._q_on_list, self._q_lim_list)]
        self.is_new = self._count % self.output_decimation == 0    # 6. output rate
        self._count += 1
        if self.is_new:
            if self._tare_state == 'averaging':
                ref = tare_reference() if callable(tare_reference) else tare_reference
                self._tare_sum += np.asarray(v) if ref is None else np.asarray(v) - ref
                self._tare_remaining -= 1
                if self._tare_remaining == 0:
                    self.tare_offset = self._tare_sum / self._tare_n - self._tare_expected
                    self._tare_state = 'done'
            off = self.tare_offset
            self._held = [a - b for a, b in zip(v, off.tolist())] if self._tare_state != 'idle' \
                else v
        return list(self._held)
