# Sec. 2.2, mechanism M-IV (our "mirror" reading; Fig. 2 is not available): pump geometry
# (k = sqrt(3)/2). Wall C (fixed) carries A1, wall D (moved up, measured) carries A2 above
# it; A1 climbs C, A2 rolls down D, both clockwise (they slide at their contact). The
# configuration is fixed by the two torque balances; stable only for h < 0 (before the
# straight column). Frictionless; reference: the rigid linkage (catomenv.linkage).
# One attachment: h = h_start + dH from -1.9 r to -0.2 r (range [-2.1037 r, -0.1 r]).
# The soft (torque-balance) mode relaxes slowly: max_relax_steps is large.
name: primitive_m4
scene:
  kind: primitive_m4
  r: 65.0e-6
  h_start_r: -1.9
module:
  E: 100.0e6
  mu: 0.0
  ks_ratio: 0.3
  mass: 0.69e-9
actuation:
  tau: 16.0e-12
dem:
  damping: 0.3
  dt_safety: 0.9
  mass_scale: 1.0
program:
  kind: lifting
  dH_start_r: 0.02
  dH_end_r: 1.7
  n_points: 15
  back_r: 0.002
  speed: 0.05
  creep_s0: 2.5
  creep_steps: 3000
  unbalanced_tol: 1.0e-4
  force_rtol: 1.0e-4
  check_every: 100
  max_relax_steps: 3000000
  average_steps: 100
