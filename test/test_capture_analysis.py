"""The capture analysis (analysis/capture.py) on the orbit reference: momentum against the
simulator's own, drift, capture event, post-capture rate, pose error between runs; figures
in docs/servicer.md#capture-analysis."""

import dataclasses
import math

import numpy as np
import pinocchio as pin
import pytest

from oossim_ros.analysis import capture as ca
from oossim_ros.blocks.servicer.capture import CaptureScenario
from oossim_ros.blocks.servicer.orbit import OrbitModel

pytestmark = pytest.mark.slow     # the capture simulated in the pure loop

MOMENTUM_TOLERANCE = 1e-9          # relative


@pytest.fixture(scope='module')
def orbit():
    return OrbitModel()


@pytest.fixture(scope='module')
def reference(orbit):
    """The orbit reference capture (~13 s wall), its series recorded at every step."""
    result, series = ca.record_capture(orbit=orbit)
    assert result.captured
    return result, series


@pytest.fixture(scope='module')
def analysis(orbit, reference):
    return ca.analyze_capture(orbit, reference[1])


def _common(ta, tb):
    a = np.round(np.asarray(ta) * 1e9).astype(np.int64)
    b = np.round(np.asarray(tb) * 1e9).astype(np.int64)
    return np.intersect1d(a, b, return_indices=True)


def test_state_mapping_round_trip(orbit):
    """Series sample (w x y z, world twists) → Pinocchio (x y z w, local twists) → the
    simulator's momentum, on a random state."""
    rng = np.random.default_rng(3)
    q = pin.randomConfiguration(orbit.model, -np.ones(orbit.model.nq), np.ones(orbit.model.nq))
    v = rng.normal(size=orbit.model.nv)
    row = ca.state_sample(orbit, q, v)
    series = {k: np.array([val]) for k, val in row.items()} | {'t': np.zeros(1)}
    q2, v2 = ca.pinocchio_state(orbit, series, 0)
    assert np.allclose(pin.difference(orbit.model, q, q2), 0.0, atol=1e-12)
    assert np.allclose(v2, v, atol=1e-12)
    m = orbit.momentum(orbit.model.createData(), q, v)
    mom = ca.momentum_series(orbit, series)
    assert np.allclose(mom['p'][0], m.linear, atol=1e-12)
    assert np.allclose(mom['L'][0], m.angular, atol=1e-12)
    assert np.allclose(mom['L_origin'][0], m.angular_origin, atol=1e-12)


def test_momentum_equals_simulator(reference, analysis):
    result, series = reference
    mom = analysis['momentum']
    _, i, j = _common(series['t'], result.series['t'])
    assert i.size == result.series['t'].size               # every recorded sample
    for key in ('p', 'L'):
        ref = result.series[key][j]
        err = np.max(np.linalg.norm(mom[key][i] - ref, axis=1)) / np.linalg.norm(ref[0])
        assert err < MOMENTUM_TOLERANCE, (key, err)


def test_momentum_drift(reference, analysis):
    result, _ = reference
    d = analysis['momentum_drift']
    assert d['within_bound']
    for key in ('linear_relative', 'angular_relative', 'origin_relative',
                'linear_window_relative', 'angular_window_relative'):
        assert d[key] < MOMENTUM_TOLERANCE < ca.MOMENTUM_BOUND, (key, d[key])
    assert d['p0'] == pytest.approx(result.linear_momentum, rel=1e-12)
    assert d['L0'] == pytest.approx(result.angular_momentum, rel=1e-12)
    # the run's own drift (10 ms samples) is within the analysis's (every step)
    assert result.linear_drift <= d['linear'] * (1 + 1e-6) + 1e-15
    assert result.angular_drift <= d['angular'] * (1 + 1e-6) + 1e-15
    assert d['window'][0] == pytest.approx(result.capture_time, abs=1e-9)


def test_momentum_drift_synthetic():
    t = np.arange(5.0)
    p = np.array([[1.0, 0, 0]] * 5)
    p[3, 1] = 0.03
    L = np.array([[0, 2.0, 0]] * 5)
    d = ca.momentum_drift(p, L, t, t_capture=2.0, window=10.0)
    assert d['linear_relative'] == pytest.approx(0.03)
    assert d['angular'] == 0.0
    assert d['linear_window'] == pytest.approx(0.03)
    assert not d['within_bound']


