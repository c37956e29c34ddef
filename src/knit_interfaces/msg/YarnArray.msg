# A set of yarns as Dynamic Material Splines: the control points are the degrees of freedom.
# Yarn i owns control points point_offsets[i] .. point_offsets[i+1]-1; points are global indices.
# Flattened arrays are row-major (x, y, z) per control point.
uint32[] point_offsets      # length n_yarns + 1
float64[] points            # control point positions, m (3 per point)
float64[] velocities        # control point velocities, m/s (3 per point; empty in a rest state)
float64[] tension           # Catmull-Rom tension per yarn, dimensionless
float64[] radius            # yarn radius per yarn, m
float64[] linear_density    # mass per unit rest length per yarn, kg/m
int32[] yarn_carrier        # carrier id per yarn (-1 if none)
int32[] yarn_row            # row per yarn in one-yarn-per-row mode, -1 for a continuous yarn
