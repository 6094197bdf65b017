# One control step of tdpa: the time-domain passivity observer and controller.
# Provisional: fields may still change.
std_msgs/Header header      # stamp = simulated time of the step
float64 observed            # J, observed energy W of the delay two-port (passive while W + E_d >= 0)
float64 dissipated          # J, cumulative energy E_d the passivity controller dissipated
float64 passivity           # J, W + E_d (>= 0 means the port stayed passive)
float64 channel             # J, observed energy W_c of the whole channel (delay + controller + robot)
float64 plant               # J, the robot's share W_p = W_c - (W + E_d)
float64[6] beta             # damping per axis this step: [0:3] m/(N*s) (force axes), [3:6] rad/(N*m*s) (torque axes)
