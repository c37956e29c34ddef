# The embedded default: a 20 x 20 plain jersey swatch, one continuous yarn, hangs from its top row.
name: hanging_swatch
description: 20x20 jersey hangs under gravity from its top row (pins), wool-like effective yarn stiffness.
pattern:
  tying: jersey20
geometry:                       # knit_geometry.GeometryParams, SI units
  yarn_mode: continuous         # one yarn per carrier through every row ("per_row" = the paper's mode)
  needle_pitch: 2.54e-3         # m (10 gauge)
  yarn_radius: 2.5e-4           # m
  course_spacing: 2.0e-3        # m
material:
  EA: 20.0                      # N, effective tensile stiffness of a spun wool yarn
  EI: 5.0e-8                    # N m^2, effective bending stiffness
effects:
  - gravity: {g: [0.0, -9.81, 0.0], ramp: 0.1}   # m/s^2, switched on over 0.1 s; wales run along +y
  - stretching
  - bending
  - damping: {relaxation_time: 1.0e-3}   # s (Kelvin-Voigt on the strain rate)
  - air_drag: {rate: 5.0}                # 1/s
  - bindings
  - orientation_springs
  - pins: {select: top_row}
integrator:
  name: bdf2                    # second order, variable step; the Jacobian is factored once and reused
  dt: 0.05                      # s
  rtol: 1.0e-3                  # Newton stops when its error estimate is below 1e-3 of the step's displacement
run:
  duration: 120.0               # s of simulated time (0 = until stopped)
  output_rate: 30.0             # Hz
  real_time_factor: 1.0
