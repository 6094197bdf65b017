"""MuJoCo read-out of the mock-up and its wall contact, shared by the MuJoCo plants.

Pure module (numpy + mujoco, no ROS). The model has a body ``mockup`` with the box geom
``mockup_box`` and the site ``ft_sensor`` (sensors ``ft_force``, ``ft_torque``) at S, and
a plane geom ``wall``; the mixin works on ``self.model`` / ``self.data``.

Contact calibration: MuJoCo's ``solref = (-k_s, -b_s)`` is mass-normalised, so
k_s = (K/4)(1-d)Â and b_s = (B/4)(1-d)Â (d: solimp, Â: ``efc_diagA``) give each of the 4
corner contacts of a face-on box K/4 [N/m] and B/4 [N·s/m]: face-on total K, B; the
spurious added mass is 4·d/((1-d)·Â) (derivation: docs/physics.md#mujoco-contact-calibration).
Sign: MuJoCo's force/torque sensors report the wrench of the parent (flange) on the child
(mock-up) in the site frame; ``flange_wrench`` is its negative. ``mj_contactForce`` gives
the force of geom1 on geom2.
"""

from __future__ import annotations

import mujoco
import numpy as np

from oossim_ros.blocks import rotation
from oossim_ros.blocks.robot.plant import PlantOutputs

_SITE = mujoco.mjtObj.mjOBJ_SITE

FACE_CONTACTS = 4          # corner contacts of a face-on box against the plane


def solref_scale(model: mujoco.MjModel, body: int, impedance: float) -> float:
    """Direct solref per unit of wall stiffness/damping (N/m, N·s/m) for the ``body`` box."""
    a_hat = float(model.body_invweight0[body, 0])
    return (1.0 - impedance) * a_hat / FACE_CONTACTS


