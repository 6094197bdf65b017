"""The orbit reference of a capture (blocks/servicer): momentum conservation free and through
the grasp, the capture of a tumbling client, torque limits; figures in docs/servicer.md."""

import math

import numpy as np
import pinocchio as pin
import pytest

from oossim_ros.blocks.servicer.capture import (NOISY_CAMERA, NOISY_CAMERA_PARAMETERS,
                                                CaptureScenario, DifferentialIk, PoseCamera,
                                                PoseTracker, pose_error, run_capture)
from oossim_ros.blocks.servicer.impedance import FingerServo, JointImpedance, modal_damping
from oossim_ros.blocks.servicer.lwr_description import FLANGE_FRAME, TCP_FRAME, LwrDescription
from oossim_ros.blocks.servicer.orbit import OrbitModel, OrbitSimulator, ServicerArm, placement

Q_ARM = np.array([0.0, 0.7, 0.0, 1.7, 0.0, 1.0, 0.0])
MOMENTUM_TOLERANCE = 1e-9          # relative, ‖Δp‖/‖p‖ and ‖ΔL‖/‖L‖


@pytest.fixture(scope='module')
def orbit():
    return OrbitModel()


def test_lwr_description_figures():
    arm = LwrDescription()
    model = pin.buildModelFromXML(arm.urdf())
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    z = {n: data.oMi[model.getJointId(n)].translation[2] for n in ('lwr_a2', 'lwr_a4', 'lwr_a6')}
    assert z['lwr_a2'] == pytest.approx(0.31)
    assert z['lwr_a4'] - z['lwr_a2'] == pytest.approx(0.40)
    assert z['lwr_a6'] - z['lwr_a4'] == pytest.approx(0.39)
    assert (data.oMf[model.getFrameId(FLANGE_FRAME)].translation[2] - z['lwr_a6']
            == pytest.approx(0.078))
    assert arm.arm_mass == pytest.approx(16.4)
    assert sum(i.mass for i in model.inertias) == pytest.approx(arm.mass)
    np.testing.assert_allclose(np.degrees(arm.upper), [170, 120, 170, 120, 170, 120, 170])
    np.testing.assert_allclose(arm.torque_limit, [176, 176, 100, 100, 100, 38, 38])
    np.testing.assert_allclose(model.effortLimit[:7], arm.torque_limit)
    assert np.all((np.degrees(arm.velocity_limit) >= 110) & (np.degrees(arm.velocity_limit) <= 205))
    # the gripper frame midway between the fingers, on the flange axis
    tcp = data.oMf[model.getFrameId(TCP_FRAME)].translation
    np.testing.assert_allclose(tcp, [0, 0, 1.178 + arm.gripper.tcp_z], atol=1e-12)


def test_two_free_flyers_under_the_universe(orbit):
    m = orbit.model
    assert (m.nq, m.nv) == (7 + 7 + 2 + 7, 6 + 7 + 2 + 6)
    assert m.parents[orbit.bus_joint] == 0 and m.parents[orbit.client_joint] == 0
    assert m.joints[orbit.client_joint].shortname() == 'JointModelFreeFlyer'
    assert orbit.total_mass == pytest.approx(300 + LwrDescription().mass + 100)
    assert np.all(m.gravity.vector == 0)


def test_modal_damping_damps_every_mode_at_the_ratio():
    arm = ServicerArm(OrbitModel())
    m = arm.mass_matrix(np.array([0.3, 0.02, -0.4, 1.2, 0.1, 0.9, 0.0]))   # J1, J3 near-aligned
    k = np.array(JointImpedance().stiffness)
    d = modal_damping(m, k, 0.7)
    np.testing.assert_allclose(d, d.T, atol=1e-12)
    # modes of (M, K): ζ_i = φᵢᵀDφᵢ / (2√(λ_i)) with φᵢᵀMφᵢ = 1
    chol = np.linalg.cholesky(m)
    lam, vec = np.linalg.eigh(np.linalg.solve(chol, np.linalg.solve(chol, np.diag(k)).T))
    phi = np.linalg.solve(chol.T, vec)
    np.testing.assert_allclose(np.diag(phi.T @ d @ phi) / (2 * np.sqrt(lam)), 0.7, rtol=1e-9)


