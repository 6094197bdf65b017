# tdpa, one per step: the passivity observer and controller.
std_msgs/Header header      # stamp = step k·T; frame_id world
float64 observed            # J, W = Σ T·Fᵀ(v1(k−µ) − v1), the delay port's observed energy
float64 dissipated          # J, E_d, energy the controller dissipated so far
float64 passivity           # J, W + E_d (≥ 0: passive)
float64 channel             # J, W_c = Σ T·Fᵀ(v_m − v1), the whole channel (delay + controller + robot)
float64 plant               # J, W_p = Σ T·Fᵀ(v_m − v2), the robot's share
float64[6] beta             # β per axis of the delay-port damper: force axes m/(N·s), torque axes rad/(N·m·s)
