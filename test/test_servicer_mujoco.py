"""The capture's MuJoCo world (blocks/servicer/mujoco_world) against the Pinocchio orbit
reference: same mass, COM and momentum for a mapped state, momentum conserved under internal
joint torques, same base motion for the same torques; figures in docs/servicer.md."""

import math

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from oossim_ros.blocks.servicer.impedance import FingerServo
from oossim_ros.blocks.servicer.lwr_description import LwrDescription
from oossim_ros.blocks.servicer.capture import (CaptureParameters, CaptureScenario,
                                                start_state)
from oossim_ros.blocks.servicer.mujoco_capture import (MUJOCO_PARAMETERS, base_pose_difference,
                                                       run_mujoco_capture,
                                                       run_pinocchio_capture, slip)
from oossim_ros.blocks.servicer.mujoco_world import MujocoWorld, momentum_by_bodies
from oossim_ros.blocks.servicer.orbit import OrbitModel, OrbitSimulator, placement

Q_ARM = np.array([0.0, 0.7, 0.0, 1.7, 0.0, 1.0, 0.0])
S_FINGERS = np.array([0.02, 0.02])
AGREEMENT = 1e-9                   # relative, the two models on one state
CONSERVATION = 1e-10               # relative drift of p and L_G over 5 s, RK4 at 1 ms
SAME_POSE_MM, SAME_POSE_DEG = 1e-5, 1e-6   # MuJoCo vs Pinocchio base poses after 2 s
# constant arm torques (N·m): joints up to ~3 rad/s within 5 s
TAU_ARM = np.array([0.1, 0.1, 0.04, 0.04, 0.01, 0.004, 0.001])


@pytest.fixture(scope='module')
def orbit():
    return OrbitModel()


@pytest.fixture(scope='module')
def world(orbit):
    return MujocoWorld(orbit, joint_limits=False)


def initial_state(orbit):
    q = orbit.configuration(placement((0.1, 0.2, -0.1), (0.1, 0.2, 0.3)), Q_ARM, S_FINGERS,
                            placement((2.5, 0.1, 0.05), (0.3, -0.2, 0.1)))
    v = orbit.velocity(q, bus_twist=[0.01, -0.005, 0.002, 0.003, -0.002, 0.004],
                       arm_dq=np.array([0.05, -0.03, 0.02, 0.04, -0.05, 0.03, 0.1]),
                       client_twist=[0.0, 0.001, 0.0, 0.02, 0.03, 0.01])
    return q, v


def rel(a, b) -> float:
    return float(np.linalg.norm(np.asarray(a) - np.asarray(b)) / np.linalg.norm(b))


def test_model_built_from_the_description(orbit, world):
    m, arm = world.model, orbit.arm
    assert (m.nq, m.nv, m.nu) == (orbit.model.nq, orbit.model.nv, 9)
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    assert m.opt.timestep == 1e-3 and np.all(m.opt.gravity == 0)
    np.testing.assert_array_equal(m.actuator_ctrlrange[world.actuators[:7], 1], arm.torque_limit)
    np.testing.assert_array_equal(m.actuator_ctrlrange[world.actuators[7:], 1],
                                  [arm.gripper.force] * 2)
    assert np.all(m.dof_armature == 0) and np.all(m.dof_damping == 0)
    assert m.ngeom == 3 and m.neq == 1 and not m.eq_active0.any() and not m.jnt_limited.any()
    assert MujocoWorld(orbit, grasp=None).model.ngeom == 0
    limited = MujocoWorld(orbit).model
    assert limited.jnt_limited.sum() == 9
    ids = [limited.joint(n).id for n in arm.joint_names]
    np.testing.assert_array_equal(limited.jnt_range[ids, 1], arm.upper)
    other = MujocoWorld(OrbitModel(client_mass=50.0), timestep=5e-4, integrator='implicitfast')
    assert other.total_mass == pytest.approx(300 + LwrDescription().mass + 50)
    assert other.model.opt.timestep == 5e-4


