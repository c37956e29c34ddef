# Follow a knitting machine: the virtual machine knits a 20x20 jersey row by row; the twin grows the fabric,
# which hangs from the needles (its top row, pinned) as it is knitted. `knit up follow_machine`.
name: follow_machine
description: virtual machine knits jersey20 at 1 row per 2 s; the fabric grows live, hanging from its needles.
pattern:
  tying: jersey20
machine:
  source: virtual                # knit_machine.virtual_machine_node (ayab: a real AYAB device, see README)
  carriage_speed: 0.5            # m/s
  row_time: 2.0                  # s per pass (the sim rebuilds its model once per row)
  faults: ["dropped_stitch:row=12:needle=10"]   # a realistic fault, marked in the rerun view
  min_subscribers: 2             # twin and recorder hear every event (waits at most start_timeout s)
geometry:                        # knit_geometry.GeometryParams, SI units
  yarn_mode: continuous
  needle_pitch: 2.54e-3          # m (10 gauge)
  yarn_radius: 2.5e-4            # m
  course_spacing: 2.0e-3         # m
material:
  EA: 20.0                       # N
  EI: 5.0e-8                     # N m^2
effects:
  - gravity: {g: [0.0, -9.81, 0.0], ramp: 0.1}   # m/s^2
  - stretching
  - bending
  - damping: {relaxation_time: 1.0e-3}          # s
  - air_drag: {rate: 5.0}                       # 1/s
  - bindings
  - orientation_springs
  - pins: {select: top_row}                     # the row on the needles
integrator:
  name: bdf2                    # second order, variable step; the Jacobian is factored once and reused
  dt: 0.05                      # s
  rtol: 1.0e-3                  # Newton stops when its error estimate is below 1e-3 of the step's displacement
run:
  duration: 0.0                  # s; 0 = as long as the machine knits
  output_rate: 30.0              # Hz
  real_time_factor: 1.0
