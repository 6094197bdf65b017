"""The graph's topics: relative names, message types and QoS, in one place.

Names are relative (no leading slash) so that a namespace moves the whole graph;
only ``/clock`` is absolute, as ROS sim time requires.
"""

from dataclasses import dataclass

FRAME_WORLD = 'world'          # inertial frame: linear and angular axes of twists and wrenches
FRAME_SENSOR = 'ft_sensor'     # FT sensor frame on the flange (raw wrench)
FRAME_SATELLITE = 'satellite'  # body frame of the simulated satellite


@dataclass(frozen=True)
class Topic:
    name: str
    type: str          # ROS type name, pkg/msg/Type
    latched: bool = False  # transient_local (late joiners get the last sample)


FT_RAW = Topic('ft_sensor/raw', 'geometry_msgs/msg/WrenchStamped')
FT_WRENCH = Topic('ft_sensor/wrench', 'geometry_msgs/msg/WrenchStamped')
SAT_TWIST = Topic('satellite/twist', 'geometry_msgs/msg/TwistStamped')
SAT_POSE = Topic('satellite/pose', 'geometry_msgs/msg/PoseStamped')
SAT_ENERGY = Topic('satellite/energy', 'geometry_msgs/msg/Vector3Stamped')
SAT_DAMPING = Topic('satellite/damping', 'geometry_msgs/msg/Vector3Stamped')
DELAY_TWIST = Topic('delay/twist', 'geometry_msgs/msg/TwistStamped')
DELAY_WRENCH = Topic('delay/wrench', 'geometry_msgs/msg/WrenchStamped')
DELAY_INFO = Topic('delay/effective', 'geometry_msgs/msg/Vector3Stamped')
TDPA_TWIST = Topic('tdpa/twist', 'geometry_msgs/msg/TwistStamped')
TDPA_ENERGY = Topic('tdpa/energy', 'geometry_msgs/msg/Vector3Stamped')
TDPA_CHANNEL = Topic('tdpa/channel_energy', 'geometry_msgs/msg/Vector3Stamped')
TDPA_BETA = Topic('tdpa/beta', 'geometry_msgs/msg/TwistStamped')
JOINT_STATES = Topic('robot/joint_states', 'sensor_msgs/msg/JointState')
TCP_POSE = Topic('robot/tcp_pose', 'geometry_msgs/msg/PoseStamped')
TCP_TWIST = Topic('robot/tcp_twist', 'geometry_msgs/msg/TwistStamped')
TCP_ACCEL = Topic('robot/tcp_accel', 'geometry_msgs/msg/AccelStamped')
CONTACT_WRENCH = Topic('robot/contact_wrench', 'geometry_msgs/msg/WrenchStamped')
ROBOT_STATUS = Topic('robot/status', 'diagnostic_msgs/msg/DiagnosticStatus', latched=True)
CLOCK = Topic('/clock', 'rosgraph_msgs/msg/Clock')
DIAGNOSTICS = Topic('diagnostics', 'diagnostic_msgs/msg/DiagnosticArray')
PARAMETERS = Topic('oossim/parameters', 'std_msgs/msg/String', latched=True)
# The recorder's matched publishers per topic (YAML {name: count}); the plant starts once
# the recorder has matched every writer it sees, so the bag has every step. Not recorded.
RECORDER_MATCHED = Topic('recorder/matched', 'std_msgs/msg/String', latched=True)

# Everything the recorder stores by default.
ALL = [FT_RAW, FT_WRENCH, SAT_TWIST, SAT_POSE, SAT_ENERGY, SAT_DAMPING, DELAY_TWIST,
       DELAY_INFO, DELAY_WRENCH, TDPA_TWIST, TDPA_ENERGY, TDPA_CHANNEL,
       TDPA_BETA, JOINT_STATES, TCP_POSE,
       TCP_TWIST, TCP_ACCEL, CONTACT_WRENCH, ROBOT_STATUS, CLOCK, DIAGNOSTICS, PARAMETERS]
# Published exactly once per simulation step (lockstep).
# (delay/wrench only exists when delay_channel.measurement_path is on)
PER_STEP = [t for t in ALL if t not in (DIAGNOSTICS, PARAMETERS, DELAY_WRENCH, ROBOT_STATUS)]
# Subscribers each loop topic has in the graph, besides the recorder: the plant waits
# until all of them are discovered before step 0, so no node misses the first steps.
LOOP_CONSUMERS = {FT_RAW: 1, TCP_POSE: 2, TCP_TWIST: 2, TCP_ACCEL: 1, FT_WRENCH: 2,
                  SAT_TWIST: 2, DELAY_TWIST: 1, TDPA_TWIST: 1}
