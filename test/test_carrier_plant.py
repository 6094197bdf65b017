"""Numerical behaviour of the MuJoCo carrier plant (no ROS)."""

from __future__ import annotations


import mujoco
import numpy as np
import pytest

from oossim_ros.blocks.robot.carrier import CarrierPlant
from oossim_ros.config.blocks import CarrierConfig
from oossim_ros.config.schema import ParameterError

G = np.array([0.0, 0.0, -9.81])


def quat_mat(q: np.ndarray) -> np.ndarray:
    w, x, y, z = q / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def rot_exp(rv: np.ndarray) -> np.ndarray:
    a = np.linalg.norm(rv)
    if a < 1e-15:
        return np.eye(3)
    k = np.array([[0, -rv[2], rv[1]], [rv[2], 0, -rv[0]], [-rv[1], rv[0], 0]]) / a
    return np.eye(3) + np.sin(a) * k + (1 - np.cos(a)) * k @ k


def angle_between(ra: np.ndarray, rb: np.ndarray) -> float:
    r = ra.T @ rb
    skew = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    return float(np.arctan2(np.linalg.norm(skew), np.trace(r) - 1))


TILT = np.array([np.cos(0.2), np.sin(0.2) * 0.6, np.sin(0.2) * 0.0, np.sin(0.2) * 0.8])


@pytest.mark.parametrize('kw', [
    {},
    dict(mockup_com=(0.1, -0.05, -0.25), initial_orientation=tuple(TILT), mockup_mass=80.0,
         mockup_inertia=[5, 0.2, 0.1, 0.2, 6, -0.3, 0.1, -0.3, 7], contact_enabled=False),
])
def test_rest_wrench_is_weight(kw):
    p = CarrierPlant.from_params(**kw)
    for _ in range(300):
        p.step(np.zeros(6))
    pos, quat = p.tcp_pose()
    r = quat_mat(quat)
    w = p.flange_wrench()
    mg = p.payload.mass * G
    f_world, t_world = r @ w[:3], r @ w[3:]
    np.testing.assert_allclose(f_world, mg, atol=0.005 * np.linalg.norm(mg))
    r_com = p.mockup_com_world() - pos
    np.testing.assert_allclose(r_com, r @ p.payload.com, atol=1e-9)
    np.testing.assert_allclose(t_world, np.cross(r_com, mg), atol=0.005 * np.linalg.norm(mg) * 0.3)
    np.testing.assert_array_equal(p.contact_wrench_world(), np.zeros(6))
    print(f'\nrest wrench (sensor frame) {np.round(w, 3)}')


def test_external_push_reaches_the_sensor():
    push = np.array([0.0, 50.0, 20.0, 5.0, 0.0, -3.0])    # at the COM, world axes
    p = CarrierPlant.from_params(contact_enabled=False)
    p.set_external_wrench(push)
    for _ in range(300):
        p.step(np.zeros(6))
    pos, quat = p.tcp_pose()
    r, w = quat_mat(quat), p.flange_wrench()
    load = p.payload.mass * G + push[:3]
    np.testing.assert_allclose(r @ w[:3], load, atol=1e-3)
    np.testing.assert_allclose(r @ w[3:], np.cross(p.mockup_com_world() - pos, load) + push[3:],
                               atol=1e-3)


def test_translation_tracks_command():
    tw = np.array([0.05, 0, 0, 0, 0, 0])
    p = CarrierPlant.from_params(contact_enabled=False)
    p0 = p.tcp_pose()[0]
    p.set_velocity(tw)
    for _ in range(200):
        p.step(tw)
    assert p.time == pytest.approx(0.2)
    v = p.tcp_twist()
    np.testing.assert_allclose(v, tw, atol=0.01 * 0.05)
    pos, quat = p.tcp_pose()
    sp, _ = p.setpoint_pose()
    np.testing.assert_allclose(sp, p0 + tw[:3] * 0.2, atol=1e-12)
    assert np.linalg.norm(pos - sp) < 1e-3
    assert angle_between(quat_mat(quat), np.eye(3)) < 1e-6


