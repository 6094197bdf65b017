"""robot_plant's block: the plant (arm or carrier) with its pushes, safety limits and
stepper, built from the node's parameters."""

from __future__ import annotations

import dataclasses

import numpy as np

from oossim_ros.blocks import rotation
from oossim_ros.blocks.robot.arm.plant import ArmPlant
from oossim_ros.blocks.robot.carrier import CarrierPlant
from oossim_ros.blocks.robot.pushes import PushSchedule
from oossim_ros.blocks.robot.safety import SafetyLimits
from oossim_ros.blocks.robot.stepper import PlantStepper, StepperConfig, StepperSink
from oossim_ros.blocks.twist_transport import com_to_sensor
from oossim_ros.config.blocks import ArmConfig, CarrierConfig


def robot_stepper(p: dict, sink: StepperSink) -> PlantStepper:
    """The plant in steady motion at ``initial_twist`` (mock-up COM), stepped as
    ``timing`` and ``pipeline_depth`` say."""
    if p['servicer'] != (p['plant'] == 'hall'):
        raise ValueError(f"parameter 'robot_plant.plant' = {p['plant']!r}: the plant is 'hall' "
                         "exactly when the graph-wide 'servicer' is true (scenario capture)")
    if p['plant'] == 'hall':
        return hall_stepper(p, sink)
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
    return PlantStepper(plant, *_stepping(p, L if depth < 0 else depth), sink,
                        initial_command=initial)


def _stepping(p: dict, depth: int) -> tuple:
    """(pushes, safety limits, stepper config) of the node's parameters."""
    total = int(round(p['duration'] / p['control_period'])) or None
    return (PushSchedule(p['push_schedule'], p['push_profile']),
            SafetyLimits(**{k: p[k] for k in SafetyLimits.__dataclass_fields__}),
            StepperConfig(p['control_period'], total, p['timing'], depth,
                          p['lockstep_timeout'], p['lockstep_max_retries'],
                          p['watchdog_timeout'], p['realtime_max_catchup']))


def hall_stepper(p: dict, sink: StepperSink):
    """The hall (scenario capture): both KR-120s in steady motion at their COM twists
    (``initial_twist``, ``servicer_initial_twist``), the arm at rest."""
    from oossim_ros.blocks.servicer.capture import ArmTorques
    from oossim_ros.blocks.servicer.hall_plant import HallPlant, arm_mount
    from oossim_ros.blocks.servicer.hall_stepper import HallStepper
    from oossim_ros.blocks.servicer.impedance import JointImpedance
    from oossim_ros.blocks.servicer.orbit import OrbitModel, ServicerArm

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
    depth = 0 if p['pipeline_depth'] < 0 else p['pipeline_depth']
    # until servicer_arm's first command (realtime): hold the arm where it starts
    initial = np.concatenate([*twists, p['arm_initial_joints'], [0.0]])
    return HallStepper(plant, *_stepping(p, depth), sink, initial, coms[1])
