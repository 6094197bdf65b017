# satellite_dynamics, one per step: what only the bag and observers use.
std_msgs/Header header      # stamp = step k·T; frame_id satellite
float64 kinetic_energy      # J, stored kinetic energy H (translation + rotation)
float64 observed_energy     # J, the integrator's observed energy E_obs (< 0: it created energy)
float64 dissipated_energy   # J, energy its correction dissipated so far
float64 beta_translation    # 1, fraction of the translational velocity the passive integrator removed this step
float64 beta_rotation       # 1, fraction of the rotational velocity it removed this step
