"""Tests of catomenv.analytic against geometry and kinematics built independently here.

Nothing below re-uses the paper's closed forms to check themselves: positions of module
centres are found from circle intersections / bisection, velocities by finite
differences, forces from power balances with Coulomb friction, module counts by walking
over a model of the actuator's lattice.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from catomenv import analytic as A
from catomenv.errors import ConfigError

R = 65e-6  # m
TAU = 16e-12  # N m
KP = math.sqrt(3.0) / 2.0


def cross_z(w, v):
    """omega z-hat x v for planar vectors v (..., 2)."""
    return np.stack([-w * v[..., 1], w * v[..., 0]], axis=-1)


# ------------------------------------------------------------------ M-I kinematics
def mi_kinematics(alpha, k, r=1.0):
    """Independent M-I geometry, Fig. 21: B at the origin, A on the circle of radius 2kr
    around B, C on the vertical line x = 2kr, |AC| = 2r, C above A."""
    A_ = 2 * k * r * np.stack([np.cos(alpha), np.sin(alpha)], axis=-1)
    yC = A_[..., 1] + np.sqrt((2 * r) ** 2 - (2 * k * r - A_[..., 0]) ** 2)
    C = np.stack([np.full_like(yC, 2 * k * r), yC], axis=-1)
    return A_, C


def mi_force_power_balance(alpha, k, mu, eps, r=1.0, tau=1.0, d=1e-7):
    """f on C from the power balance of A (rolls without slip on fixed B, so the reaction of
    B does no work) with Coulomb friction against the actual slip at the A-C contact."""
    Ap, Cp = mi_kinematics(alpha + d, k, r)
    Am, Cm = mi_kinematics(alpha - d, k, r)
    A0, C0 = mi_kinematics(alpha, k, r)
    vA = (Ap - Am) / (2 * d)  # per unit d(alpha)
    vC = (Cp - Cm) / (2 * d)
    omega = 2.0  # rolling without slip on B: dphi = 2 dalpha (any k)
    n = (C0 - A0) / np.linalg.norm(C0 - A0, axis=-1, keepdims=True)
    vA_c = vA + cross_z(omega, r * n)  # material point of A at the contact
    slip = vC - vA_c  # C relative to A (tangential)
    s = slip / np.linalg.norm(slip, axis=-1, keepdims=True)
    Fdir = n - eps * mu * s  # force of A on C per unit N
    den = np.sum(Fdir * vA_c, axis=-1)
    N = tau * omega / den
    f = N * Fdir[..., 1]
    h = C0[..., 1] - 2 * r
    hdot = vC[..., 1]
    wedged = (den <= 0) | (f <= 0)
    return h, np.where(wedged, np.inf, f), hdot, np.linalg.norm(slip, axis=-1)


def test_h0_from_the_geometry_of_fig4():
    # At the first attachment A touches B (0,0) and the fixed module below it, B' (0,-2r):
    # intersect the two circles of radius 2r; C sits on x = 2r at distance 2r above A.
    r = R
    ym = -r  # the circles around (0,0) and (0,-2r) meet at y = -r
    xa = math.sqrt((2 * r) ** 2 - ym**2)
    yc = ym + math.sqrt((2 * r) ** 2 - (2 * r - xa) ** 2)
    # A level with B: A = (2r, 0), C = (2r, 2r). h0 = travel of C between the two.
    travel = 2 * r - yc
    assert travel == pytest.approx(A.h0(r), rel=1e-12)
    assert travel / r == pytest.approx(3 - math.sqrt(4 * math.sqrt(3) - 3), rel=1e-12)
    assert A.h_range_I(r)[0] == pytest.approx(-travel, rel=1e-12)
    # the upper end is the alignment of B, A, C: |BC| = 4r with C on x = 2r
    assert A.h_range_I(r)[1] == pytest.approx(math.sqrt(16 * r * r - 4 * r * r) - 2 * r)
    # Eq. (2) starts and ends a cycle at the reattachment: h1 jumps at dH = 2r - h0
    d = 2 * r - travel
    h1a, _ = A.h_groups(d * (1 - 1e-9), r)
    h1b, _ = A.h_groups(d * (1 + 1e-9), r)
    assert h1a == pytest.approx(2 * r - travel, rel=1e-6)
    assert h1b == pytest.approx(-travel, rel=1e-6)


@pytest.mark.parametrize("k", [1.0, KP])
def test_mi_angles_match_independent_geometry(k):
    lo, hi = A.alpha_range_I(k)
    alpha = np.linspace(lo, hi, 301)[:-1]
    A_, C = mi_kinematics(alpha, k, R)
    h = C[:, 1] - 2 * R
    a2, b2 = A.mi_angles(h, R, k)
    beta = np.arctan2(C[:, 1] - A_[:, 1], C[:, 0] - A_[:, 0])
    np.testing.assert_allclose(a2, alpha, atol=1e-7)
    np.testing.assert_allclose(b2, beta, atol=1e-7)


@pytest.mark.parametrize("k", [1.0, KP])
def test_f_I_frictionless_equals_virtual_work(k):
    lo, hi = A.alpha_range_I(k)
    alpha = np.linspace(lo + 1e-3, hi - 1e-2, 200)
    d = 1e-6
    _, Cp = mi_kinematics(alpha + d, k, R)
    _, Cm = mi_kinematics(alpha - d, k, R)
    _, C0 = mi_kinematics(alpha, k, R)
    dh_dalpha = (Cp[:, 1] - Cm[:, 1]) / (2 * d)
    f_vw = TAU * 2.0 / dh_dalpha  # tau * dphi/dh with dphi = 2 dalpha
    f = A.f_I(C0[:, 1] - 2 * R, R, TAU, 0.0, 1, k)
    np.testing.assert_allclose(f, f_vw, rtol=1e-6)
    # at alpha = 0 (A level with B, C straight above A) dh = 2kr dalpha: f = tau/(k r)
    assert A.f_I(0.0, R, TAU, 0.0, 1, k) == pytest.approx(TAU / (k * R), rel=1e-12)


@pytest.mark.parametrize("mu", [0.05, 0.2, 0.4])
@pytest.mark.parametrize("k", [1.0, KP])
def test_f_I_friction_equals_power_balance_and_ordering(mu, k):
    lo, hi = A.alpha_range_I(k)
    alpha = np.linspace(lo + 1e-3, hi - 1e-3, 240)
    for eps in (1, -1):
        h, f_ind, _, _ = mi_force_power_balance(alpha, k, mu, eps, r=R, tau=TAU)
        f = A.f_I(h, R, TAU, mu, eps, k)
        fin = np.isfinite(f_ind)
        if eps == 1:
            assert fin.all()  # the lifting force is never wedged (Appendix A.1.2)
        a0 = A.wedging_alpha_I(mu, k)
        near = np.abs(alpha - a0) < 2e-3
        np.testing.assert_array_equal(np.isfinite(f)[~near], fin[~near])
        np.testing.assert_allclose(f[fin & ~near], f_ind[fin & ~near], rtol=1e-6)
        if eps == -1:
            # wedging interval alpha >= alpha_0 of Eq. (21)
            assert not np.isfinite(f[alpha > a0 + 2e-3]).any()
            assert np.isfinite(f[alpha < a0 - 2e-3]).all()
            assert lo < a0 < hi
    h = mi_kinematics(alpha, k, R)[1][:, 1] - 2 * R
    fp = A.f_I(h, R, TAU, mu, 1, k)
    f0 = A.f_I(h, R, TAU, 0.0, 1, k)
    fm = A.f_I(h, R, TAU, mu, -1, k)
    assert np.all(fp < f0) and np.all(f0 < fm)
    assert np.all(fp > 0)


def test_wedging_alpha_monotone_in_mu():
    mus = np.array([0.0, 0.05, 0.1, 0.2, 0.4, 0.8])
    a0 = A.wedging_alpha_I(mus)
    assert np.all(np.diff(a0) < 0)
    assert a0[0] == pytest.approx(A.alpha_range_I(1.0)[1])


@pytest.mark.parametrize("k", [1.0, KP])
def test_sliding_path_I_from_kinematics(k):
    lo, hi = A.alpha_cycle(k)
    alpha = np.linspace(lo, hi, 4001)
    _, _, _, slip = mi_force_power_balance(alpha, k, 0.0, 1, r=1.0)
    # slip is per unit alpha; trapezoid of |slip| d(alpha) over the circumference 2 pi r
    d_ind = np.sum(0.5 * (slip[1:] + slip[:-1]) * np.diff(alpha)) / (2 * math.pi)
    assert A.sliding_path_I(k) == pytest.approx(d_ind, rel=1e-5)
    if k == 1.0:
        assert round(d_ind, 2) == 0.33  # paper: d_I ~ 0.33


# ------------------------------------------------------------- pump column kinematics
def track_point(y, side, k, r):
    """Centre of an active module at height y on a wall of fixed modules at heights 2rj,
    at planar distance 2kr from the nearest one (the one it is attached to). side 0: left
    wall at x = 0; side 1: right wall at x = 4kr (walls 2 x 2kr apart, Fig. 23)."""
    j = np.floor(y / (2 * r) + 0.5)  # the nearest fixed module; ties go to the higher one
    dy = y - 2 * r * j
    dx = np.sqrt((2 * k * r) ** 2 - dy**2)
    x = dx if side == 0 else 4 * k * r - dx
    theta = np.arcsin(dy / (2 * k * r)) + 2 * math.asin(1 / (2 * k)) * j  # unwrapped climb
    return np.stack([x, y], axis=-1), theta, j


def build_column(H, n, k=KP, r=1.0):
    """Centres, unwrapped climbing angles and attachments of an n-module column whose top
    module touches a wall at height H (top module on the left wall, A_n centre at H - r).
    Each lower module is found by bisection: on the opposite track, 2r below its upper
    neighbour (the lower of the two intersections)."""
    H = np.asarray(H, dtype=float)
    P = np.empty((n,) + H.shape + (2,))
    TH = np.empty((n,) + H.shape)
    J = np.empty((n,) + H.shape)
    P[-1], TH[-1], J[-1] = track_point(H - r, 0, k, r)
    for i in range(n - 2, -1, -1):
        side = (n - 1 - i) % 2
        up = P[i + 1]
        lo = up[..., 1] - 2.3 * r
        hi = up[..., 1] - 1.5 * r
        for _ in range(70):
            mid = 0.5 * (lo + hi)
            q, _, _ = track_point(mid, side, k, r)
            far = np.linalg.norm(q - up, axis=-1) > 2 * r
            lo = np.where(far, mid, lo)
            hi = np.where(far, hi, mid)
        P[i], TH[i], J[i] = track_point(0.5 * (lo + hi), side, k, r)
    return P, TH, J


def column_forces_power_balance(H, n, mu, direction, taus, k=KP, r=1.0, d=1e-7):
    """N_i from the power balance of each module (Coulomb friction against the actual slip,
    the rolling contacts with the walls do no work). Returns (N, wall force, valid mask)."""
    Pp, THp, Jp = build_column(H + d, n, k, r)
    Pm, THm, Jm = build_column(H - d, n, k, r)
    P0, _, J0 = build_column(H, n, k, r)
    valid = np.all((Jp == Jm) & (Jp == J0), axis=0)
    V = (Pp - Pm) / (2 * d)  # centre velocities per unit wall rise
    climb = 2 * (THp - THm) / (2 * d)  # rotation rate in the climbing direction
    sgn = np.array([1.0 if (n - 1 - i) % 2 == 0 else -1.0 for i in range(n)])  # CCW on left
    shp = (n,) + (1,) * np.ndim(H)
    omega = sgn.reshape(shp) * climb  # signed (CCW > 0) angular velocity
    N = np.zeros((n,) + np.shape(H))
    F_prev = np.zeros(np.shape(H) + (2,))
    nprev = None  # unit normal of the contact below the current module
    wedged = np.zeros(np.shape(H), dtype=bool)
    for i in range(n):
        if i < n - 1:
            nvec = P0[i + 1] - P0[i]
            nvec = nvec / np.linalg.norm(nvec, axis=-1, keepdims=True)
            v_up = V[i + 1] + cross_z(omega[i + 1], -r * nvec)
        else:
            nvec = np.zeros_like(P0[i])
            nvec[..., 1] = 1.0
            v_up = np.zeros_like(P0[i])
            v_up[..., 1] = 1.0  # the wall rises with H
        v_top = V[i] + cross_z(omega[i], r * nvec)
        slip = v_up - v_top
        sn = np.linalg.norm(slip, axis=-1, keepdims=True)
        s = slip / np.where(sn > 0, sn, 1.0)
        Fdir = nvec - direction * mu * s
        power_in = taus[i] * climb[i]
        if i > 0:
            v_bot = V[i] + cross_z(omega[i], -r * nprev)
            power_in = power_in + np.sum(F_prev * v_bot, axis=-1)
        den = np.sum(Fdir * v_top, axis=-1)
        Ni = power_in / np.where(den > 0, den, 1.0)
        wedged |= (den <= 0) | (Ni <= 0)
        N[i] = np.where(wedged, np.inf, Ni)
        F_prev = np.where(wedged[..., None], 0.0, Ni[..., None] * Fdir)
        nprev = nvec
    return N, N[-1], valid


def test_pump_geometry_matches_independent_column():
    n = 5
    h = np.linspace(-0.999, 0.999, 157)
    P, TH, J = build_column(h + 1.0, n)
    g = A.pump_angles(h, 1.0, n)
    # alpha_i relative to the attached module, from the independent column
    for i in range(n):
        dy = P[i][:, 1] - 2 * J[i]
        np.testing.assert_allclose(g["s"][i], dy / (2 * KP), atol=1e-9)
    # w_i of Eq. (28): A_i's fixed module is one level above A_{i-1}'s, or the same
    for i in range(1, n):
        np.testing.assert_allclose(g["w"][i], (J[i] - J[i - 1]) / KP, atol=1e-12)


def test_pump_s_min_is_the_reattachment_of_the_lower_module():
    k = KP
    smin = A.pump_s_min(k)
    c = math.sqrt(1 - smin**2)
    s_prev_far, _ = A._mapdown(np.float64(smin), c, 1 / k, k)  # before A_{i-1} reattaches
    s_prev_near, _ = A._mapdown(np.float64(smin), c, 0.0, k)  # after
    assert s_prev_far == pytest.approx(1 / (2 * k), abs=1e-12)
    assert s_prev_near == pytest.approx(-1 / (2 * k), abs=1e-12)


def test_f_III_single_module_by_hand():
    # One module on the left wall: centre (2kr cos a, 2kr sin a), sin a = h/2kr, turning at
    # 2 da; the wall rises by dH = 2kr cos a da, so frictionless F = tau/(k r cos a). With
    # friction the top point slides horizontally at 2r da (1 + k sin a) past the wall:
    # tau 2 da = F dH + mu F 2r da (1 + k sin a).
    h = np.linspace(-0.99, 0.99, 41) * R
    a = np.arcsin(h / (2 * KP * R))
    for mu, dirn in [(0.0, 1), (0.1, 1), (0.1, -1), (0.3, -1)]:
        hand = TAU / (R * (KP * np.cos(a) + dirn * mu * (1 + KP * np.sin(a))))
        np.testing.assert_allclose(A.f_III(h, R, TAU, 1, mu, dirn), hand, rtol=1e-12)


@pytest.mark.parametrize("n, idle", [(2, False), (3, False), (3, True)])
def test_f_III_frictionless_equals_virtual_work(n, idle):
    rng = np.random.default_rng(n)
    taus = TAU * rng.uniform(0.5, 1.5, n)
    if idle:
        taus[1:] = 0.0  # only the bottom module drives (a per-module schedule)
    h = np.linspace(-0.995, 0.995, 199)
    d = 1e-7
    _, THp, Jp = build_column(h + 1.0 + d, n)
    _, THm, Jm = build_column(h + 1.0 - d, n)
    ok = np.all(Jp == Jm, axis=0)
    # total torque power / wall velocity: F = sum tau_i dphi_i/dH, dphi = 2 dtheta
    F_vw = np.sum(taus[:, None] * 2 * (THp - THm) / (2 * d), axis=0) / R
    F = A.f_III(h * R, R, TAU, n, 0.0, 1, taus=taus)
    assert ok.sum() > 150
    np.testing.assert_allclose(F[ok], F_vw[ok], rtol=2e-6)
    # each module climbs: all dtheta/dH > 0 in the lifting motion
    assert np.all((THp - THm)[:, ok] > 0)


@pytest.mark.parametrize("n", [2, 3, 4])
def test_f_III_friction_equals_power_balance(n):
    """The recursion (25) with the sliding directions of Eqs. (30)-(32) against per-module
    power balances with Coulomb friction opposing the actual slip velocities."""
    h = np.linspace(-0.995, 0.995, 161)
    taus = np.full(n, 1.0)
    for mu in (0.04, 0.2):
        for dirn in (1, -1):
            N_ind, F_ind, ok = column_forces_power_balance(h + 1.0, n, mu, dirn, taus)
            N = A.pump_normal_forces(h, 1.0, 1.0, n, mu, dirn)
            # exclude points within the finite-difference step of a sliding reversal
            flip = np.zeros_like(ok)
            for dd in (-2e-6, 2e-6):
                e1 = A.pump_sliding_signs(np.clip(h + dd, -1, 1), 1.0, n, dirn)
                flip |= np.any(e1 != A.pump_sliding_signs(h, 1.0, n, dirn), axis=0)
            sel = ok & ~flip
            assert sel.sum() > 120
            np.testing.assert_allclose(N[:, sel], N_ind[:, sel], rtol=1e-5)
        lift = A.f_III(h, 1.0, 1.0, n, mu, 1)
        free = A.f_III(h, 1.0, 1.0, n, 0.0, 1)
        yld = A.f_III(h, 1.0, 1.0, n, mu, -1)
        assert np.all(lift < free) and np.all(free < yld)


def test_sliding_path_III_from_kinematics():
    # slip between A_1 and A_2 over one cycle of the wall, |slip| integrated over the wall
    # rise and divided by the circumference 2 pi r (Eq. (33))
    n, r, d = 2, 1.0, 1e-7
    H = np.linspace(-1 + 1e-6, 1 - 1e-6, 8001) + 1.0
    Pp, THp, Jp = build_column(H + d, n)
    Pm, THm, Jm = build_column(H - d, n)
    P0, _, _ = build_column(H, n)
    V = (Pp - Pm) / (2 * d)
    climb = (THp - THm) / d
    om = np.array([-1.0, 1.0])[:, None] * climb  # A_1 on the right wall, A_2 on the left
    nv = (P0[1] - P0[0]) / np.linalg.norm(P0[1] - P0[0], axis=-1, keepdims=True)
    slip = (V[1] + cross_z(om[1], -r * nv)) - (V[0] + cross_z(om[0], r * nv))
    sp = np.linalg.norm(slip, axis=-1)
    ok = np.all(Jp == Jm, axis=0)
    dH = np.diff(H)
    seg = 0.5 * (sp[1:] + sp[:-1]) * dH
    seg = np.where(ok[1:] & ok[:-1], seg, 0.0)
    d_ind = seg.sum() / (2 * math.pi * r)
    assert A.sliding_path_III() == pytest.approx(d_ind, rel=2e-3)
    assert abs(d_ind - 0.23) < 0.006  # paper: d_III ~ 0.23


def test_wedging_mu_pump_bounds_wedging():
    mub = A.wedging_mu_pump()
    assert abs(mub - 0.316) < 5e-4  # paper: mu-bar ~ 0.316
    h = np.linspace(-0.999, 0.999, 801)
    for n in (1, 2, 3, 6):
        for dirn in (1, -1):
            Nb = A.pump_normal_forces(h, 1.0, 1.0, n, 0.97 * mub, dirn)
            assert np.isfinite(Nb).all()
    # a little above mu-bar the yield force of a 2-module column wedges somewhere
    _, F_ind, ok = column_forces_power_balance(h + 1.0, 2, 1.03 * mub, -1, np.ones(2))
    assert np.isinf(F_ind[ok]).any()
    assert np.isinf(A.f_III(h, 1.0, 1.0, 2, 1.03 * mub, -1)).any()


# ------------------------------------------------------------ square actuator lattice
def lattice_windows(Nx):
    """Cross-section of Fig. 3: (2Nx+1)^2 columns; ring = Chebyshev distance from the
    centre line. The centre line is full. A column of ring j >= 1 holds windows (active
    modules attached to the next layer towards the centre) iff its inward face-neighbour
    in ring j-1 is a full column (the windows face a full column, Sec. 2.3.1); corners have
    no inward neighbour and are full. Returns a list of (x, y, ring)."""
    full = {(0, 0): True}
    out = []
    for j in range(1, Nx + 1):
        for x in range(-j, j + 1):
            for y in range(-j, j + 1):
                if max(abs(x), abs(y)) != j:
                    continue
                if abs(x) == j and abs(y) == j:
                    full[(x, y)] = True
                    continue
                inward = (x - np.sign(x), y) if abs(x) == j else (x, y - np.sign(y))
                win = full.get(inward, False)
                full[(x, y)] = not win
                if win:
                    out.append((x, y, j))
    return out


def column_modules(Nz, p):
    """Levels (in diameters, 1..Nz) of the active modules of a windowed column at dH = 0:
    below the top fixed module, a window of p - 1 places whose place next to the fixed
    module it pushes holds the active module, then a fixed module, and so on down."""
    levels = []
    z = Nz - 1
    while z >= 1:
        levels.append(z)
        z -= p
    return levels


def brute_force_square(dH, r, Nz, Nx, window):
    """(n1, n2, sum of f_I over all pushing modules) by walking over every active module.

    A module rides with the frame whose window holds it (it pushes that frame by 2r per
    cycle) and rolls along the track column of the other frame, whose last module is at
    the end level. It is attached to the track module whose rolling cycle
    [-h0, 2r - h0) contains it (reattachment when it touches two track modules); on the
    last module it keeps rolling until B, A, C align and then deactivates. Group 2: on the
    last module at or past its level."""
    p = 2 if window == 1 else 3
    hmin, halign = A.h_range_I(r)
    n1 = n2 = 0
    hs = []
    for _x, _y, ring in lattice_windows(Nx):
        levels = column_modules(Nz, p)
        up = ring % 2 == 1  # rings alternate frames: this column rides up or down
        end = Nz  # the last track module, in the coordinate t along the direction of travel
        for lev in levels:
            z_abs = lev if up else Nz + 1 - lev  # a down-riding column is the mirror image
            t = (z_abs if up else Nz + 1 - z_abs) + dH / (2 * r)
            j = math.floor(t - hmin / (2 * r))  # track module whose cycle holds t
            h = (t - j) * 2 * r
            if j >= end:
                j = end
                h = (t - end) * 2 * r
                if h >= halign - 1e-12 * r:
                    continue  # deactivated
                if h >= 0:
                    n2 += 1
                    hs.append(h)
                    continue
            n1 += 1
            hs.append(h)
    return n1, n2, hs


@pytest.mark.parametrize(
    "Nz,Nx,window",
    [(8, 1, 1), (8, 2, 1), (5, 3, 1), (12, 2, 2), (9, 1, 2), (11, 2, 2), (2, 1, 1), (3, 2, 2)],
)
def test_n_groups_against_brute_force_lattice(Nz, Nx, window):
    r = R
    p = 2 if window == 1 else 3
    dH = np.linspace(0, 2 * r * (Nz + p + 1), 400) + 1e-3 * r
    # and just either side of every event: reattachment, entry into group 2, alignment
    hmin, halign = A.h_range_I(r)
    ev = [j + 1 + hmin / (2 * r) for j in range(Nz + 1)]
    ev += [1 + p * j + x for j in range(Nz) for x in (0.0, halign / (2 * r))]
    ev = 2 * r * np.array(ev)
    dH = np.sort(np.concatenate([dH, ev * (1 - 1e-7), ev * (1 + 1e-7)]))
    n1, n2 = A.n_groups(dH, r, Nz, Nx, window)
    F = A.square_force(dH, r, TAU, Nz, Nx, 0.1, 1, window)
    for i, d in enumerate(dH):
        b1, b2, hs = brute_force_square(d, r, Nz, Nx, window)
        assert (n1[i], n2[i]) == (b1, b2), (d / (2 * r), n1[i], n2[i], b1, b2)
        fb = np.sum(A.f_I(np.array(hs), r, TAU, 0.1, 1)) if hs else 0.0
        assert F[i] == pytest.approx(fb, rel=1e-9, abs=1e-30)
    assert len(lattice_windows(Nx)) == 2 * Nx * (Nx + 1)
    # the paper's Eqs. (4)-(5) typed literally, inside the working range (n1 >= 0 and the
    # row in group 2 exists)
    nx, u = 2 * Nx * (Nx + 1), dH / (2 * r)
    rows0 = math.ceil((Nz - 1) / p)
    e4 = nx * (rows0 - np.floor((u + p - 1) / p))
    e5 = nx * np.floor(np.mod(u + p - math.sqrt(3), p) / (p + 1 - math.sqrt(3)))
    work = u < 1 + p * (rows0 - 1)
    np.testing.assert_array_equal(n1[work], e4[work])
    np.testing.assert_array_equal(n2[work], e5[work])
    assert n1[-1] == 0 and n2[-1] == 0  # fully extended: nobody pushes


# ----------------------------------------------------------------- efficiency (8)-(9)
def test_efficiency_frictionless_is_one_and_scalable():
    for n in (1, 3, 16):
        assert A.efficiency_pump(R, TAU, n, 0.0) == pytest.approx(1.0, abs=1e-6)
    assert A.efficiency_square(R, TAU, 8, 2, 0.0, 1) == pytest.approx(1.0, abs=1e-9)
    assert A.efficiency_square(R, TAU, 12, 2, 0.0, 2) == pytest.approx(1.0, abs=1e-9)


def test_efficiency_pump_drops_with_height_and_friction():
    e = [A.efficiency_pump(R, TAU, n, 0.04) for n in (1, 4, 16)]
    assert e[0] > e[1] > e[2] > 0
    m = [A.efficiency_pump(R, TAU, 8, mu) for mu in (0.0, 0.02, 0.04, 0.08)]
    assert np.all(np.diff(m) < 0)


def test_generic_efficiency_matches_sampled_curve():
    dH = np.linspace(0, 2 * R, 4001)
    F = A.pump_force(dH[:-1], R, TAU, 4, 0.04)
    F = np.append(F, F[0])  # periodic closure at dH = 2r
    e = A.efficiency(dH, F / 4, TAU, A.DPHI_PUMP)
    assert e == pytest.approx(A.efficiency_pump(R, TAU, 4, 0.04), rel=2e-3)
    # the square's first cycle as seen through square_force / n_active
    Fs = A.square_force(dH, R, TAU, 8, 2, 0.2, 1, 1) / A.n_active_square(8, 2, 1)
    es = A.efficiency(dH, Fs, TAU, A.DPHI_SQUARE)
    assert es == pytest.approx(A.efficiency_square(R, TAU, 8, 2, 0.2, 1), rel=2e-3)
    assert A.DPHI_SQUARE == pytest.approx(2 * 2 * (math.pi / 6))  # 2 x alpha sweep 60 deg
    assert A.DPHI_PUMP == pytest.approx(2 * (2 * math.asin(1 / (2 * KP))))


# ------------------------------------------------------------------------- validation
@pytest.mark.parametrize(
    "call, word",
    [
        (lambda: A.f_I(0.0, -1.0, TAU), "r"),
        (lambda: A.f_I(0.0, R, float("nan")), "tau"),
        (lambda: A.f_I(0.0, R, TAU, -0.1), "mu"),
        (lambda: A.f_I(0.0, R, TAU, 0.1, 0), "eps"),
        (lambda: A.f_I(5 * R, R, TAU), "h"),
        (lambda: A.square_force(0.0, R, TAU, 0, 1), "Nz"),
        (lambda: A.square_force(0.0, R, TAU, 2.5, 1), "Nz"),
        (lambda: A.square_force(0.0, R, TAU, 8, 0), "Nx"),
        (lambda: A.square_force(0.0, R, TAU, 8, 1, window=3), "window"),
        (lambda: A.square_force(-R, R, TAU, 8, 1), "dH"),
        (lambda: A.f_III(0.0, R, TAU, 3, direction=2), "direction"),
        (lambda: A.f_III(0.0, R, TAU, 3, taus=[TAU, TAU]), "taus"),
        (lambda: A.f_III(1.5 * R, R, TAU, 3), "h"),
        (lambda: A.pump_force(0.0, R, TAU, 0), "Nz"),
        (lambda: A.efficiency([0, 1], [1.0], TAU, 1.0), "dH"),
        (lambda: A.wedging_alpha_I(-1.0), "mu"),
    ],
)
def test_bad_inputs_raise_config_error_naming_parameter(call, word):
    with pytest.raises(ConfigError) as e:
        call()
    assert str(e.value).startswith(word)
