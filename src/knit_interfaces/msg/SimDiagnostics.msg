# What the last output interval of the DMS sim cost and how healthy it is.
std_msgs/Header header      # stamp: simulation time
float64 sim_time            # s
float64 dt                  # step size in use (halved after a rejected step, grows back), s
string integrator           # integrator name
uint64 steps                # accepted steps since (re)build
uint64 rejected_steps       # rejected (retried smaller) steps since (re)build
float64 constraint_residual # max |C(q)| over binding constraints, m
float64 kinetic_energy      # J
string[] effect_names       # effects the scene built, in evaluation order, then the solver phases "assembly",
                            # "factorization", "solve", "line_search"
float64[] effect_energy     # potential energy per effect, J (0 for non-conservative effects)
float64[] effect_time       # wall time per step spent in each effect, s
float64 step_wall_time      # mean wall time per accepted step, s
float64 real_time_factor    # simulated seconds per wall second over the interval
bool paused
# Reaction forces (only when the scene sets run.reaction_forces): the total force each clamp-like constraint
# effect (pins, prescribed_motion) applies to the fabric, quasi-static (inertia neglected), from
# G^T lambda = -Q solved in the least-squares sense with the constant G G^T factorized once.
string[] reaction_names
float64[] reaction_force    # N, (x, y, z) per name
float64[] prescribed_displacement  # m, (x, y, z) of each prescribed_motion at sim_time (force-extension plots)
