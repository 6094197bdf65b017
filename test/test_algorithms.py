"""Unit tests of the pure modules: rigid body, delay, passivity, FT compensation, sync."""

import numpy as np
import pytest

from oossim_ros.blocks import rotation
from oossim_ros.blocks.delay.delay_line import DelayLine, delay_samples
from oossim_ros.blocks.ft_sensor.compensation import FtCompensation
from oossim_ros.blocks.passivity.controller import PassivityController
from oossim_ros.blocks.satellite.rigid_body import RigidBody
from oossim_ros.wire.stamp_sync import StampSync

T = 1e-3


def body(inertia=(6.0, 6.0, 6.0), twist=(0,) * 6, mass=100.0):
    return RigidBody(mass, np.diag(inertia), [0, 0, 1.2], [1, 0, 0, 0], twist)


def test_constant_force_momentum_equals_impulse_exactly():
    b = body()
    f = np.array([20.0, -5.0, 3.0, 0, 0, 0])
    for _ in range(100):
        b.step_euler(f, T)
    np.testing.assert_allclose(b.state.momentum, f[:3] * 100 * T, rtol=1e-12)


def test_euler_energy_identity_and_gain():
    """H(k+1) = H(k) + T·v(k)ᵀf + ½T²fᵀf/m: the last term is the non-physical gain."""
    b = body(twist=(0.05, 0, 0, 0, 0, 0))
    f = np.array([-30.0, 10.0, 0, 0, 0, 0])
    for _ in range(50):
        h0, v0 = b.kinetic_energy(), b.velocity.copy()
        b.step_euler(f, T)
        expected = h0 + T * v0 @ f[:3] + 0.5 * T ** 2 * f[:3] @ f[:3] / 100.0
        assert b.kinetic_energy() == pytest.approx(expected, rel=1e-12, abs=1e-15)


def test_position_follows_commanded_velocity():
    b = body(twist=(0.05, 0, 0, 0, 0, 0))
    for _ in range(1000):
        b.step_euler(np.zeros(6), T)
    np.testing.assert_allclose(b.state.position, [0.05, 0, 1.2], atol=1e-12)


def test_constant_spin_attitude():
    b = body(twist=(0, 0, 0, 0, 0, 0.2))
    for _ in range(1000):
        b.step_euler(np.zeros(6), T)
    q = b.state.orientation
    assert 2 * np.arctan2(q[3], q[0]) == pytest.approx(0.2, abs=1e-9)
    assert b.kinetic_energy() == pytest.approx(0.5 * 6.0 * 0.04, rel=1e-12)


def test_euler_tumbler_gains_energy():
    """Torque-free asymmetric body near the intermediate axis: explicit Euler creates
    energy (the gyroscopic term), which the passive integrator must later remove."""
    b = RigidBody(1.0, np.diag([1.0, 2.0, 3.0]), [0, 0, 0], [1, 0, 0, 0],
                  [0, 0, 0, 0.01, 1.0, 0.01])
    h0 = b.kinetic_energy()
    for _ in range(6000):
        b.step_euler(np.zeros(6), 0.01)
    assert b.kinetic_energy() > h0 * 1.001


@pytest.mark.parametrize('inertia', [np.diag([1.0, -1.0, 1.0]), np.array(
    [[1.0, 2.0, 0], [0, 1.0, 0], [0, 0, 1.0]])])
def test_invalid_inertia_rejected(inertia):
    with pytest.raises(ValueError, match='inertia'):
        RigidBody(1.0, inertia, [0, 0, 0], [1, 0, 0, 0], [0] * 6)


def test_delay_line_outputs_input_mu_steps_earlier():
    assert delay_samples(0.020, 0.001) == 20 and delay_samples(0.0104, 0.004) == 3
    line = DelayLine(3, fill='zero')
    out = [line.push(np.array([k]))[0] for k in range(1, 8)]
    assert out == [0, 0, 0, 1, 2, 3, 4]
    line = DelayLine(2, fill='first')
    assert [line.push(np.array([k]))[0] for k in (5, 6, 7, 8)] == [5, 5, 5, 6]
    line = DelayLine(0)
    assert line.push(np.array([9.0]))[0] == 9.0


def test_passivity_zero_delay_is_transparent():
    pc = PassivityController.from_params(control_period=T, pc_mode='standard')
    rng = np.random.default_rng(1)
    for _ in range(100):
        f, v = rng.normal(size=6), rng.normal(size=6)
        out = pc.step(f, v, v)
        np.testing.assert_array_equal(out.command, v)
        assert out.observed == 0 and out.dissipated == 0


