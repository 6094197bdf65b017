# One control step of robot_plant: the facility robot's joint state and contact.
# Provisional: fields may still change.
std_msgs/Header header                  # stamp = simulated time of the step
string[] joint_names                    # joint names, in the order of the arrays below
float64[] joint_position                # rad, joint angles
float64[] joint_velocity                # rad/s, joint velocities
geometry_msgs/Wrench contact_wrench     # N and N*m, contact wrench on the mock-up (world frame)
int64 command_stamp_ns                  # ns, simulated-time stamp of the command applied this step (-1 if none)
uint32 late_steps                       # steps so far whose command arrived after its deadline (cumulative)
uint32 overruns                         # realtime ticks so far that overran their period (cumulative)
