"""The servicer's articulated-payload FT compensation (blocks/ft_sensor/arm_payload.py):
closed forms (weight, COM moment) and MuJoCo's own force / torque sensors at the mount."""

import math

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from oossim_ros.blocks import rotation
from oossim_ros.blocks.ft_sensor.arm_payload import ArmPayload
from oossim_ros.blocks.robot.arm.description import GRAVITY, rpy_matrix
from oossim_ros.blocks.servicer.lwr_description import BASE_LINK, LwrDescription
from oossim_ros.blocks.servicer.mujoco_world import BUS_BODY, mjcf
from oossim_ros.blocks.servicer.orbit import SERVICER_ROOT, OrbitModel

MOUNT = ((0.02, -0.03, 0.05), (0.1, -0.2, 0.3))     # base in the sensor frame (xyz, rpy)
Q_BENT = np.array([0.3, 0.7, -0.2, -1.0, 0.4, 0.8, 0.1])
FINGERS = np.array([0.02, 0.03])
G = np.array(GRAVITY)


def rel(a, b):
    return float(np.linalg.norm(np.asarray(a) - np.asarray(b)) / np.linalg.norm(b))


def test_upright_weight():
    p = ArmPayload()
    m = LwrDescription().mass
    assert p.mass == pytest.approx(m, rel=1e-12)
    w = p.gravity_wrench(np.zeros(7))
    np.testing.assert_allclose(w[:3], m * G, atol=1e-9)
    assert abs(w[5]) < 1e-9                                  # no torque about the arm axis
    np.testing.assert_allclose(w[3:], np.cross(p.com(np.zeros(7)), w[:3]), atol=1e-9)


def test_bent_com_moment_and_attitude():
    p = ArmPayload(sensor_to_base=MOUNT)
    R_ws = rpy_matrix((0.4, -0.3, 1.2))
    q = np.concatenate((Q_BENT, FINGERS))
    w = p.gravity_wrench(q, R_ws)
    f = p.mass * R_ws.T @ G
    np.testing.assert_allclose(w[:3], f, atol=1e-9)
    np.testing.assert_allclose(w[3:], np.cross(p.com(q), f), atol=1e-9)
    np.testing.assert_allclose(p.compensate(w, q, R_ws), np.zeros(6), atol=1e-12)
    # static, the full reaction is the weight alone
    np.testing.assert_allclose(p.reaction_wrench(q, np.zeros(9), np.zeros(9), R_ws=R_ws), w,
                               atol=1e-12)


def mujoco_arm(sensor_free: bool, R_ws=np.eye(3)):
    """``mujoco_world.mjcf`` with the bus as the sensor body (bus frame = sensor frame, the
    arm base at MOUNT), gravity on, a site at the sensor origin on ``lwr_link_0`` (the
    child) with ``force`` / ``torque`` sensors. ``sensor_free``: the bus keeps its free
    joint (the sensor's motion prescribed); else it is fixed at attitude R_ws."""
    orbit = OrbitModel(arm_mount=pin.SE3(rpy_matrix(MOUNT[1]), np.array(MOUNT[0])))
    spec = mujoco.MjSpec.from_string(mjcf(orbit, joint_limits=False, grasp=None))
    spec.option.gravity = G
    bus = spec.body(BUS_BODY)
    if not sensor_free:
        spec.delete(spec.joint(SERVICER_ROOT))
        bus.quat = rotation.from_matrix(R_ws)
    inv = orbit.arm_mount.inverse()                          # sensor frame in the base
    spec.body(BASE_LINK).add_site(name='ft', pos=inv.translation,
                                  quat=rotation.from_matrix(inv.rotation))
    spec.add_sensor(name='f', type=mujoco.mjtSensor.mjSENS_FORCE,
                    objtype=mujoco.mjtObj.mjOBJ_SITE, objname='ft')
    spec.add_sensor(name='t', type=mujoco.mjtSensor.mjSENS_TORQUE,
                    objtype=mujoco.mjtObj.mjOBJ_SITE, objname='ft')
    model = spec.compile()
    return model, mujoco.MjData(model)


