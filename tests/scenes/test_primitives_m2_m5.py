"""Primitives M-II..M-V (Sec. 2.2): rigid planar linkage vs the paper's closed forms, and
the frictionless DEM quasi-static force, power balance and kinematics vs the linkage."""

import math

import numpy as np
import pytest

from catomenv import analytic as an
from catomenv.config import config_from_dict
from catomenv.errors import ConfigError
from catomenv.linkage import Contact, Linkage, Orbit, instantaneous_force
from catomenv.measure.quasistatic import Approach, QuasiStaticDriver, analytic_columns
from catomenv.physics import DEMParams, Simulation
from catomenv.scenes import build_scene, min_gap
from catomenv.scenes.primitives import (
    build_m2,
    build_m4,
    build_m5,
    m2_linkage,
    m3_linkage,
    m4_h_min,
    m4_linkage,
    m5_force,
    primitive_reference,
)

R = 65e-6
TAU = 16e-12


def _mi_linkage(k, tau=TAU):
    L = 2 * k * R
    return Linkage(
        [Orbit("B", (0.0, 0.0), L, tau)],
        [Contact("sphere", 0, frame="C", point=(L, 2 * R), dist=2 * R)],
        moved="C",
    )


# ------------------------------------------------------------------ linkage vs closed forms
@pytest.mark.parametrize("k", [1.0, an.K_PUMP])
def test_linkage_reproduces_eq16_frictionless(k):
    lo, hi = an.h_range_I(R, k)
    hs = np.linspace(lo + 1e-3 * R, hi - 0.05 * R, 9)
    a0, _ = an.mi_angles(hs[0], R, k)
    p = _mi_linkage(k).path(hs, [a0 + 0.05])  # Newton from a perturbed start
    ref = an.f_I(hs, R, TAU, 0.0, 1, k)
    assert np.max(np.abs(p["F"] / ref - 1)) < 1e-8  # multiplier form
    assert np.max(np.abs(p["F_fd"] / ref - 1)) < 1e-8  # sum tau dphi/dh, central differences
    assert np.allclose(p["theta"][:, 0], an.mi_angles(hs, R, k)[0], atol=1e-10)
    # the comparison discriminates: another k or the opposite torque is far off
    other = _mi_linkage(0.9 if k == 1.0 else 1.0).solve(0.0, [0.0]).F
    assert abs(other / an.f_I(0.0, R, TAU, 0.0, 1, k) - 1) > 1e-2
    assert _mi_linkage(k, -TAU).solve(hs[3], [a0]).F < 0


@pytest.mark.parametrize("Nz", [2, 3])
def test_linkage_reproduces_eq25_frictionless(Nz):
    worst = 0.0
    for h in np.linspace(-0.95 * R, 0.95 * R, 11):
        lk = m3_linkage(Nz, h, R, TAU)
        g = an.pump_angles(h, R, Nz)
        s, side = g["s"].ravel(), np.where(np.arange(Nz) % 2 == 0, 1, -1)
        th = np.where(side > 0, math.pi - np.arcsin(s), np.arcsin(s)) + 0.02
        sol = lk.solve(h, th)
        assert sol.stable and np.all(sol.N > 0)
        worst = max(worst, abs(sol.F / an.f_III(h, R, TAU, Nz, 0.0, 1) - 1))
        # contact forces are the N_i of the recursion (25)
        assert np.allclose(sol.N, an.pump_normal_forces(h, R, TAU, Nz), rtol=1e-8)
    assert worst < 1e-8
    dH = np.array([0.1, 0.5]) * R
    assert np.allclose(
        [m3_linkage(Nz, d, R, TAU).solve(d, _pump_theta(Nz, d)).F for d in dH],
        an.pump_force(dH, R, TAU, Nz),
        rtol=1e-8,
    )


def _pump_theta(Nz, h):
    s = an.pump_angles(h, R, Nz)["s"].ravel()
    side = np.where(np.arange(Nz) % 2 == 0, 1, -1)
    return np.where(side > 0, math.pi - np.arcsin(s), np.arcsin(s))


def test_m2_linkage_is_twice_mi():
    hs = np.linspace(-1.0, 0.96, 8) * R
    F = primitive_reference("primitive_m2", hs, R, TAU)
    assert np.allclose(F, 2 * an.f_I(hs, R, TAU, 0.0, 1, 1.0), rtol=1e-8)
    p = m2_linkage(R, TAU).path(hs, [an.mi_angles(hs[0], R, 1.0)[0]] * 2)
    assert np.allclose(p["F_fd"], F, rtol=1e-7)
    assert np.all(p["N"] > 0)


