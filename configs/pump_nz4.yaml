# Per-point benchmark: a 4-module pump column (mu = 0.04, E = 100 MPa).
name: pump_nz4
scene:
  kind: pump
  r: 65.0e-6
  Nz: 4
  h_start_r: 0.0
  column_below: 1
  column_above: 2
  planar: false
module:
  E: 100.0e6
  mu: 0.04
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
  dH_end_r: 2.0
  n_points: 101
  back_r: 0.002
  speed: 0.5
  creep_s0: 30.0
  creep_steps: 3000
  creep_profile: smooth  # final approach v ~ sin^2 (Yade's move profile); linear: constant speed
  unbalanced_tol: 1.0e-3
  force_rtol: 1.0e-3
  check_every: 200
  max_relax_steps: 100000
  average_steps: 100
