"""composed: the graph's nodes in one process and one executor (same topics, same data).

The processes of the default graph are the facility's structure; composing them hands
every loop message over in the process (``intra_process``: no DDS copy, DDS only for an
outside subscriber). The capture's graph (graph-wide ``servicer``) adds the servicer's
chain under ``servicer/`` and servicer_arm.
"""

from __future__ import annotations

import functools
import sys

from oossim_ros import loop
from oossim_ros.ros.delay_channel import DelayChannelNode
from oossim_ros.ros.ft_sensor import FtSensorNode
from oossim_ros.ros.intra_process import IntraProcess
from oossim_ros.ros.recorder import RecorderNode
from oossim_ros.ros.robot_plant import RobotPlantNode
from oossim_ros.ros.runtime import run
from oossim_ros.ros.satellite_dynamics import SatelliteDynamicsNode
from oossim_ros.ros.servicer_arm import ServicerArmNode
from oossim_ros.ros.tdpa import TdpaNode

NODE_CLASSES = {'ft_sensor': FtSensorNode, 'satellite_dynamics': SatelliteDynamicsNode,
                'delay_channel': DelayChannelNode, 'tdpa': TdpaNode,
                'robot_plant': RobotPlantNode, 'servicer_arm': ServicerArmNode}


def _servicer(argv: list[str]) -> bool:
    """The graph-wide ``servicer`` of the parameters file the process was given."""
    import yaml
    for i, a in enumerate(argv):
        if a == '--params-file' and i + 1 < len(argv):
            data = yaml.safe_load(open(argv[i + 1])) or {}
            for section in data.values():
                value = (section or {}).get('ros__parameters', {}).get('servicer')
                if value is not None:
                    return bool(value)
    return False


def factories(servicer: bool) -> list:
    """The recorder first (it subscribes before anything is published and closes last),
    the blocks in loop order, the plant (which starts the steps) last."""
    out = [RecorderNode]
    graph = [(key, b, ns) for key, b, ns in loop.graph(servicer) if b.node != loop.PLANT]
    for _key, block, ns in graph:
        cls = NODE_CLASSES[block.node]
        out.append(functools.partial(cls, namespace=ns) if ns else cls)
    return out + [RobotPlantNode]


def main():
    run(*factories(_servicer(sys.argv)), intra=IntraProcess())
