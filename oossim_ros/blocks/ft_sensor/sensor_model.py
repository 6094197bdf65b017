"""Measurement chain of a real 6-axis FT sensor (sensor frame, raw wrench). Pure.

``FtSensorModel.measure`` takes the true wrench the mock-up exerts on the flange,
[fx, fy, fz, τx, τy, τz] in the sensor frame (before any payload compensation, i.e.
the input of ``FtCompensation.contact_wrench``), once per control period T, and
returns what the sensor reports. The stages, in this order:

1. **bias** ``b`` (``bias``, 6 values): a constant offset added to the true wrench,
   from temperature drift, mounting preload and gauge zero offsets.
2. **noise** (``noise_force_std``, ``noise_torque_std``): seeded white Gaussian noise
   of the strain gauges and their amplifiers. Default 0: ``FtCompensation`` can add
   noise too, and the caller chooses one of the two places.
3. **low-pass filter** (``cutoff_hz``, 0 = off): the sensor's digital anti-noise
   filter, a 2nd-order Butterworth per axis, discretised with the bilinear transform
   pre-warped at the cut-off (gain exactly 1/√2 at ``cutoff_hz``, unit DC gain,
   stable for every 0 < cutoff_hz ≤ 0.45/T). It is realised as the trapezoidal
   (Tustin) integration of the analog state space in increment form, so a constant
   input is an exact fixed point (no DC error from rounded coefficients, even for
   cut-offs far below 1/T); its transfer function is ``filter_coefficients``
   (identical to ``scipy.signal.butter(2, cutoff_hz, fs=1/T)``). The filter starts
   in steady state at the first sample it sees (no start-up transient).
4. **measuring range and saturation** (``range_force`` N, ``range_torque`` N·m; one
   value per axis): each axis is clipped to ±range, the calibrated range
   of the sensor's output. The range applies to the sensor's own reading (bias and
   payload load included, before the tare), so a tare does not restore headroom.
   ``saturated`` flags the current sample (any axis clipped, i.e. |value| > range),
   ``saturations`` counts clipped samples per axis, ``saturated_samples`` counts
   samples with at least one clipped axis. The clip follows the filter (the order
   of the chain), so brief peaks are smoothed before they are clipped.
5. **quantisation** (``resolution_force``, ``resolution_torque``; 0 = off): the
   reading is rounded to the nearest multiple of the resolution (the ADC count / the
   transmitted integer counts). The rounded value is kept within the largest multiple
   of the resolution that does not exceed the range.
6. **output rate** (``output_decimation`` d ≥ 1): the sensor streams at 1/(d·T)
   while stages 1–5 run at the control rate 1/T (internal sampling and filtering at
   the fast rate, as in a real sensor). Samples 0, d, 2d, … are new outputs
   (``is_new`` True); in between the last output is held (``is_new`` False).
   ``saturated`` and the saturation counters still follow every internal sample.

Tare (``start_tare(n, expected)``), the "bias"/"zero" command of real sensors: the
next n *new* outputs (held samples are not new measurements) of stage 6, before the
tare subtraction, are averaged; the stored ``tare_offset`` is that average MINUS
``expected``, the static wrench the caller knows to be acting during the tare (the
raw sensor load of the resting payload: weight and its moment). With the payload at
rest the average is b + payload load (+ averaged noise), so the offset is ≈ b and the
output after the tare is the true wrench again: payload compensation downstream then
gives the contact wrench. ``expected = 0`` is the naive tare, which would also remove
the payload load (the compensation would then subtract the weight twice). From the
completing sample on, every output has ``tare_offset`` subtracted (the previous
offset stays applied while averaging); ``tare_status`` reports 'idle' (never tared),
'averaging' or 'done', the offset in use and the samples still to average. The model
does not check that the payload is at rest or that the filter has settled: taring
during motion or filter transients (e.g. right after a step of the load) is the
caller's problem and biases the offset. The tare is subtracted after quantisation,
so tared outputs need not be multiples of the resolution.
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

    def __init__(self, config: FtSensorConfig):
        c = self.config = config
        self.period = c.control_period
        self.bias = np.array(c.bias, float)
        self.noise_std = np.array([c.noise_force_std] * 3 + [c.noise_torque_std] * 3)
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
        self._held = np.zeros(6)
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
        this sample (e.g. the payload's load in the current motion); while a tare averages,
        it is subtracted per sample (on top of ``expected``), so a tare need not be taken
        at rest."""
        w = np.asarray(true_wrench, float)
        if w.shape != (6,):
            raise ValueError(f'true_wrench must be 6 numbers, got shape {w.shape}')
        v = w + self.bias                                          # 1. bias
        if self._noise:                                            # 2. noise
            v += self.noise_std * self._rng.standard_normal(6)
        if self.cutoff_hz > 0:                                     # 3. low-pass
            if self._z1 is None:
                self._z1, self._z2, self._u_prev = v.copy(), np.zeros(6), v
            z1, z2 = self._z1, self._z2
            e = 0.5 * (v + self._u_prev) - z1 - _SQRT2 * z2
            d1 = self._c11 * z2 + self._c12 * e
            z2 += self._c21 * z2 + self._c22 * e
            z1 += d1
            self._u_prev = v
            v = z1.copy()
        over = np.abs(v) > self.range                              # 4. range
        self.saturated = bool(over.any())
        if self.saturated:
            self.saturations += over
            self.saturated_samples += 1
            np.clip(v, -self.range, self.range, out=v)
        if self._quantise:                                         # 5. quantisation
            q = np.where(self._q_on, np.round(v / self._q_step) * self._q_step, v)
            v = np.clip(q, -self._q_limit, self._q_limit)
        self.is_new = self._count % self.output_decimation == 0    # 6. output rate
        self._count += 1
        if self.is_new:
            if self._tare_state == 'averaging':
                self._tare_sum += v if tare_reference is None else v - tare_reference
                self._tare_remaining -= 1
                if self._tare_remaining == 0:
                    self.tare_offset = self._tare_sum / self._tare_n - self._tare_expected
                    self._tare_state = 'done'
            self._held = v - self.tare_offset
        return self._held.copy()
