"""composed: all six nodes in one process and one executor (same topics, same results).

The processes of the default graph are the facility's structure; composing them removes
the inter-process transport from the loop (see the README's performance figures).
"""

from .delay_channel import DelayChannelNode
from .ft_sensor import FtSensorNode
from .recorder import RecorderNode
from .robot_plant import RobotPlantNode
from .runtime import run
from .satellite_dynamics import SatelliteDynamicsNode
from .tdpa import TdpaNode


def main():
    # recorder first: it subscribes before anything is published and closes last
    run(RecorderNode, FtSensorNode, SatelliteDynamicsNode, DelayChannelNode, TdpaNode,
        RobotPlantNode)