def test_m4_mirror_stable_only_before_the_straight_column():
    lk = m4_linkage(R, TAU)
    for h, want in ((-1.5 * R, True), (-0.3 * R, True), (0.3 * R, False)):
        p = math.asin(h / (4 * an.K_PUMP * R))
        s = lk.solve(h, [math.pi - p + 0.01, -p])
        assert s.N[0] > 0
        assert s.stable is want
        assert bool(s.hessian_eigs[0] > 0) is want
        # torque balance with equal torques: point-symmetric about the contact midpoint
        mid = 0.5 * (s.pos[0] + s.pos[1])
        assert np.allclose(mid, [0.0, R + 0.5 * h], atol=1e-12 * R)
    hs = np.linspace(m4_h_min(R) + 0.01 * R, -0.1 * R, 6)
    pp = lk.path(hs, [math.pi + 0.6, 0.6])
    assert pp["stable"].all()
    assert np.allclose(pp["F"], pp["F_fd"], rtol=1e-7)
    assert np.allclose(pp["F"], primitive_reference("primitive_m4", hs, R, TAU), rtol=1e-10)
    with pytest.raises(ConfigError, match="h must lie"):
        primitive_reference("primitive_m4", [0.2 * R], R, TAU)


def test_m5_instantaneous_virtual_work():
    F = m5_force(R, TAU)
    assert np.isclose(F, TAU / (2 * R), rtol=1e-12)
    rolls = [(0, (0.0, 0.0), (-R, 0.0)), (0, (0.0, 1.0), (R, 0.0))]
    _, v = instantaneous_force([(2 * R, 0.0)], [TAU], rolls, [])
    assert np.allclose(v[0], [0.0, 0.5, 1 / (2 * R)])  # A at half D's speed
    with pytest.raises(ConfigError, match="instantaneous"):
        primitive_reference("primitive_m5", [0.02 * R], R, TAU)


# ------------------------------------------------------------------ DEM vs linkage
def _stroke(scene, targets, max_relax=200000):
    ap = Approach(max_relax_steps=max_relax)
    drv = QuasiStaticDriver(scene, damping=0.3, dt_safety=0.9, approach=ap, track_energy=True)
    a = drv.approach
    drv.relax(10 * a.unbalanced_tol, 10 * a.force_rtol)
    pts, e, pos = [], [], []
    for t in targets:
        pts.append(drv.increment(t - drv.dH))
        e.append(drv.sim.energy()["torque_work"])
        pos.append(drv.sim.bodies.pos[scene.active_ids].copy())
    dH = np.array([p.dH for p in pts])
    F = np.array([p.force for p in pts])
    assert all(p.converged for p in pts)
    return dH, F, np.array(e), np.array(pos), drv


def _simpson(y, x):
    h = np.diff(x)
    assert y.size % 2 == 1 and np.allclose(h, h[0], rtol=1e-6)
    return h[0] / 3 * (y[0] + y[-1] + 4 * y[1:-1:2].sum() + 2 * y[2:-1:2].sum())


def _check_power(dH, F, e, tol):
    """Work of the torques (DEM ledger) = work on the moved frame (Simpson of F dH)."""
    w_frame = _simpson(F, dH)
    w_tau = e[-1] - e[0]
    assert abs(w_tau / w_frame - 1) < tol, (w_tau, w_frame)


def test_m2_dem_matches_linkage_and_balances_power():
    h0 = -1.0 * R
    s = build_m2(h0, r=R)
    assert min_gap(s.bodies) > -1e-9 * R
    dH, F, e, _, _ = _stroke(s, np.linspace(0.1, 1.9, 5) * R)
    ref = primitive_reference("primitive_m2", h0 + dH, R, TAU)
    assert np.max(np.abs(F / ref - 1)) < 1e-4  # measured 1.7e-6
    _check_power(dH, F, e, 5e-3)


def test_m4_dem_matches_linkage_and_balances_power():
    h0 = -1.9 * R
    s = build_m4(h0, r=R)
    assert min_gap(s.bodies) > -1e-9 * R
    sim = Simulation(s.bodies, s.materials, DEMParams())
    for n, a in enumerate(s.active_ids):  # A1 bonds to C only, A2 to D only
        assert list(sim.weak_partners(a)) == sorted(s.attached_ids[n])
    dH, F, e, pos, drv = _stroke(build_m4(h0, r=R), np.linspace(0.1, 1.5, 5) * R, 3_000_000)
    ref = primitive_reference("primitive_m4", h0 + dH, R, TAU)
    assert np.max(np.abs(F / ref - 1)) < 3e-3  # measured 8.2e-4
    _check_power(dH, F, e, 5e-3)
    # the DEM settles at the linkage's (torque-balance) equilibrium: stable, but along the
    # soft mode (both modules shifted together) slowly; the force is insensitive to it
    sol = m4_linkage(R, TAU).solve(h0 + dH[-1], [math.pi + 0.1, 0.1])
    assert sol.stable
    off0 = np.abs(pos[-1][:, [0, 2]] - sol.pos).max()
    drv.sim.step(1_200_000)
    off1 = np.abs(drv.sim.bodies.pos[drv.scene.active_ids][:, [0, 2]] - sol.pos).max()
    assert off1 < 2e-3 * R and off1 < 0.2 * off0  # measured 0.025 r -> 0.0008 r
    assert abs(drv.wall_force() / sol.F - 1) < 1e-3