def test_same_mass_com_momentum_for_a_mapped_state(orbit, world):
    """(1) a random state mapped Pinocchio → MuJoCo (and back): same total mass, system COM,
    p and L_G (and kinetic energy and gripper / handle poses) to 1e-9 relative."""
    rng = np.random.default_rng(7)
    data = orbit.model.createData()
    assert world.total_mass == pytest.approx(orbit.total_mass, rel=1e-12)
    for _ in range(5):
        q = pin.randomConfiguration(orbit.model, -2 * np.ones(orbit.model.nq),
                                    2 * np.ones(orbit.model.nq))
        v = rng.normal(size=orbit.model.nv)
        world.set_state(q, v)
        q2, v2 = world.state()
        assert np.abs(pin.difference(orbit.model, q, q2)).max() < 1e-14
        np.testing.assert_allclose(v2, v, atol=1e-14)
        ref = orbit.momentum(data, q, v)
        for mj in (world.momentum(), momentum_by_bodies(world.model, world.data)):
            assert rel(mj.com, ref.com) < AGREEMENT
            assert rel(mj.linear, ref.linear) < AGREEMENT
            assert rel(mj.angular, ref.angular) < AGREEMENT
        assert world.data.energy[1] == pytest.approx(orbit.kinetic_energy(data, q, v),
                                                     rel=AGREEMENT)
        pin.framesForwardKinematics(orbit.model, data, q)
        for site, frame in ((world.tcp_site, orbit.tcp_frame),
                            (world.handle_site, orbit.handle_frame)):
            np.testing.assert_allclose(world.data.site_xpos[site], data.oMf[frame].translation,
                                       atol=1e-12)
            np.testing.assert_allclose(world.data.site_xmat[site].reshape(3, 3),
                                       data.oMf[frame].rotation, atol=1e-12)


def run_free(world, q, v, seconds, arm_torque):
    """MuJoCo free tumbling, arm torques ``arm_torque(t)``, fingers held at S_FINGERS by
    their PD (internal too); the applied torques and the largest momentum drift."""
    world.set_state(q, v)
    m0 = world.momentum()
    servo = FingerServo()
    dt = world.model.opt.timestep
    taus, dp, dl, qd = [], 0.0, 0.0, 0.0
    for k in range(int(round(seconds / dt))):
        d = world.data
        f = servo.force(d.qpos[world.finger_qpos], d.qvel[world.finger_qvel], S_FINGERS)
        tau = np.concatenate([arm_torque(k * dt), f])
        taus.append(tau)
        world.step(tau)
        m = world.momentum()
        dp = max(dp, rel(m.linear, m0.linear) * np.linalg.norm(m0.linear))
        dl = max(dl, rel(m.angular, m0.angular) * np.linalg.norm(m0.angular))
        qd = max(qd, float(np.abs(world.data.qvel[world.arm_qvel]).max()))
    return (np.array(taus), dp / np.linalg.norm(m0.linear), dl / np.linalg.norm(m0.angular),
            qd)


def test_free_tumbling_conserves_momentum(orbit, world):
    """(2) 5 s free, constant arm torques: p and L_G conserved (RK4 at 1 ms)."""
    q, v = initial_state(orbit)
    _, dp, dl, qd = run_free(world, q, v, 5.0, lambda t: TAU_ARM)
    print(f'\nMuJoCo RK4 1 ms, 5 s: drift p {dp:.2e}, L_G {dl:.2e} (relative), '
          f'max |q̇| {qd:.2f} rad/s')
    assert qd > 1.0                                  # the arm really moves
    assert dp < CONSERVATION and dl < CONSERVATION


def test_same_torques_same_base_poses(orbit, world):
    """(3) the torque sequence of a MuJoCo run replayed in the Pinocchio orbit simulator
    (RK4, 1 ms, zero-order hold): bus and client poses agree after 2 s."""
    q, v = initial_state(orbit)
    w = 2 * math.pi * np.array([0.5, 0.7, 0.9, 1.1, 1.3, 1.7, 2.3])

    def arm_torque(t):
        return TAU_ARM * 10 * np.sin(w * t + 0.3)

    taus, _, _, _ = run_free(world, q, v, 2.0, arm_torque)
    sim = OrbitSimulator(orbit, q, v, dt=1e-3)
    for tau in taus:
        sim.step(tau)
    qm, vm = world.state()
    errors = []
    for pose in (orbit.bus_pose, orbit.client_pose):
        a, b = pose(qm), pose(sim.q)
        errors.append((1e3 * np.linalg.norm(a.translation - b.translation),
                       math.degrees(np.linalg.norm(pin.log3(a.rotation.T @ b.rotation)))))
    arm_err = float(np.abs(qm[orbit.arm_q] - sim.q[orbit.arm_q]).max())
    moved = np.linalg.norm(orbit.bus_pose(qm).translation - orbit.bus_pose(q).translation)
    print(f'\n2 s, same torques: bus {errors[0][0]:.2e} mm {errors[0][1]:.2e}°, client '
          f'{errors[1][0]:.2e} mm {errors[1][1]:.2e}°, arm joints {arm_err:.2e} rad; '
          f'bus moved {1e3 * moved:.1f} mm')
    for mm, deg in errors:
        assert mm < SAME_POSE_MM and deg < SAME_POSE_DEG
    assert arm_err < 1e-9


