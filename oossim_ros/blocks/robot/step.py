"""robot_plant's block: the plant (arm, carrier, or the capture's hall) in steady motion,
with its command path, pushes and safety limits, built from the node's parameters."""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import numpy as np

from oossim_ros.blocks import rotation
from oossim_ros.blocks.robot.arm.plant import ArmPlant
from oossim_ros.blocks.robot.carrier import CarrierPlant
from oossim_ros.blocks.robot.command_path import RobotCommandPath
from oossim_ros.blocks.robot.pushes import PushSchedule
from oossim_ros.blocks.robot.safety import SafetyLimits
from oossim_ros.blocks.twist_transport import com_to_sensor
from oossim_ros.config.blocks import ArmConfig, CarrierConfig


class PlantBlock(NamedTuple):
    plant: object
    path: object                 # blocks.robot.command_path.CommandPath
    pushes: PushSchedule
    initial_command: list[float]
    depth: int                   # the pipeline depth the plant allows with these parameters


def safety_limits(p: dict) -> SafetyLimits:
    return SafetyLimits(**{k: p[k] for k in SafetyLimits.__dataclass_fields__})


def plant_block(p: dict) -> PlantBlock:
    """The plant in steady motion at ``initial_twist`` (mock-up COM)."""
    if p['servicer'] != (p['plant'] == 'hall'):
        raise ValueError(f"parameter 'robot_plant.plant' = {p['plant']!r}: the plant is 'hall' "
                         "exactly when the graph-wide 'servicer' is true (scenario capture)")
    if p['plant'] == 'hall':
        return hall_block(p)
    plant = ArmPlant(ArmConfig.from_node(p)) if p['plant'] == 'arm' else \
        CarrierPlant(CarrierConfig.from_node(p))
    initial = np.asarray(p['initial_twist'], float)
    _, quat = plant.tcp_pose()
    plant.set_velocity(com_to_sensor(initial, rotation.to_matrix(quat) @
                                     np.asarray(p['mockup_com'])))
    depth, L = p['pipeline_depth'], plant.latency_periods
    if depth > L:
        raise ValueError(f"parameter 'robot_plant.pipeline_depth' = {depth} is larger than "
                         f"the plant's latency ({L} periods); allowed: -1 (= {L}) .. {L}")
    return PlantBlock(plant, RobotCommandPath(plant, safety_limits(p)), pushes(p),
                      initial.tolist(), L if depth < 0 else depth)


def pushes(p: dict) -> PushSchedule:
    return PushSchedule(p['push_schedule'], p['push_profile'])


def hall_block(p: dict) -> PlantBlock:
    """The hall (scenario capture): both KR-120s in steady motion at their COM twists
    (``initial_twist``, ``servicer_initial_twist``), the arm at rest."""
    from oossim_ros.blocks.servicer.capture import ArmTorques
    from oossim_ros.blocks.servicer.hall_command_path import HallCommandPath
    from oossim_ros.blocks.servicer.hall_plant import HallPlant, arm_mount
    from oossim_ros.blocks.servicer.impedance import JointImpedance
    from oossim_ros.blocks.servicer.orbit import OrbitModel, ServicerArm

    if p['pipeline_depth'] > 0:
        raise ValueError("parameter 'robot_plant.pipeline_depth' must be 0 or -1 with plant "
                         f"'hall' (got {p['pipeline_depth']}): the arm's torques answer the "
                         'state of the step before')
    client = ArmConfig.from_node(p)
    servicer = dataclasses.replace(client, initial_position=tuple(p['servicer_initial_position']),
                                   initial_orientation=tuple(p['servicer_initial_orientation']))
    joints = ArmTorques(ServicerArm(OrbitModel(arm_mount=arm_mount(p['servicer_bus_com']))),
                        JointImpedance(stiffness=np.asarray(p['arm_joint_stiffness'], float),
                                       damping_ratio=p['arm_joint_damping_ratio']),
                        p['arm_relative_damping'])
    plant = HallPlant(client, servicer, p['arm_initial_joints'], joints=joints)
    coms = (np.asarray(p['mockup_com'], float), np.asarray(p['servicer_bus_com'], float))
    twists = (np.asarray(p['initial_twist'], float),
              np.asarray(p['servicer_initial_twist'], float))
    for robot, com, twist in zip(plant.robots, coms, twists):
        _, quat = robot.tcp_pose()
        robot.set_velocity(com_to_sensor(twist, rotation.to_matrix(quat) @ com))
    # until servicer_arm's first command (realtime): hold the arm where it starts
    initial = np.concatenate([*twists, p['arm_initial_joints'], [0.0]]).tolist()
    return PlantBlock(plant, HallCommandPath(plant, safety_limits(p), coms[1]), pushes(p),
                      initial, 0)
