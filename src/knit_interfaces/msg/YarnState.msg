# Simulated state of the yarns at one instant.
std_msgs/Header header      # stamp: simulation time
uint64 rest_generation      # RestState.generation the model was built from
float64 sim_time            # s
YarnArray yarns             # current control points (m) and velocities (m/s)
