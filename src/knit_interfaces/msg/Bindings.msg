# Stitch bindings as linear holonomic constraints and orientation springs on global control points.
# Constraint k (a 3-vector equation, same weights for x, y and z):
#   sum_{m in [row_offsets[k], row_offsets[k+1])} weight[m] * q[point_index[m]] = 0   (m)
# It is linear in q, so its Jacobian is constant. It holds exactly in the rest state.
uint32[] row_offsets        # length n_constraints + 1
uint32[] point_index        # global control point index
float64[] weight            # dimensionless weight
uint32[] constraint_pull    # index of the topology pull-through pair (Topology.through_*) per constraint

# Contact points of each binding (for display and diagnostics): yarn, segment and parameter u in [0,1]
uint32[] contact_yarn_a
uint32[] contact_segment_a
float64[] contact_u_a
uint32[] contact_yarn_b
uint32[] contact_segment_b
float64[] contact_u_b

# Orientation springs: spring k's vector d_k = sum weight * q over [spring_offsets[k], spring_offsets[k+1])
# (m); energy 0.5 * spring_stiffness[k] * (|d_k| - spring_rest_length[k])^2 (J).
uint32[] spring_offsets
uint32[] spring_point_index
float64[] spring_weight
float64[] spring_rest_length  # m
float64[] spring_stiffness    # N/m
