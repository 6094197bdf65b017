# servicer_arm, one per step: the torques of the servicer's arm for the next period.
std_msgs/Header header               # stamp = step k·T of the state it answers; frame_id world
float64[7] joint_torque              # N·m, A1..A7 (joint impedance, limited)
float64[2] finger_force              # N, left and right finger slides
float64 phase                        # capture phase: 0 acquire, 1 approach, 2 insert, 3 close, 4 stabilise
