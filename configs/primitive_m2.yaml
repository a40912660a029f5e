# Sec. 2.2, mechanism M-II (our reading; Fig. 2 is not available): fixed column B, two
# active modules A1 (on B_0) and A2 (on B_1) rolling up B the same way, A1 pushes A2, A2
# pushes the module C of a second frame (k = 1), moved vertically and measured. Frictionless;
# reference: the rigid linkage (catomenv.linkage), equal to 2 f_I(h) of Eq. (16) at mu = 0.
# One attachment: h = h_start + dH from -1.0 r to 0.96 r (range [-h0, 2r - h0)).
name: primitive_m2
scene:
  kind: primitive_m2
  r: 65.0e-6
  h_start_r: -1.0        # initial h (units of r); h = 0 is the straight column
  column_above: 2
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
  dH_end_r: 1.96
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
