"""Which pure step object computes each block of the loop table (``loop.BLOCKS``); the
plant's is its stepper (``runner.plant_stepper.robot_stepper``). Imported lazily: a node
loads only its own block."""

from __future__ import annotations

import importlib
from typing import Any, Callable

STEPS = {
    'ft_sensor': 'oossim_ros.blocks.ft_sensor.step:FtSensorStep',
    'satellite_dynamics': 'oossim_ros.blocks.satellite.step:SatelliteStep',
    'delay_channel': 'oossim_ros.blocks.delay.step:DelayStep',
    'tdpa': 'oossim_ros.blocks.passivity.step:TdpaStep',
    'servicer_arm': 'oossim_ros.blocks.servicer.arm_step:ServicerArmStep',
}


def step_class(node: str) -> Callable[[dict], Any]:
    """The step class of block ``node`` (built from the node's parameters)."""
    module, name = STEPS[node].split(':')
    return getattr(importlib.import_module(module), name)
