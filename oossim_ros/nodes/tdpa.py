"""tdpa: passivity observer and controller on the delay two-port -> command v2."""

from geometry_msgs.msg import TwistStamped, Vector3Stamped, WrenchStamped

from .. import topics
from ..passivity import PassivityController
from . import messages
from .runtime import run
from .step_node import StepNode


class TdpaNode(StepNode):
    def __init__(self):
        super().__init__('tdpa')
        p = self.p
        self.pc = PassivityController(p['control_period'], p['pc_mode'], p['beta_max'],
                                      p['force_epsilon'])
        self.cmd_pub = self.output(topics.TDPA_TWIST, TwistStamped)
        self.energy_pub = self.output(topics.TDPA_ENERGY, Vector3Stamped)
        self.beta_pub = self.output(topics.TDPA_BETA, TwistStamped)
        self.add_input(topics.FT_WRENCH, WrenchStamped, topics.FRAME_WORLD, messages.wrench_vec)
        self.add_input(topics.SAT_TWIST, TwistStamped, topics.FRAME_WORLD, messages.twist_vec)
        self.add_input(topics.DELAY_TWIST, TwistStamped, topics.FRAME_WORLD, messages.twist_vec)

    def compute(self, stamp, values):
        out = self.pc.step(values[topics.FT_WRENCH.name], values[topics.SAT_TWIST.name],
                           values[topics.DELAY_TWIST.name])
        self.counters['beta_saturations'] = self.pc.saturations
        # energy: x = observed W, y = dissipated E_d, z = W + E_d (passivity: >= 0)
        # beta: per-axis damping, linear = force axes, angular = torque axes
        return [(self.cmd_pub, messages.twist_msg(out.command, stamp, topics.FRAME_WORLD)),
                (self.energy_pub, messages.vector3_msg(out.observed, out.dissipated,
                                                       out.passivity, stamp, topics.FRAME_WORLD)),
                (self.beta_pub, messages.twist_msg(out.beta, stamp, topics.FRAME_WORLD))]


def main():
    run(TdpaNode)