def test_camera_latency_noise_and_tracker():
    cam = PoseCamera(latency_steps=3)
    poses = [pin.SE3(np.eye(3), np.array([0.01 * k, 0, 0])) for k in range(6)]
    out = [cam.measure(p) for p in poses]
    assert out[:3] == [None] * 3 and out[5].translation[0] == pytest.approx(0.02)
    a = [PoseCamera(1e-3, 1e-3, seed=4).measure(poses[1]) for _ in range(2)]
    assert a[0].isApprox(a[1]) and not a[0].isApprox(poses[1])
    cam = PoseCamera(latency_steps=1, period_steps=2)
    assert [cam.measure(p) is None for p in poses] == [True, False, True, False, True, False]
    # constant twist: the α-β filter converges to the pose and the twist, frames at every
    # step or every 40th
    dt = 1e-3
    v, w = np.array([0.01, -0.02, 0.005]), np.radians([1.0, 2.0, -0.5])
    for frame, alpha in ((1, 0.05), (40, 0.3)):
        tr = PoseTracker(dt, frame * dt, alpha)
        for k in range(4000):
            x = pin.SE3(pin.exp3(w * k * dt), v * k * dt)
            tr.update(x if k % frame == 0 else None)
        np.testing.assert_allclose(tr.velocity, v, atol=1e-6)
        np.testing.assert_allclose(tr.angular_velocity, w, atol=1e-6)
        assert max(pose_error(tr.pose, x)) < 1e-6


def test_differential_ik_reaches_a_pose(orbit):
    arm = ServicerArm(orbit)
    ik = DifferentialIk(arm, Q_ARM)
    target = arm.tcp_pose(Q_ARM) * pin.SE3(pin.exp3(np.array([0.1, 0, 0.2])),
                                           np.array([0.05, -0.1, -0.08]))
    q = Q_ARM.copy()
    for _ in range(3000):
        q = ik.step(q, target, 1e-3)
    # the damped pseudo-inverse lets the null-space pull leak: a sub-µm steady error
    assert max(pose_error(arm.tcp_pose(q), target)) < 1e-5
    assert np.all(q < orbit.arm.upper) and np.all(q > orbit.arm.lower)


def _free_state(orbit):
    q0 = orbit.configuration(placement((0, 0, 0), (0.1, -0.2, 0.3)), Q_ARM, [0.04, 0.04],
                             placement((2.2, 0.1, -0.1), (0.3, 0.2, -0.1)))
    omega = math.radians(2.0) * np.array([1.0, 1.0, 0.5]) / 1.5
    v0 = orbit.velocity(q0, bus_twist=[0.01, 0.0, 0.002, 0.001, -0.002, 0.003],
                        client_twist=[0.0, 0.003, 0.0, *omega])
    return q0, v0


def _run_impedance(orbit, q0, v0, q_desired, seconds, substeps=1):
    """Arm under joint impedance toward q_desired, fingers held; (sim, momenta, torques)."""
    sim = OrbitSimulator(orbit, q0, v0, substeps=substeps)
    arm, ctl, fingers = ServicerArm(orbit), JointImpedance(), FingerServo()
    momenta, applied, demand = [sim.momentum()], [], []
    for k in range(round(seconds / sim.dt)):
        q, v = sim.q, sim.v
        tau = ctl.torque(q[orbit.arm_q], v[orbit.arm_v], q_desired,
                         arm.mass_matrix(q[orbit.arm_q]))
        applied.append(tau)
        demand.append(ctl.demand)
        sim.step(np.concatenate([tau, fingers.force(q[orbit.finger_q], v[orbit.finger_v],
                                                    0.04)]))
        if k % 100 == 99:
            momenta.append(sim.momentum())
    return sim, momenta, np.array(applied), np.array(demand)


