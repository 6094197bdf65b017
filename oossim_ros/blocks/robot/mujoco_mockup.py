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
        m, d = self.model, self.data
        com = d.xipos[self._body]
        total, buf = np.zeros(6), np.zeros(6)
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
            frame = c.frame.reshape(3, 3)
            f = sign * (frame.T @ buf[:3])
            total[:3] += f
            total[3:] += rotation.cross(c.pos - com, f) + sign * (frame.T @ buf[3:])
        return total

    def contact_penetration(self) -> tuple[float, int]:
        """Mean penetration (m) of the active mock-up contacts and their number."""
        d = self.data
        depth = [-d.contact[i].dist for i in range(d.ncon) if d.contact[i].efc_address >= 0]
        return (float(np.mean(depth)) if depth else 0.0), len(depth)
