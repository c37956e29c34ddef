# Drape of jersey: the swatch hangs from its top row; compare its sag and curl with the other drape scene.
name: drape_jersey
description: jersey swatch hanging from its top row under gravity (compare drape_jersey and drape_rib1x1).
pattern:
  tying: jersey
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
  name: bdf2                    # second order; a constant dt factorizes the Jacobian once
  dt: 0.05                      # s
  newton_tol: 1.0e-6            # m, mass-weighted RMS Newton increment accepted as converged
  max_newton: 6
  slow_ratio: 0.95              # refactor the Jacobian only when Newton nearly stalls (a factorization ~0.5 s)
  robust_rest_jacobian: true    # stiffer bending in the fixed Jacobian: Newton converges on tight loops
run:
  duration: 10.0
  output_rate: 30.0
  real_time_factor: 1.0
