"""tdpa: passivity observer and controller on the delay two-port -> command v2.

Also observes the whole channel (delay + controller + robot) with the mock-up's measured
COM twist; ``observer: channel`` lets the controller remove that deficit too."""

import numpy as np

from oossim_ros.wire import cdr, topics

from oossim_ros.blocks import rotation
from oossim_ros.blocks.passivity.controller import PassivityController
from oossim_ros.blocks.twist_transport import sensor_to_com
from oossim_ros.ros import messages
from oossim_ros.ros.runtime import run
from oossim_ros.ros.step_node import StepNode


class TdpaNode(StepNode):
    def __init__(self):
        super().__init__('tdpa')
        p = self.p
        self.pc = PassivityController(p['control_period'], p['pc_mode'], p['beta_max'],
                                      p['force_epsilon'], p['observer'], p['plant_lag_periods'],
                                      p['correction_rate'], p['channel_force_min'],
                                      p['correction_angular_rate'])
        self.com = np.asarray(p['mockup_com'], float)
        self.wire()

    def apply_live(self, changes, step):
        fade = int(round(self.p['switch_fade'] / self.p['control_period']))
        return {'written_off_J': self.pc.set_mode(changes['pc_mode'], fade)}

    def compute(self, stamp, values):
        R = rotation.to_matrix(rotation.normalize(values[topics.TCP_POSE.name]))
        measured = sensor_to_com(values[topics.TCP_TWIST.name], R @ self.com)
        out = self.pc.step(values[topics.FT_WRENCH.name], values[topics.SAT_TWIST.name],
                           values[topics.DELAY_TWIST.name], measured)
        self.counters['beta_saturations'] = self.pc.saturations
        return [(self.pubs[topics.TDPA_TWIST], messages.twist_msg(out.command, stamp, topics.FRAME_WORLD)),
                (self.pubs[topics.TDPA_RECORD], cdr.encode_stamped(stamp, topics.FRAME_WORLD, [
                    out.observed, out.dissipated, out.passivity, out.channel, out.plant,
                    *out.beta.tolist()]))]


def main():
    run(TdpaNode)
