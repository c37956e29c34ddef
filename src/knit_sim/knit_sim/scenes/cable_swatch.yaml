# A cable swatch (2x2 cross by racking) hangs from its top row.
name: cable_swatch
description: cable (transfers + racking) swatch hanging from its top row.
pattern:
  tying: cable
geometry:
  yarn_mode: continuous
material:
  EA: 20.0                      # N
  EI: 5.0e-8                    # N m^2
effects:
  - gravity: {g: [0.0, -9.81, 0.0], ramp: 0.1}   # m/s^2, switched on over 0.1 s
  - stretching
  - bending
  - damping: {relaxation_time: 1.0e-3}
  - air_drag: {rate: 5.0}
  - bindings
  - orientation_springs
  - pins: {select: top_row}
integrator:
  name: bdf2                    # second order, variable step; the Jacobian is factored once and reused
  dt: 0.05                      # s
  rtol: 1.0e-3                  # Newton stops when its error estimate is below 1e-3 of the step's displacement
run:
  duration: 10.0
  output_rate: 30.0
  real_time_factor: 1.0
