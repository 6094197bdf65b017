# robot_plant, one per step: ground truth and joint state for the analysis.
# Joints in the plant's order: arm A1..A6 (rad), carrier x y z (m), yaw pitch roll (rad).
std_msgs/Header header               # stamp = step k·T; frame_id world
geometry_msgs/Wrench contact_wrench  # N, N·m: external wrench on the mock-up (contacts + scripted pushes), world axes, torque about its COM
float64[6] joint_position            # rad or m
float64[6] joint_velocity            # rad/s or m/s
float64 command_age                  # s, stamp of this state minus that of the command the controller took for the period that ended here (T: on time)