def test_standard_pc_dissipates_exactly_the_active_energy():
    pc = PassivityController.from_params(control_period=T, pc_mode='standard', beta_max=1e6)
    f = np.array([10.0, 0, 0, 0, 0, 0])
    v1 = np.array([0.1, 0, 0, 0, 0, 0])
    out = pc.step(f, v1, np.zeros(6))   # W = T·F·(0 − 0.1) = −1e-3 J
    assert out.observed == pytest.approx(-1e-3)
    assert out.dissipated == pytest.approx(1e-3)
    assert out.passivity == pytest.approx(0.0, abs=1e-15)
    assert out.beta[0] == pytest.approx(1e-3 / (T * 100))
    np.testing.assert_allclose(out.command, out.beta[0] * f)
    # energy already stored: a later passive sample needs no damping
    out = pc.step(f, np.zeros(6), v1)
    assert out.beta[0] == 0 and out.passivity == pytest.approx(1e-3)


def test_pc_saturation_is_counted():
    pc = PassivityController.from_params(control_period=T, pc_mode='standard', beta_max=1e-6)
    out = pc.step(np.array([1.0, 0, 0, 0, 0, 0]), np.array([1.0, 0, 0, 0, 0, 0]), np.zeros(6))
    assert out.saturated and pc.saturations == 1 and out.passivity < 0


def delayed_contact(pc_mode: str, delay_ms: float, k_wall=2e4, duration=3.0,
                    observer='delay', lag_samples=0, tau=0.0):
    """1-D satellite (100 kg, 0.05 m/s) rendered through a delay, bouncing on a spring
    wall. The plant is ideal, or lags: its velocity v_m follows the command v2 after
    ``lag_samples`` and a first-order lag ``tau`` (a servo); the wall sees x += T·v_m.
    Returns (speeds after each contact, min W + E_d, min W_c,
    max |W_p − Σ T·F·(v_m − v2)|)."""
    m, T_ = 100.0, 1e-3
    sat = RigidBody(m, np.eye(3), [0, 0, 0], [1, 0, 0, 0], [0.05, 0, 0, 0, 0, 0])
    line = DelayLine(delay_samples(delay_ms * 1e-3, T_))
    lag = DelayLine(lag_samples)
    pc = PassivityController.from_params(control_period=T_, pc_mode=pc_mode, beta_max=10.0,
                                         observer=observer)
    x, wall, a = 0.0, 0.01, T_ / (tau + T_)
    v_m = np.array([0.05, 0, 0, 0, 0, 0])
    for _ in range(lag_samples):
        lag.push(v_m)
    in_contact, speeds, min_pass, min_channel, plant_err, plant_sum = False, [], 0.0, 0.0, 0.0, 0.0
    for _ in range(int(duration / T_)):
        f = np.zeros(6)
        f[0] = -k_wall * (x - wall) if x > wall else 0.0
        if in_contact and f[0] == 0.0:
            speeds.append(abs(sat.velocity[0]))
        in_contact = f[0] != 0.0
        sat.step_euler(f, T_)
        v1 = sat.twist_world()
        out = pc.step(f, v1, line.push(v1), v_m.copy())
        plant_sum += T_ * float(f @ (v_m - out.command))
        plant_err = max(plant_err, abs(out.plant - plant_sum))
        min_pass, min_channel = min(min_pass, out.passivity), min(min_channel, out.channel)
        v_m = v_m + a * (lag.push(out.command) - v_m)
        x += T_ * v_m[0]
    return speeds, min_pass, min_channel, plant_err


def test_delayed_contact_gains_energy_without_pc_and_not_with_it():
    speeds_off, pass_off, _, _ = delayed_contact('off', 20.0)
    speeds_std, pass_std, _, _ = delayed_contact('standard', 20.0)
    assert speeds_off and speeds_off[0] > 0.05 * 1.05, speeds_off   # energy created
    assert pass_off < 0
    # what remains (~1e-5 relative) is explicit Euler's own gain, not the delay's
    assert speeds_std and all(s <= 0.05 * (1 + 1e-4) for s in speeds_std), speeds_std
    assert pass_std >= -1e-12


