# A lighter yarn state for remote viewers on slow links (/knit/yarn_state_thin, from the thin relay node):
# positions only, in float32, at a decimated rate. Full precision and velocities stay on /knit/yarn_state.
std_msgs/Header header      # stamp: simulation time (copied from the YarnState)
uint64 rest_generation      # RestState.generation the model was built from
float64 sim_time            # s
uint32[] point_offsets      # length n_yarns + 1; yarn i owns points point_offsets[i] .. point_offsets[i+1]-1
float32[] points            # control point positions, m (3 per point; float32: ~6e-8 relative rounding)
float32[] radius            # yarn radius per yarn, m
