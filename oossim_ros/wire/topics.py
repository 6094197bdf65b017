"""The graph's topics: relative names, message types and QoS, in one place.

Names are relative (no leading slash) so that a namespace moves the whole graph;
only ``/clock`` is absolute, as ROS sim time requires.
"""

from typing import NamedTuple

FRAME_WORLD = 'world'          # inertial frame: linear and angular axes of twists and wrenches
FRAME_SENSOR = 'ft_sensor'     # FT sensor frame on the flange (raw wrench)
FRAME_SATELLITE = 'satellite'  # body frame of the simulated satellite
SERVICER = 'servicer'          # namespace of the capture's servicer side (its chain, its arm)


class Topic(NamedTuple):
    """A topic (a tuple: hashed in C, it keys the per-step dictionaries)."""
    name: str
    type: str          # ROS type name, pkg/msg/Type
    latched: bool = False  # transient_local (late joiners get the last sample)


FT_RAW = Topic('ft_sensor/raw', 'geometry_msgs/msg/WrenchStamped')
FT_WRENCH = Topic('ft_sensor/wrench', 'geometry_msgs/msg/WrenchStamped')
SAT_TWIST = Topic('satellite/twist', 'geometry_msgs/msg/TwistStamped')
SAT_POSE = Topic('satellite/pose', 'geometry_msgs/msg/PoseStamped')
SAT_RECORD = Topic('satellite/record', 'oossim_interfaces/msg/SatelliteRecord')
DELAY_TWIST = Topic('delay/twist', 'geometry_msgs/msg/TwistStamped')
DELAY_WRENCH = Topic('delay/wrench', 'geometry_msgs/msg/WrenchStamped')
DELAY_RECORD = Topic('delay/record', 'oossim_interfaces/msg/DelayRecord')
TDPA_TWIST = Topic('tdpa/twist', 'geometry_msgs/msg/TwistStamped')
TDPA_RECORD = Topic('tdpa/record', 'oossim_interfaces/msg/TdpaRecord')
TCP_POSE = Topic('robot/tcp_pose', 'geometry_msgs/msg/PoseStamped')
TCP_TWIST = Topic('robot/tcp_twist', 'geometry_msgs/msg/TwistStamped')
TCP_ACCEL = Topic('robot/tcp_accel', 'geometry_msgs/msg/AccelStamped')
PLANT_RECORD = Topic('robot/record', 'oossim_interfaces/msg/PlantRecord')
# The servicer's arm in the hall (plant 'hall', scenario capture): its state, published by
# the plant, and the command of servicer_arm (under the servicer's namespace: ``within``).
ARM_STATE = Topic('arm/state', 'oossim_interfaces/msg/ArmState')
ARM_COMMAND = Topic('arm/command', 'oossim_interfaces/msg/ArmCommand')
ROBOT_STATUS = Topic('robot/status', 'diagnostic_msgs/msg/DiagnosticStatus', latched=True)
CLOCK = Topic('/clock', 'rosgraph_msgs/msg/Clock')
DIAGNOSTICS = Topic('diagnostics', 'diagnostic_msgs/msg/DiagnosticArray')
PARAMETERS = Topic('oossim/parameters', 'std_msgs/msg/String', latched=True)
# A live parameter change (ros2 param set), YAML {node, step, stamp_ns, changes: {name:
# {old, new}}, ...}, published when it took effect (at a step boundary).
PARAMETER_CHANGES = Topic('oossim/parameter_changes', 'std_msgs/msg/String')
# The recorder's matched publishers per topic (YAML {name: count}); the plant starts once
# the recorder has matched every writer it sees, so the bag has every step. Not recorded.
RECORDER_MATCHED = Topic('recorder/matched', 'std_msgs/msg/String', latched=True)
# Display topics for viewers (Foxglove, RViz; docs/display.md), at robot_plant's
# display_rate, never per step: the robot's URDF with visuals (once, latched), its joints
# (the plant), and the hall's markers in FRAME_WORLD (the recorder's display tap).
ROBOT_DESCRIPTION = Topic('robot_description', 'std_msgs/msg/String', latched=True)
JOINT_STATES = Topic('joint_states', 'sensor_msgs/msg/JointState')
HALL_MARKERS = Topic('hall/markers', 'visualization_msgs/msg/MarkerArray')

# The float64 fields after the header of every fixed-layout type, in CDR order: what the
# nodes encode (cdr.encode_stamped) and the analysis decodes, by name.
LAYOUTS: dict[str, tuple[str, ...]] = {
    'geometry_msgs/msg/WrenchStamped': ('fx', 'fy', 'fz', 'tx', 'ty', 'tz'),
    'geometry_msgs/msg/TwistStamped': ('vx', 'vy', 'vz', 'wx', 'wy', 'wz'),
    'geometry_msgs/msg/AccelStamped': ('ax', 'ay', 'az', 'alpha_x', 'alpha_y', 'alpha_z'),
    'geometry_msgs/msg/Vector3Stamped': ('x', 'y', 'z'),
    'geometry_msgs/msg/PoseStamped': ('x', 'y', 'z', 'qx', 'qy', 'qz', 'qw'),
    'oossim_interfaces/msg/SatelliteRecord': ('kinetic_energy', 'observed_energy',
                                              'dissipated_energy', 'beta_translation',
                                              'beta_rotation'),
    'oossim_interfaces/msg/DelayRecord': ('requested_delay', 'command_delay',
                                          'measurement_delay', 'transport_lag'),
    'oossim_interfaces/msg/TdpaRecord': ('observed', 'dissipated', 'passivity', 'channel',
                                         'plant', 'beta_fx', 'beta_fy', 'beta_fz', 'beta_tx',
                                         'beta_ty', 'beta_tz'),
    'oossim_interfaces/msg/PlantRecord': ('fx', 'fy', 'fz', 'tx', 'ty', 'tz',
                                          *(f'q{i}' for i in range(1, 7)),
                                          *(f'qd{i}' for i in range(1, 7)), 'command_age'),
    'oossim_interfaces/msg/ArmState': (*(f'q{i}' for i in range(1, 8)),
                                       *(f'qd{i}' for i in range(1, 8)),
                                       'finger_left', 'finger_right', 'finger_left_rate',
                                       'finger_right_rate', 'grasped'),
    'oossim_interfaces/msg/ArmCommand': (*(f'q_d{i}' for i in range(1, 8)),
                                         'finger_left_target', 'finger_right_target', 'phase'),
}


def within(namespace: str, topic: Topic) -> Topic:
    """``topic`` as seen from outside ``namespace`` (``servicer/robot/tcp_pose``)."""
    return Topic(f'{namespace}/{topic.name}', topic.type, topic.latched)


def floats(vec) -> list[float]:
    """A vector's values as Python floats (what the CDR encoder takes)."""
    return vec.tolist() if hasattr(vec, 'tolist') else [float(x) for x in vec]


def pose_fields(position, quat_wxyz) -> list[float]:
    """PoseStamped's fields in LAYOUTS order (x y z qx qy qz qw) from a position and an
    attitude quaternion w, x, y, z."""
    w, x, y, z = floats(quat_wxyz)
    return floats(position) + [x, y, z, w]