@pytest.mark.parametrize('delay_ms', [0.0, 20.0])
def test_channel_observer_covers_the_plant_lag(delay_ms):
    """The commanded-twist observer cannot see a lagging robot: the bounce gains energy
    even with no delay. The channel observer (measured twist) removes it, and the delay
    port stays passive at every sample with either."""
    lagging = dict(lag_samples=3, tau=0.01)
    sp_delay, pass_delay, ch_delay, _ = delayed_contact('standard', delay_ms, **lagging)
    sp_chan, pass_chan, ch_chan, plant_err = delayed_contact('standard', delay_ms,
                                                             observer='channel', **lagging)
    assert sp_delay and sp_delay[0] > 0.05 * 1.01, sp_delay      # the lag creates energy
    assert ch_delay < 0                                           # ... and W_c shows it
    assert sp_chan and all(s <= 0.05 for s in sp_chan), sp_chan
    assert pass_delay >= -1e-12 and pass_chan >= -1e-12
    assert plant_err < 1e-12


def test_channel_correction_is_rate_limited_and_ignores_sensor_noise():
    """A steady channel deficit (the robot lags behind v1 against a 10 N contact): the
    correction ramps up by at most correction_rate·T per cycle; once only sensor noise is
    left (‖F‖ < channel_force_min, directions at random) it ramps out at the same rate
    and stays 0: noise is never damped."""
    rate = 2.0
    pc = PassivityController.from_params(control_period=T, pc_mode='standard', beta_max=10.0,
                                         observer='channel', plant_lag_periods=3,
                                         correction_rate=rate, channel_force_min=2.0)
    v1 = np.array([0.1, 0, 0, 0, 0, 0])
    rng = np.random.default_rng(0)
    prev, steps, peak = np.zeros(6), [], 0.0
    for k in range(700):
        if k < 200:
            f, v_m = np.array([10.0, 0, 0, 0, 0, 0]), v1 - [0.01, 0, 0, 0, 0, 0]
        else:
            f, v_m = np.concatenate((rng.normal(0, 0.2, 3), np.zeros(3))), v1.copy()
        out = pc.step(f, v1, v1, v_m)
        c = out.command - v1
        steps.append(np.linalg.norm(c - prev))
        peak = max(peak, np.linalg.norm(c))
        prev = c
        assert out.passivity >= -1e-15               # the delay port (no delay) stays passive
    assert max(steps) <= rate * T * (1 + 1e-9)
    assert peak == pytest.approx(200 * rate * T)     # it did damp the deficit, at the rate
    assert pc.channel < 0                            # ... which stays pending: v_m never moved
    assert np.all(prev == 0.0) and all(s == 0.0 for s in steps[-250:])   # ramped out


def test_channel_correction_rates_are_per_part():
    """A torque-only deficit ramps the angular correction at correction_angular_rate."""
    pc = PassivityController.from_params(control_period=T, pc_mode='standard', beta_max=10.0,
                                         observer='channel', correction_rate=2.0,
                                         correction_angular_rate=0.2)
    v1 = np.array([0, 0, 0, 0, 0, 0.1])
    tau = np.array([0, 0, 0, 0, 0, 5.0])
    for k in range(1, 51):
        out = pc.step(tau, v1, v1, v1 - [0, 0, 0, 0, 0, 0.01])
        assert out.channel_correction[5] == pytest.approx(k * 0.2 * T)
        assert np.all(out.channel_correction[:3] == 0.0)


def test_ft_compensation_removes_static_payload():
    m, r = 100.0, np.array([0.0, 0.0, -0.3])
    g = np.array([0, 0, -9.81])
    R = rotation.to_matrix(rotation.exp(np.array([0.3, -0.2, 0.5])))
    f_s = R.T @ (m * g)                 # the mock-up's weight pulling on the sensor
    tau_s = np.cross(r, f_s)
    comp = FtCompensation.from_params(payload_mass=m, payload_com=r,
                                      payload_inertia=np.eye(3).ravel(), gravity=g,
                                      noise_force_std=0.0, noise_torque_std=0.0)
    np.testing.assert_allclose(comp.contact_wrench(np.concatenate((f_s, tau_s)), R),
                               np.zeros(6), atol=1e-9)
    # a contact force of 50 N along x applied at the COM appears as is
    extra = R.T @ np.array([50.0, 0, 0])
    w = comp.contact_wrench(np.concatenate((f_s + extra, tau_s + np.cross(r, extra))), R)
    np.testing.assert_allclose(w, [50, 0, 0, 0, 0, 0], atol=1e-9)