def test_m5_dem_matches_instantaneous_force_and_kinematics():
    s = build_m5(r=R)
    a = s.active_ids[0]
    x0 = s.bodies.pos[a].copy()
    dH, F, e, pos, _ = _stroke(s, np.linspace(0.0005, 0.003, 5) * R)
    ref = TAU / (2 * R)
    assert np.max(np.abs(F / ref - 1)) < 3e-3  # measured 1.5e-3 at 0.003 r (weak-bond stretch)
    # the deviation is the elastic locking -kn h^3/64r^2 (kn = E r), not noise
    kn = s.meta["E"] * R
    assert np.allclose(F - ref, -kn * dH**3 / (64 * R**2), atol=3e-4 * ref)
    _check_power(dH, F, e, 5e-3)
    # D moves twice as fast as A relative to B; A turns by dH / 2r
    dz = pos[:, 0, 2] - x0[2]
    assert np.allclose(dz / dH, 0.5, rtol=1e-4)  # measured 1e-8
    assert np.allclose((e[1:] - e[0]) / TAU, (dH[1:] - dH[0]) / (2 * R), rtol=1e-4)


# ------------------------------------------------------------------ configs and columns
def _cfg(kind, **scene):
    prog = {"kind": "lifting", "dH_start_r": 0.0, "dH_end_r": 0.004, "n_points": 3}
    return config_from_dict({"name": kind, "scene": {"kind": kind, **scene}, "program": prog})


def test_new_kinds_dispatch_and_reference_columns():
    for kind, hs in (("primitive_m2", -0.5), ("primitive_m4", -1.0), ("primitive_m5", 0.0)):
        cfg = _cfg(kind, h_start_r=hs)
        sc = build_scene(cfg)
        assert sc.kind == kind and sc.n_active == sc.n_active_analytic
        dH = np.array([0.0, 0.002, 0.004]) * R
        cols = analytic_columns(cfg, dH)
        ref = primitive_reference(kind, hs * R + dH, R, TAU)
        assert np.array_equal(cols["analytic_frictionless_N"], ref)
        assert np.array_equal(cols["analytic_lifting_N"], ref)
        fr = analytic_columns(cfg.with_overrides({"module.mu": 0.1}), dH)
        assert np.all(np.isnan(fr["analytic_lifting_N"]))  # no rigid formula with friction
        assert np.array_equal(fr["analytic_frictionless_N"], ref)


def test_new_kinds_validate_ranges():
    with pytest.raises(ConfigError, match="h_start_r"):
        _cfg("primitive_m4", h_start_r=0.0)  # the mirror is unstable for h >= 0
    with pytest.raises(ConfigError, match="h_start_r"):
        _cfg("primitive_m5", h_start_r=0.1)
    with pytest.raises(ConfigError, match="dH_end_r"):
        config_from_dict({"scene": {"kind": "primitive_m5", "h_start_r": 0.0},
                          "program": {"dH_end_r": 0.1}})  # fmt: skip
    with pytest.raises(ConfigError, match="dH_end_r"):
        config_from_dict({"scene": {"kind": "primitive_m4", "h_start_r": -1.9},
                          "program": {"dH_end_r": 1.85}})  # fmt: skip
    with pytest.raises(ConfigError, match="h_start"):
        build_m4(0.5 * R, r=R)


@pytest.mark.parametrize("h_r, stable", [(-0.3, True), (0.3, False)])
def test_m4_dem_mirror_stability_matches_linkage(monkeypatch, h_r, stable):
    import catomenv.scenes.primitives as prim

    monkeypatch.setattr(prim, "M4_H_MAX_R", 1.0)  # allow the unstable side, h > 0
    h = h_r * R
    s = build_m4(h, r=R)
    p = math.asin(h / (4 * an.K_PUMP * R))
    sol = m4_linkage(R, TAU).solve(h, [math.pi - p, -p])
    assert sol.stable is stable
    drv = QuasiStaticDriver(s, damping=0.3, dt_safety=0.9)
    drv.sim.bodies.vel[s.active_ids, 2] = -1e-4  # a kick along the soft mode
    drv.sim.step(800_000)
    off = np.abs(drv.sim.bodies.pos[s.active_ids][:, [0, 2]] - sol.pos).max()
    # measured: 3.5e-7 r (back at the equilibrium) and 1.02 r (ran away)
    assert (off < 1e-4 * R) if stable else (off > 0.1 * R)


def test_config_ranges_agree_with_the_builders():
    import catomenv.config as c
    import catomenv.scenes.primitives as prim

    assert c.M5_MAX_STROKE_R == prim.M5_MAX_STROKE_R
    assert c.M4_H_START_R[1] == prim.M4_H_MAX_R
    assert np.isclose(c.M4_H_START_R[0], m4_h_min(R) / R, atol=1e-4)
    assert c.M4_H_START_R[0] * R >= m4_h_min(R)  # the config never admits an invalid start
