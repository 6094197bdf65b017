# One control step of delay_channel: the delays the loop actually had.
# Provisional: fields may still change.
std_msgs/Header header      # stamp = simulated time of the step
float64 requested_delay     # s, nominal delay configured for the command path
float64 command_delay       # s, effective delay of the command (twist) sample released this step
float64 measurement_delay   # s, effective delay of the measurement (wrench) path, 0 without one
float64 transport_lag       # s, extra wall-clock lag of the transport (DDS) beyond the modelled delay
int32 compensation_steps    # control periods the delay compensation shifted the command by
