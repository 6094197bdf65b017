# One control step of satellite_dynamics: the free-floating satellite's energy balance.
# Provisional: fields may still change.
std_msgs/Header header      # stamp = simulated time of the step; frame_id = satellite body frame
float64 kinetic_energy      # J, stored kinetic energy H of the satellite (translation + rotation)
float64 observed_energy     # J, energy E_obs the integrator's passivity observer saw entering the body
float64 dissipated_energy   # J, cumulative energy the integrator's correction removed
float64 beta_translation    # 1, fraction of the translational velocity removed this step (0..1)
float64 beta_rotation       # 1, fraction of the angular velocity removed this step (0..1)
