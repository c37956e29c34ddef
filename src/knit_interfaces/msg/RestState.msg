# The rest (as-knitted) geometry of a topology, and the stitch bindings the mechanics needs.
std_msgs/Header header      # stamp: wall time when built
uint64 generation           # increases with every new good rest state
uint64 topology_generation  # Topology.generation this was built from
string yarn_mode            # "continuous" (one yarn per carrier) or "per_row" (the paper's mode)
YarnArray yarns             # rest control points (velocities empty)

# Stitches: loop stitch_loop[k] occupies segments [stitch_segment_begin[k], stitch_segment_end[k]) of yarn stitch_yarn[k]
int32[] stitch_loop
uint32[] stitch_yarn
int32[] stitch_row          # row (course) of the stitch's loop, 0 = first knitted
uint32[] stitch_segment_begin
uint32[] stitch_segment_end
float64[] bonding_points    # 4 per stitch (bottom-left, top-left, top-right, bottom-right), xyz, m
uint8[] bonding_bed         # Topology.BED_* per bonding point

Bindings bindings
float64 needle_pitch        # m
float64 bed_spacing         # needle-bed spacing, m
float64 course_spacing      # m
