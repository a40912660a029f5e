# Sec. 2.2, mechanism M-V (our reading; Fig. 2 is not available): active module A between
# columns B (fixed) and D (moved up, measured), 4r apart, weakly attached to both (rolls on
# both without slip). Rigidly mobile only at this collinear configuration: D moves twice as
# fast as A and F = tau/2r (velocity-level virtual work, catomenv.linkage). In the DEM the
# weak bonds stretch by ~ h^2/8r and pull D back by ~ kn h^3/64r^2 (-0.34 % at 0.004 r),
# so the stroke is tiny (dH_end_r <= 0.005). Frictionless.
name: primitive_m5
scene:
  kind: primitive_m5
  r: 65.0e-6
  h_start_r: 0.0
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
  dH_start_r: 0.0005
  dH_end_r: 0.004
  n_points: 8
  back_r: 0.002
  speed: 0.05
  creep_s0: 2.5
  creep_steps: 3000
  unbalanced_tol: 1.0e-4
  force_rtol: 1.0e-4
  check_every: 100
  max_relax_steps: 200000
  average_steps: 100
