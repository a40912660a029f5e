# Fig. 11 smallest case and the per-point benchmark: 4 x 1 single-window, E = 100 MPa, mu = 0.2.
name: square_4x1_single
scene:
  kind: square
  r: 65.0e-6
  Nz: 4
  Nx: 1
  window: single
module:
  E: 100.0e6
  mu: 0.2
  ks_ratio: 0.3
  mass: 0.69e-9
actuation:
  tau: 16.0e-12
dem:
  damping: 0.3
  dt_safety: 0.8
  mass_scale: 1.0
program:
  kind: lifting_yield
  dH_start_r: 0.0
  dH_end_r: 4.0
  n_points: 41
  back_r: 0.002
  speed: 0.05
  creep_s0: 10.0
  creep_steps: 3000
  creep_profile: smooth  # final approach v ~ sin^2 (Yade's move profile); linear: constant speed
  unbalanced_tol: 1.0e-3
  force_rtol: 1.0e-3
  check_every: 200
  max_relax_steps: 100000
  average_steps: 100