# --- the grasp and the capture in MuJoCo ----------------------------------------------------
WELD_CONSERVATION = 1e-5           # relative drift of p, L_G, 2 s welded tumbling
CAPTURE_RATE = math.radians(0.1)   # rad/s, relative rate at capture + 5 s
CAPTURE_CONSERVATION = 1e-6        # relative drift of p, L_G through the capture (weld)
SLIP_MM, SLIP_DEG = 0.01, 0.1      # max weld slip over 5 s after capture
BEFORE_CAPTURE_MM = 1e-6           # bus pose MuJoCo vs Pinocchio until the grasp


def test_weld_closes_at_the_current_pose_and_conserves_momentum(orbit):
    """The weld activated with the handle at the gripper (arm at rest, client tumbling at
    2 °/s): zero residual at closure, p and L_G conserved through the jolt (internal)."""
    world = MujocoWorld(orbit, joint_limits=False)
    q0, v0, _ = start_state(orbit, CaptureScenario(), CaptureParameters())
    q0[orbit.arm_q] = CaptureScenario().q_grasp
    world.set_state(q0, v0)
    world.close_weld()
    assert world.welded and np.abs(world.weld_residual()).max() < 1e-12
    p0, r0 = world.handle_in_tcp()
    m0 = world.momentum()
    for _ in range(2000):
        world.step(np.zeros(9))
    m = world.momentum()
    assert rel(m.linear, m0.linear) < WELD_CONSERVATION
    assert rel(m.angular, m0.angular) < WELD_CONSERVATION
    p, r = world.handle_in_tcp()
    assert np.linalg.norm(p - p0) < 1e-5                 # m
    world.open_weld()
    assert not world.welded


@pytest.fixture(scope='module')
def captures():
    """The ideal-camera capture (CaptureScenario(), ~21 k steps, ~15 s each) in Pinocchio
    and in MuJoCo with the weld grasp, both with MUJOCO_PARAMETERS."""
    return run_pinocchio_capture(), run_mujoco_capture(grasp='weld')


@pytest.mark.slow
def test_mujoco_capture_with_the_weld(captures):
    (ref, ref_sim), (res, sim) = captures
    s = slip(sim, 5.0)
    d = base_pose_difference(sim, ref_sim)
    before = d[d[:, 0] <= res.capture_time]
    print(f'\nMuJoCo weld capture at {res.capture_time:.3f} s (Pinocchio {ref.capture_time:.3f}); '
          f'rel. rate +5 s {math.degrees(res.relative_rate_after):.1e} °/s; drift p '
          f'{res.linear_drift / res.linear_momentum:.1e}, L_G '
          f'{res.angular_drift / res.angular_momentum:.1e}; slip {s.max_mm:.4f} mm '
          f'{s.max_deg:.4f}°; bus pose diff before capture {before[:, 1].max():.1e} mm, '
          f'whole run {d[:, 1].max():.2e} mm {d[:, 2].max():.2e}°')
    assert res.captured and ref.captured
    assert res.capture_time == pytest.approx(ref.capture_time, abs=2e-3)
    assert res.relative_rate_after < CAPTURE_RATE
    assert res.linear_drift / res.linear_momentum < CAPTURE_CONSERVATION
    assert res.angular_drift / res.angular_momentum < CAPTURE_CONSERVATION
    assert s.max_mm < SLIP_MM and s.max_deg < SLIP_DEG
    assert before[:, 1].max() < BEFORE_CAPTURE_MM
    assert MUJOCO_PARAMETERS.relative_damping == (200.0, 20.0)