def test_ft_compensation_removes_inertial_load_of_a_spinning_payload():
    """Payload rotating about z and accelerating: the flange carries exactly its
    Newton–Euler load, which the compensation must remove (no contact)."""
    m, r, I = 50.0, np.array([0.1, 0.0, -0.3]), np.diag([2.0, 3.0, 4.0])
    comp = FtCompensation.from_params(payload_mass=m, payload_com=r, payload_inertia=np.ravel(I),
                                      gravity=[0, 0, -9.81], noise_force_std=0.0,
                                      noise_torque_std=0.0)
    g = np.array([0, 0, -9.81])
    w, alpha, a_s = np.array([0.1, 0, 0.5]), np.array([0, 0.3, 2.0]), np.array([1.0, 0, 0])
    a_c = a_s + np.cross(alpha, r) + np.cross(w, np.cross(w, r))
    f_s = m * (g - a_c)                                  # flange pull = −(flange on payload)
    tau_s = np.cross(r, f_s) - (I @ alpha + np.cross(w, I @ w))
    twist, accel = np.concatenate((np.zeros(3), w)), np.concatenate((a_s, alpha))
    np.testing.assert_allclose(
        comp.contact_wrench(np.concatenate((f_s, tau_s)), np.eye(3), twist, accel),
        np.zeros(6), atol=1e-9)


def test_ft_noise_is_seeded():
    a = FtCompensation.from_params(payload_mass=1, payload_com=[0, 0, 0], gravity=[0, 0, 0],
                                   noise_force_std=0.5, noise_torque_std=0.05, seed=7)
    b = FtCompensation.from_params(payload_mass=1, payload_com=[0, 0, 0], gravity=[0, 0, 0],
                                   noise_force_std=0.5, noise_torque_std=0.05, seed=7)
    samples = [a.contact_wrench(np.zeros(6), np.eye(3)) for _ in range(2000)]
    np.testing.assert_array_equal(samples[-1], [b.contact_wrench(np.zeros(6), np.eye(3))
                                                for _ in range(2000)][-1])
    assert np.std(np.array(samples)[:, 0]) == pytest.approx(0.5, rel=0.1)


def test_stamp_sync_matches_exact_stamps_and_flags_repeats():
    s = StampSync(('a', 'b'))
    assert s.add('a', 1, 'a1') == []
    assert s.add('a', 2, 'a2') == []
    assert s.add('b', 2, 'b2') == [(2, {'a': 'a2', 'b': 'b2'})]
    assert s.stale == 1                 # step 1 can never complete now
    assert s.add('b', 2, 'b2') == []    # one input again: not a re-sent step
    assert s.duplicates == 1
    assert s.add('a', 2, 'a2') == [(2, {})]   # every input of step 2 again: answer it once
    assert s.add('a', 1, 'late') == [] and s.stale == 2
    assert s.add('a', 3, 'a3') == [] and s.add('b', 3, 'b3') == [(3, {'a': 'a3', 'b': 'b3'})]
    assert s.add('b', 2, 'b2') == [] and s.add('a', 2, 'a2') == [(2, {})]  # older, still answered


def test_stamp_sync_forgets_repeats_of_steps_long_gone():
    from oossim_ros.wire.stamp_sync import REMEMBERED
    s = StampSync(('a',))
    for k in range(REMEMBERED + 5):
        assert s.add('a', k, k) == [(k, {'a': k})]
    assert s.add('a', 2, 2) == []          # beyond what a node keeps: only counted
    assert s.add('a', 10, 10) == [(10, {})]
    assert s.stale == 2


