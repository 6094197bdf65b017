"""satellite_dynamics: contact wrench -> twist v1 of the free-floating satellite (admittance)."""

import numpy as np
from geometry_msgs.msg import PoseStamped, TwistStamped, Vector3Stamped, WrenchStamped

from .. import topics
from ..rigid_body import RigidBody
from . import messages
from .runtime import run
from .step_node import StepNode


class SatelliteDynamicsNode(StepNode):
    def __init__(self):
        super().__init__('satellite_dynamics')
        p = self.p
        self.body = RigidBody(p['mass'], np.reshape(p['inertia'], (3, 3)),
                              p['initial_position'], p['initial_orientation'], p['initial_twist'],
                              integrator=p['integrator'])
        self.twist_pub = self.output(topics.SAT_TWIST, TwistStamped)
        self.pose_pub = self.output(topics.SAT_POSE, PoseStamped)
        self.energy_pub = self.output(topics.SAT_ENERGY, Vector3Stamped)
        self.damping_pub = self.output(topics.SAT_DAMPING, Vector3Stamped)
        self.wrench_topic = topics.DELAY_WRENCH if p['measurement_path'] else topics.FT_WRENCH
        self.add_input(self.wrench_topic, WrenchStamped, topics.FRAME_WORLD)

    def compute(self, stamp, values):
        b = self.body
        b.step(values[self.wrench_topic.name], self.p['control_period'])
        s = b.state
        self.counters['guarded_corrections'] = b.guarded
        # energy: x = stored kinetic energy H, y = integrator's observed energy E_obs,
        # z = energy its correction dissipated; damping: x = β translation, y = β rotation
        return [(self.twist_pub, messages.twist_msg(self.body.twist_world(), stamp,
                                                    topics.FRAME_WORLD)),
                (self.pose_pub, messages.pose_msg(s.position, s.orientation, stamp,
                                                  topics.FRAME_WORLD)),
                (self.energy_pub, messages.vector3_msg(b.kinetic_energy(), b.observed_energy,
                                                       b.dissipated_energy, stamp,
                                                       topics.FRAME_SATELLITE)),
                (self.damping_pub, messages.vector3_msg(b.beta[0], b.beta[1], 0.0, stamp,
                                                        topics.FRAME_SATELLITE))]


def main():
    run(SatelliteDynamicsNode)