class MujocoMockup:
    """Outputs of the mock-up (sensor frame S, FT sensor, contacts) and the wall setting."""

    model: mujoco.MjModel
    data: mujoco.MjData

    def _bind_mockup(self, impedance: float) -> None:
        """Look up the mock-up's ids; ``impedance`` is the constant solimp d of the wall."""
        m = self.model
        self._body = m.body('mockup').id
        self._geom = m.geom('mockup_box').id
        self._wall = m.geom('wall').id
        self._site = m.site('ft_sensor').id
        self._adr_f = int(m.sensor_adr[m.sensor('ft_force').id])
        self._adr_t = int(m.sensor_adr[m.sensor('ft_torque').id])
        self._solref_scale = solref_scale(m, self._body, impedance)
        self._six, self._quat, self._cf = np.empty(6), np.empty(4), np.empty(6)

    def outputs(self) -> PlantOutputs:
        """Every output of the present state in one pass, as floats."""
        m, d, six, site = self.model, self.data, self._six, self._site
        mat = d.site_xmat[site]
        mujoco.mju_mat2Quat(self._quat, mat)
        quat = self._quat.tolist()
        if quat[0] < 0:
            quat = [-x for x in quat]
        mujoco.mj_objectVelocity(m, d, _SITE, site, six, 0)
        w0, w1, w2, v0, v1, v2 = six.tolist()
        mujoco.mj_objectAcceleration(m, d, _SITE, site, six, 0)
        al0, al1, al2, a0, a1, a2 = six.tolist()
        g0, g1, g2 = m.opt.gravity.tolist()
        s = d.sensordata
        f, t = self._adr_f, self._adr_t
        fx, fy, fz = s[f:f + 3].tolist()
        tx, ty, tz = s[t:t + 3].tolist()
        return PlantOutputs(d.site_xpos[site].tolist(), quat, mat.tolist(),
                            [v0, v1, v2, w0, w1, w2], [a0 + g0, a1 + g1, a2 + g2, al0, al1, al2],
                            [-fx, -fy, -fz, -tx, -ty, -tz], self.contact_wrench_list(),
                            d.qpos.tolist(), d.qvel.tolist())

    def set_contact(self, stiffness: float, damping: float) -> None:
        """Wall and box solref for face-on total stiffness (N/m) and damping (N·s/m)."""
        solref = (-stiffness * self._solref_scale, -damping * self._solref_scale)
        self.model.geom_solref[self._wall] = solref
        self.model.geom_solref[self._geom] = solref

    def sensor_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """S in world: position (3,), rotation matrix (3, 3)."""
        d = self.data
        return d.site_xpos[self._site].copy(), d.site_xmat[self._site].reshape(3, 3).copy()

    def tcp_twist(self) -> np.ndarray:
        out = np.empty(6)
        mujoco.mj_objectVelocity(self.model, self.data, mujoco.mjtObj.mjOBJ_SITE, self._site,
                                 out, 0)
        return np.concatenate((out[3:], out[:3]))

    def tcp_acceleration(self) -> np.ndarray:
        """[a_S; α] of S (world axes) at the instant of flange_wrench(), gravity excluded
        (what an ideal IMU on the flange minus g reports)."""
        out = np.empty(6)
        mujoco.mj_objectAcceleration(self.model, self.data, mujoco.mjtObj.mjOBJ_SITE,
                                     self._site, out, 0)
        return np.concatenate((out[3:] + self.model.opt.gravity, out[:3]))

    def flange_wrench(self) -> np.ndarray:
        s = self.data.sensordata        # parent (flange) on the mock-up; we report the reverse
        return -np.concatenate((s[self._adr_f:self._adr_f + 3], s[self._adr_t:self._adr_t + 3]))

    def mockup_com_world(self) -> np.ndarray:
        return self.data.xipos[self._body].copy()

    def contact_wrench_world(self) -> np.ndarray:
        return np.array(self.contact_wrench_list())

    def contact_wrench_list(self) -> list[float]:
        """Total contact wrench on the mock-up (world axes, torque about its COM)."""
        m, d, buf = self.model, self.data, self._cf
        fx = fy = fz = tx = ty = tz = 0.0
        if d.ncon:
            cx, cy, cz = d.xipos[self._body].tolist()
        for i in range(d.ncon):
            c = d.contact[i]
            if c.efc_address < 0:
                continue
            if c.geom2 == self._geom:
                sign = 1.0                 # mj_contactForce: force of geom1 on geom2
            elif c.geom1 == self._geom:
                sign = -1.0
            else:
                continue
            mujoco.mj_contactForce(m, d, i, buf)
            n0, n1, n2, s0, s1, s2, u0, u1, u2 = c.frame.tolist()   # rows: normal, tangents
            b0, b1, b2, b3, b4, b5 = buf.tolist()
            f0 = sign * (n0 * b0 + s0 * b1 + u0 * b2)          # frameᵀ·f (contact -> world)
            f1 = sign * (n1 * b0 + s1 * b1 + u1 * b2)
            f2 = sign * (n2 * b0 + s2 * b1 + u2 * b2)
            px, py, pz = c.pos.tolist()
            rx, ry, rz = px - cx, py - cy, pz - cz
            fx, fy, fz = fx + f0, fy + f1, fz + f2
            tx += ry * f2 - rz * f1 + sign * (n0 * b3 + s0 * b4 + u0 * b5)
            ty += rz * f0 - rx * f2 + sign * (n1 * b3 + s1 * b4 + u1 * b5)
            tz += rx * f1 - ry * f0 + sign * (n2 * b3 + s2 * b4 + u2 * b5)
        return [fx, fy, fz, tx, ty, tz]

    def contact_penetration(self) -> tuple[float, int]:
        """Mean penetration (m) of the active mock-up contacts and their number."""
        d = self.data
        depth = [-d.contact[i].dist for i in range(d.ncon) if d.contact[i].efc_address >= 0]
        return (float(np.mean(depth)) if depth else 0.0), len(depth)
