# robot_plant (plant hall), one per step: the servicer's LWR arm and gripper.
std_msgs/Header header               # stamp = step k·T; frame_id world
float64[7] joint_position            # rad, A1..A7
float64[7] joint_velocity            # rad/s
float64[2] finger_position           # m, half-opening of the left and right finger
float64[2] finger_velocity           # m/s
float64 grasped                      # 1 once the grasp holds the client's bar, else 0
