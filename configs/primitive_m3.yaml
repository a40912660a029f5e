# Sec. 2.2, mechanism M-III: the two-module pump column (Sec. 2.3.2, Appendix A.2): A1 on
# wall C pushes A2 on wall D of the same fixed structure, counter-rotating; A2 pushes the
# measuring device. k = sqrt(3)/2, frictionless; reference Eqs. (25)-(29) with n = 2 (and
# the rigid linkage, catomenv.linkage, which reproduces it to rounding). One attachment of
# the top module: h from 0 to 0.96 r.
name: primitive_m3
scene:
  kind: pump
  r: 65.0e-6
  Nz: 2
  h_start_r: 0.0
  column_below: 1
  column_above: 2
  planar: true
module:
  E: 100.0e6
  mu: 0.0
  ks_ratio: 0.3
  mass: 0.69e-9
actuation:
  tau: 16.0e-12
dem:
  damping: 0.3
  dt_safety: 0.8
  mass_scale: 1.0
program:
  kind: lifting
  dH_start_r: 0.0
  dH_end_r: 0.96
  n_points: 25
  back_r: 0.002
  speed: 0.05
  creep_s0: 2.5
  creep_steps: 3000
  unbalanced_tol: 1.0e-4
  force_rtol: 1.0e-4
  check_every: 100
  max_relax_steps: 200000
  average_steps: 100
