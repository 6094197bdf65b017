# servicer_arm, one per step: the targets of the servicer's arm for the next period; the
# LWR's own joint controller (in robot_plant) turns them into torques at 1 kHz.
std_msgs/Header header               # stamp = step k·T of the state it answers; frame_id world
float64[7] joint_target              # rad, q_d of A1..A7 (joint impedance)
float64[2] finger_target             # m, half-opening targets of the left and right finger
float64 phase                        # capture phase: 0 acquire, 1 approach, 2 insert, 3 close, 4 stabilise (after the grasp: no spring, the relative twist damped)
