"""composed: all six nodes in one process and one executor (same topics, same results).

The processes of the default graph are the facility's structure; composing them removes
the inter-process transport from the loop (see the README's performance figures).
"""

from oossim_ros import loop
from oossim_ros.ros.delay_channel import DelayChannelNode
from oossim_ros.ros.ft_sensor import FtSensorNode
from oossim_ros.ros.recorder import RecorderNode
from oossim_ros.ros.robot_plant import RobotPlantNode
from oossim_ros.ros.runtime import run
from oossim_ros.ros.satellite_dynamics import SatelliteDynamicsNode
from oossim_ros.ros.tdpa import TdpaNode

NODE_CLASSES = {'ft_sensor': FtSensorNode, 'satellite_dynamics': SatelliteDynamicsNode,
                'delay_channel': DelayChannelNode, 'tdpa': TdpaNode,
                'robot_plant': RobotPlantNode}


def main():
    # recorder first: it subscribes before anything is published and closes last; the
    # blocks in loop order, the plant (which starts the steps) last
    run(RecorderNode, *(NODE_CLASSES[b.node] for b in loop.BLOCKS))
