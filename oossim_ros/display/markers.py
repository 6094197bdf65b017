"""The hall's markers of one step, from the bag's records: what a viewer draws in ``world``.

Pure (numpy + mujoco). ``HallView(p)`` holds the plant's MuJoCo model (``robots.display_plant``:
built from robot_plant's parameters ``p``, never stepped) and what each robot's records
fill. ``frame(values)`` takes one step's records (``inputs``: the fields of each topic, by
topic name) and returns the shapes of that step:

* the robots (``scene.Scene``): the joints from ``robot/record`` (and, for the capture,
  ``servicer/robot/record`` and ``servicer/arm/state``) set into the model, then
  ``mj_kinematics``: every shape is at the pose MuJoCo has for it at these joints, which
  are the plant's of that step (so the same as the plant's bodies and geoms then);
* per chain the simulated satellite where it should be (``satellite/pose``, the chain's
  base frame; translucent): the client's mock-up box around its COM, the servicer's bus as
  a sphere at its COM, each with its body axes;
* per chain the measured contact wrench (``ft_sensor/wrench``: world axes, torque about
  the COM) as an arrow of its force, 1 cm per N, ending on its line of action nearest the
  robot's mock-up COM (the servicer: its rendered bus COM);
* a text: the time and each TDPA's energy state W + E_d (``tdpa/record``); the capture's
  grasp state (``servicer/arm/state``).
"""

from __future__ import annotations

from typing import Any, Mapping

import mujoco
import numpy as np

from oossim_ros.blocks import rotation
from oossim_ros.display.robots import SERVICER, display_plant, hidden_bodies, mujoco_of, robots
from oossim_ros.display.scene import ARROW, CUBE, SPHERE, TEXT, Scene, Shape
from oossim_ros.wire import topics as t

FORCE_SCALE = 0.01                 # m of arrow per N
FORCE_MIN = 1.0                    # N: below, the arrow starts at the COM (no line of action)
GHOST = (0.2, 0.85, 0.35, 0.3)     # the satellite where it should be
BUS_GHOST = (0.25, 0.55, 1.0, 0.3)
FORCE = (0.9, 0.1, 0.1, 1.0)
AXES = ((0.9, 0.1, 0.1, 0.8), (0.1, 0.8, 0.1, 0.8), (0.1, 0.3, 0.95, 0.8))
AXIS_LENGTH = 0.25                 # m
TEXT_COLOR = (1.0, 1.0, 1.0, 1.0)
TEXT_HEIGHT = 0.07                 # m


def _field(type_name: str, name: str) -> int:
    return t.LAYOUTS[type_name].index(name)


POSE = [_field(t.SAT_POSE.type, n) for n in ('x', 'y', 'z', 'qw', 'qx', 'qy', 'qz')]
W, E_D, W_E = (_field(t.TDPA_RECORD.type, n) for n in ('observed', 'dissipated', 'passivity'))
GRASPED = _field(t.ARM_STATE.type, 'grasped')


def _name(ns: str, topic: t.Topic) -> str:
    return t.within(ns, topic).name if ns else topic.name


