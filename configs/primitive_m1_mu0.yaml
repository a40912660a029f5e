# Frictionless variant. Appendix A.1, mechanism M-I (k = 1): fixed column B, active module A weakly attached to it
# under torque tau, module C of a second frame at horizontal distance 2kr = 2r, moved only
# vertically. One attachment: local h from -1.0 r to 0.96 r (the range is [-h0, 2r - h0),
# h0 = 1.0176 r). Reference: Yade reaches 0.55 % vs Eq. (16) at mu = 0.2 with these settings.
name: primitive_m1_mu0
scene:
  kind: primitive_m1
  r: 65.0e-6
  h_start_r: -1.0        # initial local h of Eq. (16), units of r
  column_below: 2
  column_above: 2        # climbing room: dH_end_r up to 2 * column_above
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
  kind: lifting_yield
  dH_start_r: 0.02
  dH_end_r: 1.96
  n_points: 25
  back_r: 0.002
  speed: 0.05
  creep_s0: 2.5
  creep_steps: 3000
  creep_profile: smooth  # final approach v ~ sin^2 (Yade's move profile); linear: constant speed
  unbalanced_tol: 1.0e-4
  force_rtol: 1.0e-4
  check_every: 100
  max_relax_steps: 200000
  average_steps: 100