def test_rotation_helpers():
    q = rotation.exp(np.array([0, 0, np.pi / 2]))
    np.testing.assert_allclose(rotation.to_matrix(q) @ [1, 0, 0], [0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(rotation.multiply(q, q), rotation.exp(np.array([0, 0, np.pi])),
                               atol=1e-12)
    with pytest.raises(ValueError):
        rotation.normalize(np.zeros(4))


def test_quaternion_from_matrix_round_trip():
    rng = np.random.default_rng(0)
    for _ in range(200):
        q = rotation.normalize(rng.normal(size=4))
        q = q if q[0] >= 0 else -q
        np.testing.assert_allclose(rotation.from_matrix(rotation.to_matrix(q)), q, atol=1e-12)
    q = rotation.exp(np.array([np.pi, 0, 0]))      # 180°: the trace <= 0 branch
    np.testing.assert_allclose(rotation.to_matrix(rotation.from_matrix(rotation.to_matrix(q))),
                               rotation.to_matrix(q), atol=1e-12)


@pytest.mark.parametrize('profile', ['constant', 'half_sine'])
@pytest.mark.parametrize('period', [1e-3, 4e-3, 1e-2])
def test_push_schedule_delivers_the_exact_impulse(profile, period):
    from oossim_ros.blocks.robot.pushes import PushSchedule
    s = PushSchedule([0.0123, 0.017, 0.0, 30.0, 0, 0, 0, -2.0], profile)
    total = sum(np.array(s.mean_over(k * period, period)) * period for k in range(int(0.1 / period)))
    expected = np.array([0, 30.0, 0, 0, 0, -2.0]) * 0.017 * (1 if profile == 'constant'
                                                             else 2 / np.pi)
    np.testing.assert_allclose(total, expected, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(s.impulse(0), expected, rtol=1e-12)


def test_push_schedule_rejects_bad_shapes():
    from oossim_ros.blocks.robot.pushes import PushSchedule
    with pytest.raises(ValueError, match='groups of 8'):
        PushSchedule([0.0] * 7)
    with pytest.raises(ValueError, match='push_profile'):
        PushSchedule([0.0] * 8, 'square')


LIMITS = dict(max_speed=0.5, max_angular_speed=1.0, max_acceleration=5.0,
              max_angular_acceleration=10.0, max_contact_force=1000.0, stop_deceleration=0.5,
              stop_angular_deceleration=1.0)


@pytest.mark.parametrize('cmd, prev, force, cause', [
    ([0.6, 0, 0, 0, 0, 0], [0.6, 0, 0, 0, 0, 0], 0, 'speed 0.6 m/s above the limit 0.5'),
    ([0, 0, 0, 0, 1.5, 0], [0, 0, 0, 0, 1.5, 0], 0, 'angular speed 1.5 rad/s'),
    ([0.01, 0, 0, 0, 0, 0], [0, 0, 0, 0, 0, 0], 0, 'acceleration 10 m/s^2 above'),
    ([0, 0, 0, 0, 0, 0.02], [0, 0, 0, 0, 0, 0], 0, 'angular acceleration 20 rad/s^2'),
    ([0, 0, 0, 0, 0, 0], [0, 0, 0, 0, 0, 0], 1200.0, 'contact force 1200 N above'),
    ([0.3, 0, 0, 0, 0.5, 0], [0.3, 0, 0, 0, 0.5, 0], 900.0, None),
])
def test_safety_limits_name_the_cause(cmd, prev, force, cause):
    from oossim_ros.blocks.robot.safety import SafetyLimits
    got = SafetyLimits(**LIMITS).violation(np.array(cmd), np.array(prev), 1e-3,
                                           np.array([0, force, 0, 0, 0, 0]))
    assert (got is None) if cause is None else (cause in got), got


def test_protective_stop_ramps_to_rest_with_bounded_deceleration():
    from oossim_ros.blocks.robot.safety import SafetyLimits
    lim = SafetyLimits(**LIMITS)
    v = np.array([0.03, -0.04, 0, 0, 0, 0.2])
    history = [v]
    for _ in range(400):
        history.append(lim.ramp_to_rest(history[-1], 1e-3))
    h = np.array(history)
    dv = np.linalg.norm(np.diff(h[:, :3], axis=0), axis=1) / 1e-3
    dw = np.linalg.norm(np.diff(h[:, 3:], axis=0), axis=1) / 1e-3
    assert dv.max() <= 0.5 + 1e-9 and dw.max() <= 1.0 + 1e-9
    np.testing.assert_allclose(h[100:, :3], 0, atol=1e-15)    # 0.05 m/s at 0.5 m/s²: 0.1 s
    np.testing.assert_allclose(h[200:, 3:], 0, atol=1e-15)
    np.testing.assert_allclose(h[50, :2] / np.linalg.norm(h[50, :2]), [0.6, -0.8])  # no turn


def test_payload_load_is_what_compensation_maps_to_zero():
    m, r, I = 50.0, np.array([0.1, 0.0, -0.3]), np.diag([2.0, 3.0, 4.0])
    comp = FtCompensation.from_params(payload_mass=m, payload_com=r, payload_inertia=np.ravel(I),
                                      gravity=[0, 0, -9.81], noise_force_std=0.0,
                                      noise_torque_std=0.0)
    R = rotation.to_matrix(rotation.exp(np.array([0.2, -0.1, 0.4])))
    twist, accel = np.array([0.1, 0, 0, 0.1, -0.2, 0.5]), np.array([1.0, 0.3, 0, 0, 0.3, 2.0])
    np.testing.assert_allclose(comp.contact_wrench(comp.payload_load(R, twist, accel), R, twist,
                                                   accel), np.zeros(6), atol=1e-9)
