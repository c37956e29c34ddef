# Uniaxial tensile test of plain jersey, wale direction (along the wales): bottom row clamped, top row pulled along +y
# at 1 mm/s, out to 20 % strain and back. (The course direction -- the same sample clamped at its edge wales -- is
# run by `knit bench fabric`.)
# The pull is quasi-static (the fabric relaxes far faster). Yarn and loop size are those of a pearl cotton 3/2
# jersey (Singal et al. 2024: yarn diameter about 1.3 mm). `knit bench fabric` runs it with sliding off and on and
# compares force per width with the measured curves.
name: tensile_jersey_wale
description: "jersey 8x8, wale direction (along the wales): bottom row clamped, top row pulled along +y at 1 mm/s to 20 % strain and back (force per width against strain)."
pattern:
  tying: jersey8
geometry:
  yarn_mode: continuous
  needle_pitch: 4.0e-3          # m
  course_spacing: 2.8e-3        # m
  yarn_radius: 0.65e-3          # m (pearl cotton 3/2, 1.3 mm diameter)
  bed_spacing: 4.6e-3           # m
material:
  EA: 20.0                      # N
  EI: 5.0e-8                    # N m^2
effects:
  - stretching: {hessian: exact, pointwise: 0.003}  # exact: Newton through the buckling of the compressed
                                # direction; pointwise 0.003 (the default, pinned here): mean-strain, no lock
  - bending
  - damping: {relaxation_time: 1.0e-3}
  - air_drag: {rate: 5.0}
  - bindings: {sliding: true, friction: 0.3, held_slides: true}   # both yarns slide past each contact
  - orientation_springs
  - pins: {select: bottom_row}
  - prescribed_motion: {select: top_row, velocity: [0.0, 1.0e-3, 0.0], mode: back_and_forth, period: 7.8}  # m/s, s: out to 20 % strain and back
integrator:
  name: bdf2
  dt: 0.05                      # s
  rtol: 1.0e-3
  atol: 1.0e-9                  # m: Newton stops at 1 nm (a near-buckling fabric converges linearly; chasing
                                # round-off there would reject steps for nothing a tensile test resolves)
run:
  duration: 120.0               # s of simulated time
  output_rate: 30.0
  real_time_factor: 1.0
  reaction_forces: true         # the pull on the fabric, N
