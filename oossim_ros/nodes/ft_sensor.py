"""ft_sensor: raw flange wrench -> contact wrench on the mock-up (payload weight and
inertia removed, seeded noise added)."""

import numpy as np
from geometry_msgs.msg import AccelStamped, PoseStamped, TwistStamped, WrenchStamped

from .. import rotation, topics
from ..ft_compensation import FtCompensation
from . import messages
from .runtime import run
from .step_node import StepNode


class FtSensorNode(StepNode):
    def __init__(self):
        super().__init__('ft_sensor')
        p = self.p
        self.model = FtCompensation(p['payload_mass'], p['payload_com'],
                                    np.reshape(p['payload_inertia'], (3, 3)), p['gravity'],
                                    p['compensate_inertia'],
                                    p['noise_force_std'], p['noise_torque_std'], p['seed'])
        self.pub = self.output(topics.FT_WRENCH, WrenchStamped)
        self.add_input(topics.TCP_POSE, PoseStamped, topics.FRAME_WORLD,
                       lambda m: messages.pose_vecs(m)[1])
        self.add_input(topics.TCP_TWIST, TwistStamped, topics.FRAME_WORLD, messages.twist_vec)
        self.add_input(topics.TCP_ACCEL, AccelStamped, topics.FRAME_WORLD, messages.accel_vec)
        self.add_input(topics.FT_RAW, WrenchStamped, topics.FRAME_SENSOR, messages.wrench_vec)

    def compute(self, stamp, values):
        R = rotation.to_matrix(rotation.normalize(values[topics.TCP_POSE.name]))
        wrench = self.model.contact_wrench(values[topics.FT_RAW.name], R,
                                           values[topics.TCP_TWIST.name],
                                           values[topics.TCP_ACCEL.name])
        return [(self.pub, messages.wrench_msg(wrench, stamp, topics.FRAME_WORLD))]


def main():
    run(FtSensorNode)
