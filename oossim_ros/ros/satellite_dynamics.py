"""satellite_dynamics: contact wrench -> twist v1 of the free-floating satellite (admittance)."""

import numpy as np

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
        self.wire()
        self.wrench_topic = topics.DELAY_WRENCH if p['measurement_path'] else topics.FT_WRENCH

    def compute(self, stamp, values):
        b = self.body
        b.step(values[self.wrench_topic.name], self.p['control_period'])
        s = b.state
        self.counters['guarded_corrections'] = b.guarded
        return [(self.pubs[topics.SAT_TWIST], messages.twist_msg(self.body.twist_world(), stamp,
                                                    topics.FRAME_WORLD)),
                (self.pubs[topics.SAT_POSE], messages.pose_msg(s.position, s.orientation, stamp,
                                                  topics.FRAME_WORLD)),
                (self.pubs[topics.SAT_RECORD], cdr.encode_stamped(stamp, topics.FRAME_SATELLITE, [
                    b.kinetic_energy(), b.observed_energy, b.dissipated_energy,
                    float(b.beta[0]), float(b.beta[1])]))]


def main():
    run(SatelliteDynamicsNode)