def mujoco_reading(model, data, qpos, qvel, qacc):
    """The sensors in the prescribed motion: mj_inverse's generalized forces applied, then
    mj_forward (which must reproduce qacc). MuJoCo's force / torque sensor: the wrench the
    parent (the sensor) exerts on the child subtree (the arm), site axes, torque about the
    site; the arm's wrench on the sensor is its opposite."""
    data.qpos[:], data.qvel[:], data.qacc[:] = qpos, qvel, qacc
    mujoco.mj_inverse(model, data)
    data.qfrc_applied[:] = data.qfrc_inverse
    mujoco.mj_forward(model, data)
    assert np.max(np.abs(data.qacc - qacc)) < 1e-8
    return -np.concatenate((data.sensor('f').data, data.sensor('t').data))


def arm_state(model, q, qd, qdd):
    qpos, qvel, qacc = model.qpos0.copy(), np.zeros(model.nv), np.zeros(model.nv)
    n = model.njnt
    for k, name in enumerate(LwrDescription().joint_names + LwrDescription().finger_names):
        j = model.joint(name)
        assert j.id < n
        qpos[j.qposadr[0]], qvel[j.dofadr[0]], qacc[j.dofadr[0]] = q[k], qd[k], qdd[k]
    return qpos, qvel, qacc


def test_against_mujoco_static_and_moving():
    p = ArmPayload(sensor_to_base=MOUNT)
    R_ws = rpy_matrix((0.4, -0.3, 1.2))
    model, data = mujoco_arm(False, R_ws)
    q = np.concatenate((Q_BENT, FINGERS))
    qd = np.array([0.5, -0.8, 1.1, 0.6, -1.3, 0.9, 1.5, 0.05, -0.04])
    qdd = np.array([2.0, -1.5, 3.0, -2.5, 4.0, -3.5, 5.0, 0.3, -0.2])
    zero = np.zeros(9)
    static = mujoco_reading(model, data, *arm_state(model, q, zero, zero))
    e_static = rel(p.gravity_wrench(q, R_ws), static)
    moving = mujoco_reading(model, data, *arm_state(model, q, qd, qdd))
    e_moving = rel(p.reaction_wrench(q, qd, qdd, R_ws=R_ws), moving)
    print(f'static rel {e_static:.2e}, moving rel {e_moving:.2e}, '
          f'|inertial| {np.linalg.norm(moving - static):.3g}')
    assert e_static < 1e-6 and e_moving < 1e-6
    assert np.linalg.norm(moving - static) > 1.0            # the motion matters
    # compensation leaves exactly the inertial reaction
    np.testing.assert_allclose(p.compensate(moving, q, R_ws), moving - static, atol=1e-6)


def test_against_mujoco_moving_sensor():
    """The sensor (bus) on its free joint, prescribed v_S, ω, a_S, α: reaction_wrench's
    conversion of the sensor motion to the Pinocchio root."""
    p = ArmPayload(sensor_to_base=MOUNT)
    model, data = mujoco_arm(True)
    q = np.concatenate((Q_BENT, FINGERS))
    qd = np.array([0.5, -0.8, 1.1, 0.6, -1.3, 0.9, 1.5, 0.05, -0.04])
    qdd = np.array([2.0, -1.5, 3.0, -2.5, 4.0, -3.5, 5.0, 0.3, -0.2])
    qpos, qvel, qacc = arm_state(model, q, qd, qdd)
    R_ws = rpy_matrix((0.4, -0.3, 1.2))
    j = model.joint(SERVICER_ROOT)
    a, b = j.qposadr[0], j.dofadr[0]
    v_S, w_b = np.array([0.3, -0.2, 0.1]), np.array([0.4, -0.6, 0.9])
    a_S, al_b = np.array([1.5, -2.0, 0.7]), np.array([-1.2, 2.1, 0.8])
    qpos[a:a + 3], qpos[a + 3:a + 7] = (1.0, 2.0, 3.0), rotation.from_matrix(R_ws)
    qvel[b:b + 6] = np.concatenate((v_S, w_b))               # MuJoCo: v world, ω body
    qacc[b:b + 6] = np.concatenate((a_S, al_b))
    reading = mujoco_reading(model, data, qpos, qvel, qacc)
    ours = p.reaction_wrench(q, qd, qdd, np.concatenate((v_S, R_ws @ w_b)),
                             np.concatenate((a_S, R_ws @ al_b)), R_ws)
    e = rel(ours, reading)
    print(f'moving sensor rel {e:.2e}')
    assert e < 1e-6
