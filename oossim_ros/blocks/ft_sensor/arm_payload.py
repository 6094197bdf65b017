"""FT compensation of an articulated payload: the servicer's LWR arm on its FT sensor. Pure.

The sensor S carries the arm (+ gripper) and measures, in its own axes with the torque
about its origin, the wrench the arm exerts on it:
    F_s = F_arm(q, q̇, q̈; v_S, a_S) + F_g(q)
(F_arm: inertial reaction, real, it stays; F_g: the arm's weight at configuration q).
The model: the arm rooted at S by a free-flyer whose placement is the identity, so that
Pinocchio's world is the sensor frame at the instant; gravity there g_s = R_wsᵀ·g.
RNEA gives the root joint's wrench τ_root (the wrench S applies to the arm, S axes,
about S); the arm's wrench on the sensor is its opposite:
    F_g(q) = −τ_root(q, v = 0, a = 0; g_s)        (= root acceleration −g_s)
    F_s    = −τ_root(q, [ν_S; q̇], [α_S; q̈]; g_s)
with ν_S = (R_wsᵀ·v_S, R_wsᵀ·ω) and the spatial acceleration
α_S = (R_wsᵀ·a_S − ω_s × v_s, R_wsᵀ·α) from the sensor's twist [v_S; ω] and classical
acceleration [a_S; α] (world axes, as ``compensation.FtCompensation``).
``compensate`` removes F_g only (why and figures: docs/servicer.md#servicer-ft-compensation).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from oossim_ros.blocks.robot.arm.description import GRAVITY, rpy_matrix
from oossim_ros.blocks.servicer.lwr_description import BASE_LINK, LwrDescription

SENSOR_LINK = 'ft_sensor'


def _nums(v) -> str:
    return ' '.join(repr(float(x)) for x in np.asarray(v, float).reshape(-1))


class ArmPayload:
    """The arm + gripper of ``description`` mounted on the sensor: ``sensor_to_base`` =
    (xyz, rpy) of ``BASE_LINK`` in the sensor frame. Joint vectors: the 7 arm joints,
    optionally followed by the 2 finger half-openings (0 if absent)."""

    def __init__(self, description: LwrDescription = LwrDescription(),
                 sensor_to_base=((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))):
        self.description = description
        xyz, rpy = (np.asarray(a, float) for a in sensor_to_base)
        self.sensor_to_base = pin.SE3(rpy_matrix(rpy), xyz)
        self.model = pin.buildModelFromXML(self.urdf(xyz, rpy), pin.JointModelFreeFlyer())
        self.data = self.model.createData()
        self.mass = float(sum(i.mass for i in self.model.inertias))
        names = description.joint_names + description.finger_names
        ids = [self.model.getJointId(n) for n in names]
        self._iq = np.array([self.model.idx_qs[i] for i in ids])
        self._iv = np.array([self.model.idx_vs[i] for i in ids])

    def urdf(self, xyz, rpy) -> str:
        """Massless ``ft_sensor`` link, the arm fixed on it at (xyz, rpy)."""
        return '\n'.join([
            '<?xml version="1.0"?>', '<robot name="arm_on_ft_sensor">',
            f'  <link name="{SENSOR_LINK}"/>',
            f'  <joint name="sensor-arm" type="fixed"><parent link="{SENSOR_LINK}"/>'
            f'<child link="{BASE_LINK}"/><origin xyz="{_nums(xyz)}" rpy="{_nums(rpy)}"/>'
            '</joint>',
            *self.description.urdf_elements(), '</robot>']) + '\n'

    def _joints(self, x, base) -> np.ndarray:
        out = base.copy()
        x = np.asarray(x, float)
        idx = self._iq if base.shape[0] == self.model.nq else self._iv
        out[idx[:x.shape[0]]] = x
        return out

    def configuration(self, q) -> np.ndarray:
        """Pinocchio q: root at the identity, the joints ``q``."""
        return self._joints(q, pin.neutral(self.model))

    def _root_wrench(self, q, v, a, R_ws, g_world) -> np.ndarray:
        g_s = np.asarray(R_ws, float).T @ np.asarray(g_world, float)
        self.model.gravity = pin.Motion(g_s, np.zeros(3))
        tau = pin.rnea(self.model, self.data, self.configuration(q), v, a)
        return -np.asarray(tau[:6])

    def joint_gravity(self, q, R_ws=np.eye(3), g_world=GRAVITY) -> np.ndarray:
        """g(q): the joint torques / finger forces that hold the arm still against gravity
        (the sensor at rest with axes R_ws), order of ``q``'s joints."""
        self.model.gravity = pin.Motion(np.asarray(R_ws, float).T @ np.asarray(g_world, float),
                                        np.zeros(3))
        zero = np.zeros(self.model.nv)
        tau = pin.rnea(self.model, self.data, self.configuration(q), zero, zero)
        return np.asarray(tau)[self._iv[:np.asarray(q).shape[0]]]

    def gravity_wrench(self, q, R_ws=np.eye(3), g_world=GRAVITY) -> np.ndarray:
        """F_g(q) = [f; τ]: the arm's weight on the sensor (sensor axes, τ about S)."""
        zero = np.zeros(self.model.nv)
        return self._root_wrench(q, zero, zero, R_ws, g_world)

    def reaction_wrench(self, q, v, a, sensor_twist=np.zeros(6), sensor_accel=np.zeros(6),
                        R_ws=np.eye(3), g_world=GRAVITY) -> np.ndarray:
        """F_s = F_arm + F_g: the full wrench on the sensor with joint rates ``v`` (q̇) and
        accelerations ``a`` (q̈), the sensor moving with ``sensor_twist`` [v_S; ω] and
        ``sensor_accel`` [a_S; α] (world axes, a_S the classical acceleration of S)."""
        R = np.asarray(R_ws, float)
        tw, ac = np.asarray(sensor_twist, float), np.asarray(sensor_accel, float)
        v_s, w_s = R.T @ tw[:3], R.T @ tw[3:]
        root_v = np.concatenate((v_s, w_s))
        root_a = np.concatenate((R.T @ ac[:3] - np.cross(w_s, v_s), R.T @ ac[3:]))
        zero = np.zeros(self.model.nv)
        vv = self._joints(v, zero)
        aa = self._joints(a, zero)
        vv[:6], aa[:6] = root_v, root_a
        return self._root_wrench(q, vv, aa, R, g_world)

    def compensate(self, measured, q, R_ws=np.eye(3), g_world=GRAVITY) -> np.ndarray:
        """F_s − F_g(q): the measured wrench without the arm's weight (inertial part kept)."""
        return np.asarray(measured, float) - self.gravity_wrench(q, R_ws, g_world)

    def com(self, q) -> np.ndarray:
        """The arm's COM in the sensor frame (m)."""
        return np.asarray(pin.centerOfMass(self.model, self.data, self.configuration(q)))
