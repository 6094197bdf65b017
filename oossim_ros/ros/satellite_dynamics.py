"""satellite_dynamics: contact wrench -> twist v1 of the free-floating satellite (admittance)."""

import numpy as np
from geometry_msgs.msg import PoseStamped, TwistStamped, WrenchStamped
from oossim_interfaces.msg import SatelliteRecord

from oossim_ros.wire import cdr, topics
from oossim_ros.blocks.satellite.rigid_body import RigidBody
from oossim_ros.ros import messages
from oossim_ros.ros.runtime import run
from oossim_ros.ros.step_node import StepNode


class SatelliteDynamicsNode(StepNode):
    def __init__(self):
        super().__init__('satellite_dynamics')
        p = self.p
        self.body = RigidBody(p['mass'], np.reshape(p['inertia'], (3, 3)),
                              p['initial_position'], p['initial_orientation'], p['initial_twist'],
                              integrator=p['integrator'])
        self.twist_pub = self.output(topics.SAT_TWIST, TwistStamped)
        self.pose_pub = self.output(topics.SAT_POSE, PoseStamped)
        self.record_pub = self.output(topics.SAT_RECORD, SatelliteRecord)
        self.wrench_topic = topics.DELAY_WRENCH if p['measurement_path'] else topics.FT_WRENCH
        self.add_input(self.wrench_topic, WrenchStamped, topics.FRAME_WORLD)

    def compute(self, stamp, values):
        b = self.body
        b.step(values[self.wrench_topic.name], self.p['control_period'])
        s = b.state
        self.counters['guarded_corrections'] = b.guarded
        return [(self.twist_pub, messages.twist_msg(self.body.twist_world(), stamp,
                                                    topics.FRAME_WORLD)),
                (self.pose_pub, messages.pose_msg(s.position, s.orientation, stamp,
                                                  topics.FRAME_WORLD)),
                (self.record_pub, cdr.encode_stamped(stamp, topics.FRAME_SATELLITE, [
                    b.kinetic_energy(), b.observed_energy, b.dissipated_energy,
                    float(b.beta[0]), float(b.beta[1])]))]


def main():
    run(SatelliteDynamicsNode)
