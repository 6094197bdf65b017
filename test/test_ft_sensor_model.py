"""FtSensorModel: bias + tare, noise, Butterworth low-pass, range, quantisation, rate."""

import math

import numpy as np
import pytest
from scipy import signal

from oossim_ros.blocks.ft_sensor.compensation import FtCompensation
from oossim_ros.blocks.ft_sensor.sensor_model import FtSensorModel
from oossim_ros.config.blocks import FtSensorConfig
from oossim_ros.config.schema import ParameterError


def sensor(period: float, **kw) -> FtSensorModel:
    """The model at sample time ``period``, the other parameters from ``kw``."""
    return FtSensorModel.from_params(control_period=period, **kw)


def run(model: FtSensorModel, inputs) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Outputs, is_new and saturated flags for a (n, 6) input sequence."""
    inputs = np.asarray(inputs, float)
    out = np.empty_like(inputs)
    new, sat = np.zeros(len(inputs), bool), np.zeros(len(inputs), bool)
    for k, w in enumerate(inputs):
        out[k] = model.measure(w)
        new[k], sat[k] = model.is_new, model.saturated
    return out, new, sat


def sine_gain(period: float, f: float, y: np.ndarray, k0: int) -> float:
    """Amplitude of the f-component of y[k0:] (least-squares fit of sin, cos, offset)."""
    k = np.arange(k0, len(y))
    basis = np.column_stack((np.sin(2 * np.pi * f * period * k),
                             np.cos(2 * np.pi * f * period * k), np.ones(len(k))))
    coef, *_ = np.linalg.lstsq(basis, y[k0:], rcond=None)
    return math.hypot(coef[0], coef[1])


# ------------------------------------------------------------------- filter

@pytest.mark.parametrize('period', [1e-3, 4e-3])
@pytest.mark.parametrize('fc_times_t', [0.02, 0.2, 0.45])
def test_filter_coefficients_match_scipy_butter(period, fc_times_t):
    fc = fc_times_t / period
    b, a = sensor(period, cutoff_hz=fc).filter_coefficients
    b_ref, a_ref = signal.butter(2, fc, fs=1 / period)
    assert np.allclose(b, b_ref, rtol=1e-12, atol=1e-15)
    assert np.allclose(a, a_ref, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize('period, fc', [(1e-3, 30.0), (1e-3, 450.0), (4e-3, 112.5), (1e-2, 3.0)])
def test_filter_output_is_that_transfer_function(period, fc):
    """The state-space realisation reproduces lfilter(butter) on a random input (first
    sample 0, so the steady-state start equals lfilter's zero initial state)."""
    x = np.random.default_rng(1).standard_normal((3000, 6)) * [1, 2, 3, 0.1, 0.2, 0.3]
    x[0] = 0
    y, _, _ = run(sensor(period, cutoff_hz=fc), x)
    b_ref, a_ref = signal.butter(2, fc, fs=1 / period)
    assert np.allclose(y, signal.lfilter(b_ref, a_ref, x, axis=0), rtol=0, atol=1e-11)


def test_filter_stable_with_unit_dc_gain_over_parameter_range():
    """Poles inside the unit circle; a constant input is an exact fixed point of the
    realisation. The rounded (b, a) form has DC gain 1 only to ~eps/(π fc T)², so
    its DC gain is checked where fc·T >= 1e-3 (the realisation needs no such bound,
    see the 0.2 Hz and 0.01 Hz step tests)."""
    w = np.array([3.0, -7.0, 1e3, 0.01, -0.2, 5.0])
    for period in np.linspace(1e-3, 1e-2, 10):
        for fc in np.geomspace(0.01, 0.45 / period, 25):
            m = sensor(period, cutoff_hz=fc)
            b, a = m.filter_coefficients
            assert np.all(np.abs(np.roots(a)) < 1), (period, fc)
            if fc * period >= 1e-3:
                assert b.sum() / a.sum() == pytest.approx(1.0, abs=1e-9), (period, fc)
            for _ in range(5):
                assert np.array_equal(m.measure(w), w), (period, fc)


@pytest.mark.parametrize('period, fc, n', [(1e-3, 20.0, 2000), (4e-3, 112.5, 200),
                                           (1e-2, 45.0, 200), (1e-3, 0.2, 30000),
                                           (1e-2, 0.01, 50000)])
def test_filter_step_settles_to_input(period, fc, n):
    step = np.array([3.7, -120.0, 0.5, 1e-3, -2.5, 40.0])
    x = np.vstack((np.zeros((1, 6)), np.tile(step, (n, 1))))
    y, _, _ = run(sensor(period, cutoff_hz=fc), x)
    assert np.max(np.abs(y[1]) - np.abs(step)) < 0  # filtered: not a pass-through
    assert np.all(np.abs(y[-1] - step) <= 1e-9 * np.maximum(1, np.abs(step)))


def test_filter_starts_in_steady_state():
    w = np.array([1.0, 2.0, -3.0, 0.1, 0.2, -0.3])
    m = sensor(1e-3, cutoff_hz=10.0)
    for _ in range(50):
        assert np.array_equal(m.measure(w), w)


@pytest.mark.parametrize('period, fc', [(1e-3, 50.0), (1e-3, 450.0), (4e-3, 20.0),
                                        (4e-3, 112.5)])
def test_filter_minus_3db_at_cutoff(period, fc):
    n = 6000
    k = np.arange(n)
    x = np.zeros((n, 6))
    x[:, 2] = np.sin(2 * np.pi * fc * period * k)
    x[:, 4] = 0.5 * np.sin(2 * np.pi * fc * period * k)
    y, _, _ = run(sensor(period, cutoff_hz=fc), x)
    assert sine_gain(period, fc, y[:, 2], n // 2) == pytest.approx(1 / math.sqrt(2), abs=0.01)
    assert sine_gain(period, fc, y[:, 4], n // 2) == pytest.approx(0.5 / math.sqrt(2), abs=0.005)
    # well below / above the cut-off: pass / attenuate
    if fc * period < 0.2:
        f_lo, f_hi = fc / 10, 3 * fc
        x[:, 2] = np.sin(2 * np.pi * f_lo * period * k) + np.sin(2 * np.pi * f_hi * period * k)
        y, _, _ = run(sensor(period, cutoff_hz=fc), x)
        assert sine_gain(period, f_lo, y[:, 2], n // 2) == pytest.approx(1, abs=0.01)
        assert sine_gain(period, f_hi, y[:, 2], n // 2) < 0.15


# --------------------------------------------------------------- saturation

def test_saturation_clips_counts_and_flags():
    m = sensor(1e-3, range_force=(10, 20, 30), range_torque=(1.5,) * 3,
                      bias=(0, 0, 5, 0, 0, 0))
    x = np.array([
        [1, 2, 3, 0.1, 0.2, 0.3],        # inside (fz with bias 8)
        [11, -2, 3, 0.1, 0.2, 0.3],      # fx over
        [-12, 25, 3, 0.1, -2, 0.3],      # fx, fy, ty over
        [0, 0, 26, 0, 0, 0],             # fz over only because of the bias (31 > 30)
        [10, -20, 25, 1.5, -1.5, 1.5],   # exactly at the range: not saturated
    ])
    y, _, sat = run(m, x)
    expected = np.clip(x + m.bias, -m.range, m.range)
    assert np.array_equal(y, expected)
    assert sat.tolist() == [False, True, True, True, False]
    assert m.saturations.tolist() == [2, 1, 1, 0, 1, 0]
    assert m.saturated_samples == 3
    assert np.array_equal(m.range, [10, 20, 30, 1.5, 1.5, 1.5])


def test_no_saturation_within_the_largest_range():
    """The range is finite (at most 1e7 N, N*m): inputs up to it pass unclipped."""
    m = sensor(1e-3, range_force=(1e7,) * 3, range_torque=(1e7,) * 3)
    y, _, sat = run(m, np.full((3, 6), 1e7))
    assert np.all(y == 1e7) and not sat.any() and m.saturated_samples == 0


# ------------------------------------------------------------- quantisation

def test_quantisation_multiples_and_error():
    res_f, res_t = 0.05, 0.002
    m = sensor(1e-3, resolution_force=(res_f,) * 3, resolution_torque=(res_t,) * 3)
    x = np.random.default_rng(3).uniform(-50, 50, (5000, 6)) * [1, 1, 1, 0.1, 0.1, 0.1]
    y, _, _ = run(m, x)
    res = np.array([res_f] * 3 + [res_t] * 3)
    counts = y / res
    assert np.allclose(counts, np.round(counts), rtol=0, atol=1e-9)
    assert np.all(np.abs(y - x) <= res / 2 + 1e-12)
    assert np.max(np.abs(y - x) / res) > 0.45  # it does round


def test_quantisation_stays_within_range():
    m = sensor(1e-3, range_force=(1.03,) * 3, resolution_force=(0.05,) * 3)
    y = m.measure([1.2, -1.029, 0.3, 0, 0, 0])
    assert np.allclose(y[:3], [1.0, -1.0, 0.3], atol=1e-12)
    assert m.saturated and m.saturations.tolist() == [1, 0, 0, 0, 0, 0]


# --------------------------------------------------------------------- tare

def resting_payload_load(mass, com, rotation, gravity):
    """Raw sensor wrench of the payload at rest (contact wrench zero)."""
    f_s = rotation.T @ (mass * gravity)
    return np.concatenate((f_s, np.cross(com, f_s)))


def test_tare_removes_bias_keeps_payload_load():
    mass, com, g = 12.0, np.array([0.02, -0.01, 0.15]), np.array([0, 0, -9.81])
    c, s = math.cos(0.4), math.sin(0.4)
    R = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    load = resting_payload_load(mass, com, R, g)
    bias = np.array([3.0, -2.0, 5.0, 0.3, -0.2, 0.1])
    sigma = np.array([0.5] * 3 + [0.05] * 3)
    n = 400
    comp = FtCompensation.from_params(payload_mass=mass, payload_com=com,
                                      payload_inertia=(np.eye(3) * 0.5).ravel(), gravity=g,
                                      compensate_inertia=False, noise_force_std=0.0,
                                      noise_torque_std=0.0)
    m = sensor(1e-3, bias=bias, noise_force_std=0.5, noise_torque_std=0.05, seed=7)

    before = np.mean([m.measure(load) for _ in range(200)], axis=0)
    assert m.tare_status.state == 'idle' and m.tare_samples_remaining == 0
    assert np.allclose(before - load, bias, atol=float(5 * sigma.max() / math.sqrt(200)))

    m.start_tare(n, expected=load)
    st = m.tare_status
    assert st.state == 'averaging' and st.samples_remaining == n and np.all(st.offset == 0)
    for k in range(n - 1):
        m.measure(load)
        assert m.tare_samples_remaining == n - 1 - k
    assert m.tare_status.state == 'averaging'
    m.measure(load)
    st = m.tare_status
    assert st.state == 'done' and st.samples_remaining == 0
    assert np.all(np.abs(st.offset - bias) <= 4 * sigma / math.sqrt(n))

    after = np.array([m.measure(load) for _ in range(4000)])
    contact = np.array([comp.contact_wrench(w, R) for w in after])
    tol = 4 * sigma / math.sqrt(n) + 4 * sigma / math.sqrt(len(after))
    assert np.all(np.abs(contact.mean(axis=0)) <= tol)
    assert np.all(np.abs(after.mean(axis=0) - load) <= tol)


def test_tare_exact_without_noise_and_naive_tare_removes_the_weight():
    mass, com, g = 8.0, np.array([0.0, 0.05, 0.1]), np.array([0, 0, -9.81])
    R = np.eye(3)
    load = resting_payload_load(mass, com, R, g)
    bias = np.array([1.0, 2.0, 3.0, 0.1, 0.2, 0.3])
    comp = FtCompensation.from_params(payload_mass=mass, payload_com=com, gravity=g,
                                      payload_inertia=np.eye(3).ravel(),
                                      compensate_inertia=False, noise_force_std=0.0,
                                      noise_torque_std=0.0)
    m = sensor(2e-3, bias=bias, cutoff_hz=30.0)
    for _ in range(100):
        m.measure(load)
    m.start_tare(10, expected=load)
    for _ in range(10):
        y = m.measure(load)
    assert np.allclose(m.tare_offset, bias, atol=1e-12)
    assert np.allclose(comp.contact_wrench(y, R), 0, atol=1e-9)
    m.start_tare(10)  # naive: expected = 0 also removes the payload load
    for _ in range(10):
        y = m.measure(load)
    assert np.allclose(y, 0, atol=1e-12)
    assert np.allclose(comp.contact_wrench(y, R)[:3], -mass * g, atol=1e-9)


def test_tare_offset_applied_from_completing_sample_and_restart():
    m = sensor(1e-3, bias=(1, 1, 1, 1, 1, 1))
    m.start_tare(3)
    ys = [m.measure(np.zeros(6)) for _ in range(3)]
    assert np.all(ys[0] == 1) and np.all(ys[1] == 1) and np.all(ys[2] == 0)
    m.start_tare(2, expected=np.full(6, 0.5))
    assert m.tare_status.state == 'averaging' and np.all(m.tare_offset == 1)  # old kept
    assert np.all(m.measure(np.zeros(6)) == 0)
    assert np.all(m.measure(np.zeros(6)) == 0.5)
    assert m.tare_status.state == 'done' and np.all(m.tare_status.offset == 0.5)


# --------------------------------------------------------------- decimation

def test_decimation_holds_between_new_outputs():
    d = 4
    x = np.arange(30.0)[:, None] * np.array([1, 2, 3, 0.1, 0.2, 0.3])
    y, new, _ = run(sensor(1e-3, output_decimation=d), x)
    assert np.flatnonzero(new).tolist() == list(range(0, 30, d))
    for k in range(30):
        assert np.array_equal(y[k], x[k - k % d])
    # the filter runs at the internal rate: new outputs equal the undecimated ones
    xr = np.random.default_rng(5).standard_normal((200, 6))
    y1, _, _ = run(sensor(1e-3, cutoff_hz=40.0), xr)
    yd, newd, _ = run(sensor(1e-3, cutoff_hz=40.0, output_decimation=5), xr)
    assert np.array_equal(yd[newd], y1[::5])
    assert np.array_equal(yd[6], y1[5])


def test_decimation_tare_counts_new_outputs_only():
    m = sensor(1e-3, bias=(2, 0, 0, 0, 0, 0), output_decimation=3)
    m.measure(np.zeros(6))  # sample 0: new
    m.start_tare(2)
    remaining = []
    for _ in range(6):
        m.measure(np.zeros(6))
        remaining.append(m.tare_samples_remaining)
    assert remaining == [2, 2, 1, 1, 1, 0]
    assert m.tare_status.state == 'done' and m.tare_offset[0] == 2


def test_saturation_flag_follows_internal_samples_when_decimated():
    m = sensor(1e-3, range_force=(10,) * 3, output_decimation=3)
    x = np.zeros((6, 6))
    x[1, 0] = 50  # a held sample
    y, new, sat = run(m, x)
    assert sat.tolist() == [False, True, False, False, False, False]
    assert m.saturations[0] == 1 and np.all(y == 0)


# -------------------------------------------------------------------- noise

def test_seeded_noise_reproducible_with_given_std():
    kw = dict(noise_force_std=0.3, noise_torque_std=0.01, bias=(1, 2, 3, 0.1, 0.2, 0.3))
    x = np.zeros((20000, 6))
    a, _, _ = run(sensor(1e-3, seed=11, **kw), x)
    b, _, _ = run(sensor(1e-3, seed=11, **kw), x)
    c, _, _ = run(sensor(1e-3, seed=12, **kw), x)
    assert np.array_equal(a, b)
    assert not np.allclose(a, c)
    std = np.array([0.3] * 3 + [0.01] * 3)
    assert np.all(np.abs(a.std(axis=0) / std - 1) < 0.1)
    assert np.allclose(a.mean(axis=0), kw['bias'], atol=float(5 * 0.3 / math.sqrt(len(x))))
    m = sensor(1e-3, seed=11, **kw)
    first = [m.measure(np.zeros(6)) for _ in range(5)]
    m.reset()
    assert np.array_equal([m.measure(np.zeros(6)) for _ in range(5)], first)


def test_no_noise_by_default():
    m = sensor(1e-3)
    w = np.array([1.0, -2.0, 3.0, 0.4, -0.5, 0.6])
    for _ in range(10):
        assert np.array_equal(m.measure(w), w)


# ------------------------------------------------------------ bad parameters

@pytest.mark.parametrize('kw, name', [
    (dict(control_period=0), 'control_period'), (dict(control_period=-1e-3), 'control_period'),
    (dict(control_period=math.nan), 'control_period'),
    (dict(control_period='1e-3'), 'control_period'),
    (dict(bias=(0,) * 5), 'bias'), (dict(bias=(0, 0, 0, 0, 0, math.inf)), 'bias'),
    (dict(noise_force_std=-0.1), 'noise_force_std'),
    (dict(noise_torque_std=math.inf), 'noise_torque_std'),
    (dict(cutoff_hz=-1), 'cutoff_hz'), (dict(cutoff_hz=451.0), 'cutoff_hz'),
    (dict(control_period=4e-3, cutoff_hz=113.0), 'cutoff_hz'),
    (dict(cutoff_hz=math.nan), 'cutoff_hz'),
    (dict(range_force=(0,) * 3), 'range_force'), (dict(range_force=(1, 2)), 'range_force'),
    (dict(range_force=10), 'range_force'),
    (dict(range_torque=(-1,) * 3), 'range_torque'),
    (dict(range_torque=(math.nan,) * 3), 'range_torque'),
    (dict(range_torque=(math.inf,) * 3), 'range_torque'),
    (dict(resolution_force=(-0.1,) * 3), 'resolution_force'),
    (dict(resolution_torque=(math.inf,) * 3), 'resolution_torque'),
    (dict(output_decimation=0), 'output_decimation'),
    (dict(output_decimation=2.5), 'output_decimation'),
    (dict(output_decimation=True), 'output_decimation'),
    (dict(seed=-1), 'seed'), (dict(seed=1.5), 'seed'),
])
def test_bad_parameters_name_themselves(kw, name):
    """The config refuses them (ParameterError naming the parameter)."""
    with pytest.raises(ParameterError, match=rf"^parameter '{name}' = "):
        FtSensorConfig.from_values(dict(dict(control_period=1e-3), **kw))


def test_bad_tare_and_input_arguments():
    m = sensor(1e-3)
    with pytest.raises(ValueError, match=r'^n_samples must be an integer >= 1'):
        m.start_tare(0)
    with pytest.raises(ValueError, match=r'^expected must be 6 finite'):
        m.start_tare(5, expected=np.zeros(3))
    with pytest.raises(ValueError, match=r'^true_wrench must be 6'):
        m.measure(np.zeros(3))
    # the largest allowed cut-off is accepted
    assert sensor(1e-2, cutoff_hz=45.0).cutoff_hz == 45.0


# ------------------------------------------------------------------ timing

def test_tare_with_a_per_sample_reference_removes_only_the_bias():
    """The load changes during the tare (the payload moves): subtracting each sample's
    known load leaves exactly the bias as the offset."""
    m = sensor(1e-3, bias=(30.0, 0, 0, 0, 2.0, 0))
    m.start_tare(40)
    for k in range(40):
        load = np.array([-28.0 + 0.5 * k, 0, -981.0, 0, 2.5 - 0.1 * k, 0])
        m.measure(load, tare_reference=load)
    np.testing.assert_allclose(m.tare_offset, [30.0, 0, 0, 0, 2.0, 0], atol=1e-9)
