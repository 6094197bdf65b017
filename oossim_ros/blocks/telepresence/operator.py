"""The operator at the haptic device, by ``model``: 'arm' (``operator_arm.ArmOperator``) or
'msd' (``operator_msd.MsdOperator``). Pure.

Interface of both: ``step(handle position, handle velocity)`` → the hand's force on the
handle (device frame, N), then the hand moves one period; ``set_target(p, duration)``
(reach-and-hold intention), ``set_co_contraction(c₀)``, ``hand`` (its position).
"""

from __future__ import annotations

from oossim_ros.blocks.telepresence.operator_arm import ArmOperator
from oossim_ros.blocks.telepresence.operator_msd import MsdOperator
from oossim_ros.config.blocks import OperatorConfig


def make_operator(config: OperatorConfig, handle_position=(0.0, 0.0, 0.0)):
    """The operator of ``config.model``, its hand on the handle at ``handle_position``."""
    cls = ArmOperator if config.model == 'arm' else MsdOperator
    return cls(config, handle_position)