def test_capture_event(orbit, reference, analysis):
    result, series = reference
    dt = series['t'][1] - series['t'][0]
    ev = analysis['capture']
    assert ev['source'] == 'flag'
    assert abs(ev['time'] - result.capture_time) <= dt + 1e-9
    assert ev['body_relative_rate'] == pytest.approx(result.relative_rate_capture, rel=1e-9)
    assert ev['distance'] == pytest.approx(np.linalg.norm(result.misalignment[:3]), rel=1e-6)
    assert ev['relative_linear_velocity'] < 0.005
    assert ev['relative_angular_velocity'] < math.radians(0.5)
    # the grasp constraint's wrench: its peak after capture comes within the window
    assert ev['peak_force'] == pytest.approx(result.peak_force, rel=1e-12)
    assert ev['peak_torque'] == pytest.approx(result.peak_torque, rel=1e-12)
    # without the flag: gripper at the bar, relative twist small, fingers closed on it
    no_flag = {k: v for k, v in series.items() if k != 'grasped'}
    ev2 = ca.capture_event(no_flag, orbit)
    assert ev2['source'] == 'distance'
    assert abs(ev2['time'] - result.capture_time) <= dt + 1e-9


def test_post_capture(reference, analysis):
    result, series = reference
    pc = analysis['post_capture']
    assert pc['end_time'] == pytest.approx(5.0, abs=1e-6)
    assert pc['at_end'] < ca.STABLE_RATE
    assert pc['at_end'] == pytest.approx(result.relative_rate_after, rel=1e-9)
    assert pc['at_capture'] == pytest.approx(result.relative_rate_capture, rel=1e-9)
    assert pc['stabilised']
    # the run's settle time is on 10 ms samples (last one above), the analysis's on 1 ms
    assert abs(pc['settle_time'] - result.settle_time) <= 0.011
    assert np.all(pc['relative_rate'][pc['t'] >= pc['settle_time'] - 1e-9] < ca.STABLE_RATE)


def test_post_capture_synthetic():
    t = np.arange(0.0, 10.0, 0.5)
    rate = np.where(t < 3.0, 0.01, 1e-4)
    rate[2] = 1e-5                                        # below once, then above again
    twist = np.zeros((t.size, 6))
    twist[:, 5] = rate
    s = {'t': t, 'bus_twist': np.zeros((t.size, 6)), 'client_twist': twist}
    pc = ca.post_capture(s, 0.0, window=8.0)
    assert pc['settle_time'] == 3.0 and pc['end_time'] == 8.0
    s['client_twist'][:, 5] = 0.01
    assert math.isnan(ca.post_capture(s, 0.0)['settle_time'])


def test_pose_error(orbit, reference):
    _, series = reference
    same = ca.pose_error(series, series)
    assert same['samples'] == series['t'].size
    for body in ('bus', 'client'):
        assert all(v == 0.0 for v in same[f'{body}_max'].values())
    # a 2-s run with the client's drift 0.1 mm/s faster, against the reference's first 2 s
    scenario = CaptureScenario(max_time=2.0, client_velocity=(0.0, 0.0011, 0.0))
    _, other = ca.record_capture(scenario, orbit=orbit)
    e = ca.pose_error(series, other)
    assert e['samples'] == other['t'].size
    assert e['t'][-1] == pytest.approx(2.0, abs=2e-3)     # time accumulates in float
    # the client moves 1e-4 m/s apart (less the bus's reaction): ~0.2 mm at 2 s
    assert 0.1 < e['client_max']['position_mm'] < 0.25
    assert e['client_max']['velocity_mm_s'] > 0.05
    assert e['bus_max']['position_mm'] >= 0.0
    # the same start: zero
    base = dataclasses.replace(scenario, client_velocity=CaptureScenario().client_velocity)
    _, again = ca.record_capture(base, orbit=orbit)
    assert ca.pose_error(series, again)['client_max']['position_mm'] == 0.0
