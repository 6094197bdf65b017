"""The robots of a plant as a viewer sees them: per robot its namespace, joint names, base
pose in the hall, URDF with visuals, the MuJoCo joints its records fill, and its joint state.

Pure (numpy + mujoco; the plants of ``blocks``). One robot for the plants ``arm`` and
``carrier`` (namespace ''), two for ``hall``: the client's KR-120 ('') and the servicer's
KR-120 carrying the LWR and its gripper ('servicer': one URDF, one ``joint_states`` of
6 + 7 + 2 joints). ``display_plant`` gives the plant a display needs (a MuJoCo model;
never stepped): the running one if it has one, else one built like it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import mujoco
import numpy as np

from oossim_ros.blocks import rotation
from oossim_ros.blocks.robot.arm.description import matrix_rpy, rpy_matrix
from oossim_ros.display import urdf as urdf_text
from oossim_ros.display.scene import Scene
from oossim_ros.wire import topics as t

SERVICER = 'servicer'
CARRIER_LINKS = ('link_x', 'link_y', 'link_z', 'link_yaw', 'link_pitch', 'flange')


def mujoco_of(plant) -> tuple[mujoco.MjModel, mujoco.MjData] | None:
    """The plant's MuJoCo model and data, None if it has none (the Pinocchio arm)."""
    holder = getattr(plant, 'hall', None) or getattr(plant, 'physics', None) or plant
    model = getattr(holder, 'model', None)
    return (model, holder.data) if isinstance(model, mujoco.MjModel) else None


def display_plant(p: dict[str, Any], plant=None):
    """``plant`` if it has a MuJoCo model, else the plant of robot_plant's parameters ``p``
    (the arm with the MuJoCo back-end: the same kinematics as Pinocchio's), never stepped."""
    if plant is not None and mujoco_of(plant) is not None:
        return plant
    from oossim_ros.blocks.robot.step import plant_block
    q = dict(p)
    if q['plant'] == 'arm':
        q['plant_backend'] = 'mujoco'
    return plant_block(q).plant


def hidden_bodies(p: dict[str, Any]) -> tuple[str, ...]:
    """Bodies not drawn: the carrier's ideal links (all at the sensor origin)."""
    return CARRIER_LINKS if p['plant'] == 'carrier' else ()


@dataclass
class Robot:
    """One robot: ``ns`` ('' or 'servicer'), ``joint_names`` (its ``joint_states``),
    ``base`` (position, rotation of its base in the hall's world), ``urdf``, ``qpos`` (the
    MuJoCo qpos addresses of its joints, in ``joint_names`` order), ``sources`` ((record
    topic, field indices, joint slice) that fill them from the bag's records) and
    ``state()``: (q, q̇, effort) of the running plant."""

    ns: str
    joint_names: list[str]
    base: tuple[np.ndarray, np.ndarray]
    urdf: str
    qpos: np.ndarray
    sources: list[tuple[str, np.ndarray, slice]]
    state: Callable[[], tuple[np.ndarray, np.ndarray, np.ndarray]]


def _fields(type_name: str, names) -> np.ndarray:
    layout = t.LAYOUTS[type_name]
    return np.array([layout.index(n) for n in names])


def _in(ns: str, topic: t.Topic) -> str:
    return t.within(ns, topic).name if ns else topic.name


Q6 = [f'q{i}' for i in range(1, 7)]


def robots(plant, p: dict[str, Any], scene: Scene, live=None) -> list[Robot]:
    """The robots of ``plant`` (``p``: robot_plant's parameters) with URDFs drawn from
    ``scene`` (of the plant's MuJoCo model); ``state()`` reads ``live`` (default: ``plant``),
    the running plant (the Pinocchio arm: ``plant`` is then its MuJoCo twin)."""
    model, data = mujoco_of(plant)
    live = plant if live is None else live
    identity = (np.zeros(3), np.eye(3))
    record_q = _fields(t.PLANT_RECORD.type, Q6)

    def adr(names):
        return np.array([model.jnt_qposadr[model.joint(n).id] for n in names])

    if p['plant'] == 'carrier':
        names = list(plant.joint_names)
        q0 = np.asarray(plant.config.initial_orientation, float)     # S on the roll link
        rpy = matrix_rpy(rotation.to_matrix(q0 / np.linalg.norm(q0)))

        def carrier_state():
            return (plant.joint_positions(), plant.joint_velocities(),
                    data.qfrc_actuator + data.qfrc_applied)
        return [Robot('', names, identity, urdf_text.with_visuals(
            urdf_text.carrier_urdf(names, rpy), scene), adr(names),
            [(t.PLANT_RECORD.name, record_q, slice(0, 6))], carrier_state)]
    if p['plant'] == 'arm':
        names = list(plant.joint_names)
        return [Robot('', names, identity,
                      urdf_text.with_visuals(plant.description.urdf(), scene), adr(names),
                      [(t.PLANT_RECORD.name, record_q, slice(0, 6))], _arm_state(live))]
    # the hall
    from oossim_ros.blocks.servicer.hall import CLIENT, SERVICER_BASE
    from oossim_ros.blocks.servicer.lwr_description import BASE_LINK
    h = plant.hall
    lwr = h.orbit.arm
    client = plant.client
    out = [Robot('', list(client.joint_names), identity,
                 urdf_text.with_visuals(client.description.urdf(), scene, body_prefix=CLIENT),
                 h.client, [(t.PLANT_RECORD.name, record_q, slice(0, 6))], _arm_state(client))]
    serv = plant.servicer
    prefix = SERVICER + '/'
    xyz, rpy = h.sensor_to_base
    mount = urdf_text.fixed_joint('ft_sensor-' + BASE_LINK, 'ft_sensor', BASE_LINK, xyz, rpy)
    base = (np.asarray(SERVICER_BASE[0], float), rpy_matrix(SERVICER_BASE[1]))
    names = list(serv.joint_names) + list(lwr.joint_names) + list(lwr.finger_names)
    arm_fields = _fields(t.ARM_STATE.type, [f'q{i}' for i in range(1, 8)] +
                         ['finger_left', 'finger_right'])
    kr_state = _arm_state(serv)

    def servicer_state():
        q, qd, tau = kr_state()
        d = h.data
        idx = np.concatenate((h.arm, h.fingers))
        return (np.concatenate((q, d.qpos[idx])), np.concatenate((qd, d.qvel[idx])),
                np.concatenate((tau, d.ctrl[h.actuators])))
    out.append(Robot(
        SERVICER, names, base,
        urdf_text.with_visuals(serv.description.urdf(), scene, body_prefix=prefix,
                               link_prefix=prefix, base=base,
                               extra=[mount, *lwr.urdf_elements()], massless=('ft_sensor',)),
        np.concatenate((h.servicer, h.arm, h.fingers)),
        [(_in(SERVICER, t.PLANT_RECORD), record_q, slice(0, 6)),
         (_in(SERVICER, t.ARM_STATE), arm_fields, slice(6, 15))], servicer_state))
    return out


def _arm_state(arm):
    """(q, q̇, joint torque of the motors) of an ``ArmPlant`` as it is."""
    return lambda: (arm.joint_positions(), arm.joint_velocities(),
                    np.array(arm.output_torque()))
