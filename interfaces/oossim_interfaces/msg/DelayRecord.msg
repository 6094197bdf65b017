# delay_channel, one per step: the delays the loop had.
std_msgs/Header header      # stamp = step k·T; frame_id world
float64 requested_delay     # s, configured command-path delay µ·T (with its variation this step)
float64 command_delay       # s, age of the command-path sample output this step (effective delay of the channel)
float64 measurement_delay   # s, the same for the measurement path (0 without one)
float64 transport_lag       # s, realtime: the loop's transport lag the plant reports (its command age beyond one step; the playout point A is taken off the delay instead), 0 in lockstep
