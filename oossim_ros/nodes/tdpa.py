"""tdpa: passivity observer and controller on the delay two-port -> command v2.

Also observes the whole channel (delay + controller + robot) with the mock-up's measured
COM twist; ``observer: channel`` lets the controller remove that deficit too."""

import numpy as np
from geometry_msgs.msg import PoseStamped, TwistStamped, Vector3Stamped, WrenchStamped

from .. import rotation, topics
from ..passivity import PassivityController
from ..twist_transport import sensor_to_com
from . import messages
from .runtime import run
from .step_node import StepNode


class TdpaNode(StepNode):
    def __init__(self):
        super().__init__('tdpa')
        p = self.p
        self.pc = PassivityController(p['control_period'], p['pc_mode'], p['beta_max'],
                                      p['force_epsilon'], p['observer'], p['plant_lag_periods'],
                                      p['correction_rate'], p['channel_force_min'],
                                      p['correction_angular_rate'])
        self.com = np.asarray(p['mockup_com'], float)
        self.cmd_pub = self.output(topics.TDPA_TWIST, TwistStamped)
        self.energy_pub = self.output(topics.TDPA_ENERGY, Vector3Stamped)
        self.channel_pub = self.output(topics.TDPA_CHANNEL, Vector3Stamped)
        self.beta_pub = self.output(topics.TDPA_BETA, TwistStamped)
        self.add_input(topics.FT_WRENCH, WrenchStamped, topics.FRAME_WORLD)
        self.add_input(topics.SAT_TWIST, TwistStamped, topics.FRAME_WORLD)
        self.add_input(topics.DELAY_TWIST, TwistStamped, topics.FRAME_WORLD)
        self.add_input(topics.TCP_POSE, PoseStamped, topics.FRAME_WORLD,
                       messages.pose_quaternion)
        self.add_input(topics.TCP_TWIST, TwistStamped, topics.FRAME_WORLD)

    def compute(self, stamp, values):
        R = rotation.to_matrix(rotation.normalize(values[topics.TCP_POSE.name]))
        measured = sensor_to_com(values[topics.TCP_TWIST.name], R @ self.com)
        out = self.pc.step(values[topics.FT_WRENCH.name], values[topics.SAT_TWIST.name],
                           values[topics.DELAY_TWIST.name], measured)
        self.counters['beta_saturations'] = self.pc.saturations
        # energy: x = observed W, y = dissipated E_d, z = W + E_d (passivity: >= 0)
        # channel: x = W_c (delay + controller + robot), y = W_p (robot), z = W + E_d
        # beta: per-axis damping, linear = force axes, angular = torque axes
        return [(self.cmd_pub, messages.twist_msg(out.command, stamp, topics.FRAME_WORLD)),
                (self.energy_pub, messages.vector3_msg(out.observed, out.dissipated,
                                                       out.passivity, stamp, topics.FRAME_WORLD)),
                (self.channel_pub, messages.vector3_msg(out.channel, out.plant, out.passivity,
                                                        stamp, topics.FRAME_WORLD)),
                (self.beta_pub, messages.twist_msg(out.beta, stamp, topics.FRAME_WORLD))]


def main():
    run(TdpaNode)