class HallView:
    """The hall of robot_plant's parameters ``p`` for display (``plant``: the running plant,
    if its MuJoCo model may be used; it is only read)."""

    def __init__(self, p: Mapping[str, Any], plant=None):
        self.p = dict(p)
        self.period_ns = int(round(p['control_period'] * 1e9))
        self.plant = display_plant(self.p, plant)
        self.model, data = mujoco_of(self.plant)
        # a data of its own: the running plant's is never touched
        self.data = mujoco.MjData(self.model)
        self.data.qpos[:] = data.qpos
        mujoco.mj_kinematics(self.model, self.data)
        self.scene = Scene(self.model, hidden=hidden_bodies(self.p))
        self.robots = robots(self.plant, self.p, self.scene)
        self.hall = self.p['plant'] == 'hall'
        m = self.model
        prefix = 'client/' if self.hall else ''
        self._mockup = m.body(prefix + 'mockup').id
        box = m.geom(prefix + 'mockup_box').id
        # the box around the COM, in the mock-up (= satellite body) frame
        self._box = (m.geom_pos[box] - m.body_ipos[self._mockup], m.geom_quat[box].copy(),
                     tuple(map(float, 2 * m.geom_size[box])))
        self.chains = [''] + ([SERVICER] if self.hall else [])
        if self.hall:
            self._bus_site = m.site(SERVICER + '/ft_sensor').id
            self._bus_com = np.asarray(self.p['servicer_bus_com'], float)
        self.inputs = [src for r in self.robots for src, _, _ in r.sources]
        for ns in self.chains:
            self.inputs += [_name(ns, x) for x in (t.SAT_POSE, t.FT_WRENCH, t.TDPA_RECORD)]
        self.inputs = list(dict.fromkeys(self.inputs))

    def set_joints(self, values: Mapping[str, np.ndarray]) -> None:
        """The robots' joints from their records (missing ones: as they were), then the
        kinematics of the model."""
        for r in self.robots:
            for topic, fields, part in r.sources:
                if topic in values:
                    self.data.qpos[r.qpos[part]] = np.asarray(values[topic])[fields]
        mujoco.mj_kinematics(self.model, self.data)

    def frame(self, values: Mapping[str, np.ndarray], stamp_ns: int = 0) -> list[Shape]:
        """The shapes of one step from its records ``values`` (topic name -> fields); a
        missing topic leaves out what it draws (the robots keep their last joints)."""
        self.set_joints(values)
        out = self.scene.shapes(self.data)
        n = len(out)

        def add(ns, kind, pos, quat, scale, color, points=(), text=''):
            nonlocal n
            out.append(Shape(ns, n, kind, tuple(map(float, pos)), tuple(map(float, quat)),
                             tuple(map(float, scale)), color,
                             tuple(tuple(map(float, p)) for p in points), text))
            n += 1

        lines = [f't = {stamp_ns * 1e-9:.3f} s']
        for ns, (p_b, r_b) in zip(self.chains, (r.base for r in self.robots)):
            label = ns or ('client' if self.hall else 'satellite')
            pose = values.get(_name(ns, t.SAT_POSE))
            if pose is not None:
                pose = np.asarray(pose)[POSE]
                com = p_b + r_b @ pose[:3]
                rot = r_b @ rotation.to_matrix(pose[3:])
                if ns:                     # the servicer's bus: a sphere at its COM
                    add(f'{label}/satellite', SPHERE, com, [1, 0, 0, 0], (0.3, 0.3, 0.3),
                        BUS_GHOST)
                else:                      # the client: the mock-up box around its COM
                    off, q_box, size = self._box
                    add(f'{label}/satellite', CUBE, com + rot @ off,
                        rotation.from_matrix(rot @ rotation.to_matrix(q_box)), size, GHOST)
                for axis, color in enumerate(AXES):
                    add(f'{label}/satellite', ARROW, com, [1, 0, 0, 0], (0.015, 0.03, 0.05),
                        color, points=(com, com + AXIS_LENGTH * rot[:, axis]))
            wrench = values.get(_name(ns, t.FT_WRENCH))
            if wrench is not None:
                f, tau = r_b @ np.asarray(wrench)[:3], r_b @ np.asarray(wrench)[3:6]
                centre = self._wrench_centre(ns)
                norm2 = float(f @ f)
                at = centre
                if norm2 >= FORCE_MIN ** 2:           # the point of its line nearest the COM
                    offset = np.cross(f, tau) / norm2
                    at = centre + offset if np.linalg.norm(offset) < 1.0 else centre
                add(f'{label}/wrench', ARROW, at, [1, 0, 0, 0], (0.02, 0.04, 0.05), FORCE,
                    points=(at - FORCE_SCALE * f, at))
                lines.append(f'{label}: |F| = {np.sqrt(norm2):.2f} N')
            rec = values.get(_name(ns, t.TDPA_RECORD))
            if rec is not None:
                rec = np.asarray(rec)
                lines.append(f'{label} TDPA: W + E_d = {rec[W_E]:.3e} J '
                             f'(W {rec[W]:.3e}, E_d {rec[E_D]:.3e})')
        arm = values.get(_name(SERVICER, t.ARM_STATE)) if self.hall else None
        if arm is not None:
            lines.append('grasped' if np.asarray(arm)[GRASPED] > 0.5 else 'not grasped')
        top = self.data.xipos[self._mockup] + np.array([0.0, 0.0, 0.9])
        add('text', TEXT, top, [1, 0, 0, 0], (0.0, 0.0, TEXT_HEIGHT), TEXT_COLOR,
            text='\n'.join(lines))
        return out

    def _wrench_centre(self, ns: str) -> np.ndarray:
        """The robot's point the measured wrench is about: the mock-up COM, or the
        servicer's rendered bus COM (S ∘ servicer_bus_com)."""
        d = self.data
        if not ns:
            return d.xipos[self._mockup].copy()
        return d.site_xpos[self._bus_site] + d.site_xmat[self._bus_site].reshape(3, 3) @ \
            self._bus_com