@pytest.mark.parametrize('omega, q0', [
    ((0, 0, 0.2), (1, 0, 0, 0)),
    ((0.1, -0.15, 0.2), tuple(TILT)),
])
def test_rotation_tracks_exponential(omega, q0):
    tw = np.array([0.01, 0.0, -0.01, *omega])
    p = CarrierPlant.from_params(contact_enabled=False, initial_orientation=q0)
    r0 = quat_mat(np.asarray(q0, float))
    p.set_velocity(tw)
    for _ in range(500):
        p.step(tw)
    r_exp = rot_exp(np.asarray(omega) * 0.5) @ r0
    err = angle_between(quat_mat(p.tcp_pose()[1]), r_exp)
    print(f'\nattitude error after 0.5 s at w={omega}: {err:.2e} rad')
    assert err < 1e-3
    np.testing.assert_allclose(p.tcp_twist(), tw, atol=1e-3 * np.linalg.norm(tw))


def servo_model(p: CarrierPlant) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mass matrix and joint gain matrices Kp, Kd at the current state."""
    m = np.zeros((6, 6))
    mujoco.mj_fullM(p.model, p.data, m)
    g = p.servo_gains
    kp = np.diag([g['kp_lin']] * 3 + [g['kp_rot']] * 3)
    kd = np.diag([g['kd_lin']] * 3 + [g['kd_rot']] * 3)
    return m, kp, kd


def test_servo_is_stiff_and_well_damped():
    """Poles of M·ë + Kd·ė + Kp·e = 0 for the default mock-up, then a start transient
    (velocity step without set_velocity) against that law discretised like implicitfast."""
    p = CarrierPlant.from_params(contact_enabled=False)
    m, kp, kd = servo_model(p)
    a = np.block([[np.zeros((6, 6)), np.eye(6)],
                  [-np.linalg.solve(m, kp), -np.linalg.solve(m, kd)]])
    poles = np.linalg.eigvals(a)
    osc = poles[poles.imag > 1e-6]
    modes = ', '.join(f'{abs(s) / 2 / np.pi:.1f} Hz zeta {-s.real / abs(s):.2f}' for s in osc)
    print(f'\nservo modes: {modes}; slowest decay {min(-poles.real):.1f} 1/s')
    assert np.all(-osc.real / np.abs(osc) > 0.85)
    assert np.all((np.abs(osc) / 2 / np.pi > 15) & (np.abs(osc) / 2 / np.pi < 30))
    assert min(-poles.real) > 2 * np.pi * 10
    tw = np.array([0.05, 0.0, 0.0, 0.1, 0.0, 0.0])
    qd_d = np.array([0.05, 0.0, 0.0, 0.0, 0.0, 0.1])    # joint rates (yaw, pitch, roll)
    q0 = p.joint_positions()
    e, de, h = np.zeros(6), qd_d.copy(), p.control_period / p.substeps
    gain = h * np.linalg.inv(m + h * kd)
    err, lin = [], []
    for k in range(1, 201):
        p.step(tw)
        err.append(q0 + qd_d * k * p.control_period - p.joint_positions())
        for _ in range(p.substeps):
            de = de - gain @ (kp @ e + kd @ de)
            e = e + h * de
        lin.append(e)
    err, lin = np.array(err), np.array(lin)
    peak = np.abs(lin).max(axis=0)
    print(f'start transient: peak error x {peak[0] * 1e6:.1f} um, roll {peak[5] * 1e6:.1f} urad')
    np.testing.assert_allclose(err, lin, atol=0.01 * peak.max())
    assert np.all(err[:, 0] > -0.01 * peak[0])       # no overshoot along the command
    assert np.abs(err[-1]).max() < 1e-6


@pytest.mark.parametrize('stiffness, damping', [(2e4, 50.0), (1e5, 200.0)])
def test_contact_force_and_sensor(stiffness, damping):
    tw = np.array([0.05, 0, 0, 0, 0, 0])
    p = CarrierPlant.from_params(contact_stiffness=stiffness, contact_damping=damping)
    p.set_velocity(tw)
    first_contact = None
    rows = []
    for _ in range(500):
        p.step(tw)
        pen, n = p.contact_penetration()
        if n and first_contact is None:
            first_contact = p.time
        if pen > 2e-3:
            rows.append((pen, n, p.contact_wrench_world(), p.flange_wrench(), p.tcp_pose(),
                         p.mockup_com_world()))
    assert first_contact == pytest.approx(0.015 / 0.05, abs=2e-3)
    assert len(rows) > 50
    for pen, n, cw, fw, (pos, quat), com in rows:
        assert n == 4
        fx = -cw[0]                               # the wall pushes the mock-up along -x
        assert fx == pytest.approx(stiffness * pen, rel=0.10)
        assert fx == pytest.approx(stiffness * pen + damping * 0.05, rel=0.02)
        np.testing.assert_allclose(cw[1:3], 0.0, atol=1e-6 * fx)
        r = quat_mat(quat)
        f_meas = r @ fw[:3] - p.payload.mass * G   # flange wrench minus weight, world axes
        t_meas = r @ fw[3:] - np.cross(com - pos, p.payload.mass * G)
        t_true = cw[3:] + np.cross(com - pos, cw[:3])   # contact wrench moved to S
        assert np.linalg.norm(f_meas - cw[:3]) < 0.02 * np.linalg.norm(cw[:3])
        assert np.linalg.norm(t_meas - t_true) < 0.02 * np.linalg.norm(t_true)
    pen, _, cw, *_ = rows[-1]
    print(f'\nK={stiffness:g}: penetration {pen * 1e3:.3f} mm, |F| {np.linalg.norm(cw[:3]):.2f} N, '
          f'K*p {stiffness * pen:.2f} N')


def test_contact_disabled_passes_through():
    tw = np.array([0.05, 0, 0, 0, 0, 0])
    p = CarrierPlant.from_params(contact_enabled=False)
    p.set_velocity(tw)
    for _ in range(500):
        p.step(tw)
    assert p.contact_penetration()[1] == 0
    np.testing.assert_array_equal(p.contact_wrench_world(), np.zeros(6))


@pytest.mark.parametrize('kw, name', [
    (dict(mockup_mass=-1), 'mockup_mass'),
    (dict(substeps=0), 'substeps'),
    (dict(control_period=0.0), 'control_period'),
    (dict(contact_stiffness=0.0), 'contact_stiffness'),
    (dict(contact_damping=-1.0), 'contact_damping'),
    (dict(mockup_inertia=[1.0, 0, 0, 0, 1.0, 0, 0, 0, 5.0]), 'mockup_inertia'),
    (dict(mockup_inertia=[1.0, 1.0, 5.0]), 'mockup_inertia'),
    (dict(mockup_com=(0, 0)), 'mockup_com'),
    (dict(initial_orientation=(0, 0, 0, 0)), 'initial_orientation'),
    (dict(servo_kp_lin=1e12), 'servo_kp_lin'),
    (dict(bogus=1), 'bogus'),
])
def test_bad_parameters_refused_by_the_config(kw, name):
    with pytest.raises(ParameterError, match=name):
        CarrierConfig.from_values(kw)


@pytest.mark.parametrize('kw, name', [
    (dict(contact_position=0.2), 'contact_position'),       # inside the mock-up at start
    (dict(servo_kp_lin=1e10), 'servo_kp'),                  # unstable with doubled gains
])
def test_bad_parameters_refused_by_the_plant(kw, name):
    CarrierConfig.from_values(kw)
    with pytest.raises(ValueError, match=name):
        CarrierPlant.from_params(**kw)


def test_push_measured_exactly_after_inertial_compensation():
    """A 20 N push at the COM while the servo accelerates the mock-up: the flange wrench
    compensated with the plant's instantaneous sensor-frame motion gives back 20 N."""
    from oossim_ros.blocks import rotation
    from oossim_ros.blocks.ft_sensor.compensation import FtCompensation
    plant = CarrierPlant.from_params(contact_enabled=False)
    comp = FtCompensation.from_params(payload_mass=100.0, payload_com=[0, 0, -0.3],
                                      payload_inertia=(np.eye(3) * 6.0).ravel(),
                                      gravity=[0, 0, -9.81], noise_force_std=0.0,
                                      noise_torque_std=0.0)
    cmd = np.zeros(6)
    for k in range(150):
        plant.set_external_wrench([20.0, 0, 0, 0, 0, 0])
        cmd[0] += 0.15 * 1e-3                 # the servo accelerates at 0.15 m/s² meanwhile
        plant.step(cmd)
    _, q = plant.tcp_pose()
    w = comp.contact_wrench(plant.flange_wrench(), rotation.to_matrix(q), plant.tcp_twist(),
                            plant.tcp_acceleration())
    np.testing.assert_allclose(w[:3], [20.0, 0, 0], atol=0.05)
    assert np.abs(w[3:]).max() < 0.05
