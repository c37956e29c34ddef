# Stretch test of a 2x2 rib: bottom row clamped, top row pulled up at constant speed (force-extension).
name: rib_stretch
description: 2x2 rib, bottom row pinned, top row pulled along +y at 5 mm/s.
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
  - prescribed_motion: {select: top_row, velocity: [0.0, 5.0e-3, 0.0]}   # m/s
integrator:
  name: bdf2                    # second order; a constant dt factorizes the Jacobian once
  dt: 0.05                      # s
  newton_tol: 1.0e-6            # m, mass-weighted RMS Newton increment accepted as converged
  max_newton: 6
  slow_ratio: 0.95              # refactor the Jacobian only when Newton nearly stalls (a factorization ~0.5 s)
  robust_rest_jacobian: true    # stiffer bending in the fixed Jacobian: Newton converges on tight loops
run:
  duration: 2.0
  output_rate: 30.0
  real_time_factor: 1.0
  reaction_forces: true         # force-extension: the pull on the fabric, N
