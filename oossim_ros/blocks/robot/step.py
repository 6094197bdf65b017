"""robot_plant's block: the plant (arm or carrier) with its pushes, safety limits and
stepper, built from the node's parameters."""

from __future__ import annotations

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
    total = int(round(p['duration'] / p['control_period'])) or None
    return PlantStepper(
        plant, PushSchedule(p['push_schedule'], p['push_profile']),
        SafetyLimits(**{k: p[k] for k in SafetyLimits.__dataclass_fields__}),
        StepperConfig(p['control_period'], total, p['timing'], L if depth < 0 else depth,
                      p['lockstep_timeout'], p['lockstep_max_retries'],
                      p['watchdog_timeout'], p['realtime_max_catchup']),
        sink, initial_command=initial)