def _relative_drift(momenta):
    m0 = momenta[0]
    return (max(np.linalg.norm(m.linear - m0.linear) for m in momenta)
            / np.linalg.norm(m0.linear),
            max(np.linalg.norm(m.angular - m0.angular) for m in momenta)
            / np.linalg.norm(m0.angular),
            max(np.linalg.norm(m.angular_origin - m0.angular_origin) for m in momenta)
            / np.linalg.norm(m0.angular_origin))


def test_free_tumbling_conserves_momentum(orbit):
    """(a) Both bodies tumbling, the arm holding still: p, L_G, L_O drift < 1e-9 relative
    over 10 s (measured ~1e-11, RK4 at T = 1 ms)."""
    q0, v0 = _free_state(orbit)
    sim, momenta, _, _ = _run_impedance(orbit, q0, v0, Q_ARM, 10.0)
    assert max(_relative_drift(momenta)) < MOMENTUM_TOLERANCE
    assert np.max(np.abs(sim.q[orbit.arm_q] - Q_ARM)) < 1e-4     # held still
    assert np.linalg.norm(momenta[0].linear) > 1.0                # a non-trivial test


def test_torque_limits_respected_and_momentum_kept_when_saturated(orbit):
    """(c) A 0.3 rad step on every joint asks for up to 300 N·m: the applied torques stay
    within ±τ_max and the limits do bite. The momentum is still conserved to the integration
    error, larger for this violent motion (joints at ~5× their velocity limits) and
    shrinking as h⁴: ~6e-7 at T = 1 ms, ~2e-9 with 4 substeps."""
    q0, v0 = _free_state(orbit)
    limit = LwrDescription().torque_limit
    for substeps, tolerance in ((1, 1e-6), (4, 5e-9)):
        _, momenta, applied, demand = _run_impedance(orbit, q0, v0, Q_ARM + 0.3, 1.5,
                                                     substeps)
        assert np.all(np.abs(applied) <= limit + 1e-12)
        assert np.any(np.abs(demand) > limit)
        assert max(_relative_drift(momenta)) < tolerance


@pytest.fixture(scope='module')
def capture():
    return run_capture(CaptureScenario())


@pytest.mark.slow
def test_capture_of_a_tumbling_client(capture):
    """(b) Client at 2 °/s about (1, 1, 0.5)/1.5 (not principal), gripper starting 0.49 m
    from the pre-grasp: the grasp closes, the momentum is conserved through it, and the
    relative rate of the two bodies is < 0.1 °/s 5 s after capture."""
    r = capture
    assert r.captured and list(r.phase_times) == ['acquire', 'approach', 'insert', 'close',
                                                  'stabilise']
    assert 10.0 < r.capture_time < 25.0
    assert np.linalg.norm(r.misalignment[:3]) < 0.005
    assert np.linalg.norm(r.misalignment[3:]) < math.radians(2.0)
    assert r.linear_drift / r.linear_momentum < MOMENTUM_TOLERANCE
    assert r.angular_drift / r.angular_momentum < MOMENTUM_TOLERANCE
    rate = r.series['relative_rate'][r.series['t'] <= r.capture_time][-1]
    assert rate > math.radians(1.5)                       # there was something to stop
    assert r.relative_rate_after < math.radians(0.1)
    assert r.constraint_error < 1e-4                      # the lock holds
    assert 0.0 < r.peak_force < 100.0 and r.peak_torque < 50.0
    assert r.max_torque_ratio <= 1.0 and r.max_velocity_ratio < 1.0
    assert r.kinetic_energy[1] < r.kinetic_energy[0]      # the damping dissipates


@pytest.mark.slow
def test_capture_with_a_noisy_late_camera():
    """The same capture seen by a 25 Hz camera, 60 ms late, 0.5 mm / 0.1° noise."""
    r = run_capture(NOISY_CAMERA, NOISY_CAMERA_PARAMETERS)
    assert r.captured
    assert r.relative_rate_after < math.radians(0.1)
    assert r.linear_drift / r.linear_momentum < MOMENTUM_TOLERANCE
    assert r.angular_drift / r.angular_momentum < MOMENTUM_TOLERANCE
    assert r.max_torque_ratio <= 1.0
