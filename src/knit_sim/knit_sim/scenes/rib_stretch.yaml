# Back-and-forth extension of a 2x2 rib (the paper's test): bottom row clamped, top row pulled up and back at
# 5 mm/s, 2.5 mm out and 2.5 mm back every second (force-extension loops in the diagnostics' reaction forces).
name: rib_stretch
description: 2x2 rib, bottom row pinned, top row pulled back and forth along +y (5 mm/s, 2.5 mm, period 1 s).
pattern:
  tying: rib2x2
geometry:
  yarn_mode: continuous
material:
  EA: 20.0                      # N
  EI: 5.0e-8                    # N m^2
effects:
  - stretching
  - bending
  - damping: {relaxation_time: 1.0e-3}
  - air_drag: {rate: 5.0}
  - bindings
  - orientation_springs
  - pins: {select: bottom_row}
  - prescribed_motion: {select: top_row, velocity: [0.0, 5.0e-3, 0.0], mode: back_and_forth, period: 1.0}  # m/s, s
integrator:
  name: bdf2                    # second order, variable step; the Jacobian is factored once and reused
  dt: 0.05                      # s
  rtol: 1.0e-3                  # Newton stops when its error estimate is below 1e-3 of the step's displacement
run:
  duration: 120.0               # s
  output_rate: 30.0
  real_time_factor: 1.0
  reaction_forces: true         # force-extension: the pull on the fabric, N
