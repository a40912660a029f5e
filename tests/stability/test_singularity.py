"""The alignment singularity of f_I (alpha -> beta, Appendix A.1.2) run in the DEM.

The M-I primitive of Fig. 21 reduced to its three modules (k = 1): B fixed at the origin,
A weakly attached to B under the torque tau, C at horizontal distance 2r moved vertically.
As C rises, A is squeezed towards the line BC and the rigid force of Eq. (16) diverges
like 1/sin(beta - alpha). Elastic spheres cannot carry more than their springs allow:

* with C at distance |BC| = 4r - delta (delta: the imposed over-closure) the triangle
  inequality |BA| + |AC| >= |BC| gives u_BA + u_AC <= delta for the two overlaps, so the
  normal force on C is at most kn * delta, at every instant and whatever A does; with
  friction mu at A-C the whole contact force is at most sqrt(1 + mu^2) kn delta;
* below a finite over-closure the toggle has no equilibrium any more and A snaps through
  the line. A small-offset model of A (offset y from BC, normal force F = kn/2
  (delta - 2 y^2/L), transverse balance 4 F y / L = tau / r, L = 4r) puts the fold at
  delta_f = (27 tau^2 L / (8 r^2 kn^2))^(1/3) = (13.5 tau^2 / (r kn^2))^(1/3), so the DEM
  force peaks at a finite value of order kn delta_f instead of diverging.
"""

import math

import numpy as np
import pytest

from catomenv import analytic as A
from catomenv.physics import (
    ACTIVE,
    BLOCK_RX,
    BLOCK_RZ,
    BLOCK_Y,
    FIXED,
    WEAK,
    Bodies,
    DEMParams,
    MaterialTable,
    Simulation,
)

R = 65e-6  # m
TAU = 16e-12  # N m
M = 0.69e-9  # kg
E = 100e6  # Pa
KN = E * R  # N/m
UNIT = TAU / R  # N
H_ALIGN = 2.0 * (math.sqrt(3.0) - 1.0) * R  # local h of the alignment (k = 1), m
DELTA_FOLD = (13.5 * TAU**2 / (R * KN**2)) ** (1.0 / 3.0)  # m, see the module docstring


def test_rigid_force_diverges_like_one_over_sin_beta_minus_alpha():
    lo, hi = A.h_range_I(R, 1.0)
    assert hi == pytest.approx(H_ALIGN, rel=1e-12)
    eps = np.array([1e-2, 1e-3, 1e-4, 1e-5, 1e-6])
    h = hi * (1.0 - eps)
    f = A.f_I(h, R, TAU, 0.0, 1)
    alpha, beta = A.mi_angles(h, R, 1.0)
    assert np.all(np.isfinite(f)) and np.all(np.diff(f) > 0)
    assert f[-1] > 500 * UNIT
    # Eq. (16) with mu = 0: f = tau sin(beta) / (r sin(beta - alpha))
    np.testing.assert_allclose(f, UNIT * np.sin(beta) / np.sin(beta - alpha), rtol=1e-6)
    # exactly at the alignment the frictionless force is infinite, not a rounding residue
    assert A.f_I(hi, R, TAU, 0.0, 1) == math.inf
    assert A.f_I(hi, R, TAU, 0.2, -1) == math.inf  # and the yield force is wedged
    # with friction the lifting force stays finite there: den = mu (1 + k) in Eq. (16)
    assert A.f_I(hi, R, TAU, 0.2, 1) == pytest.approx(
        UNIT * (math.sin(math.pi / 3) + 0.2 * math.cos(math.pi / 3)) / (0.2 * 2.0), rel=1e-6
    )


def _c_height(delta):
    """Height of C (m) at horizontal distance 2r from B with |BC| = 4r - delta."""
    return math.sqrt((4.0 * R - delta) ** 2 - (2.0 * R) ** 2)


def _a_between(z_c):
    """Rigid position of A touching both B (origin) and C = (2r, 0, z_c), below the line."""
    c = np.array([2.0 * R, z_c])
    d = float(np.linalg.norm(c))
    off = math.sqrt(4.0 * R * R - d * d / 4.0)
    p = c / 2.0 + off * np.array([c[1], -c[0]]) / d
    return [p[0], 0.0, p[1]]


def _toggle(delta0, mu):
    z = _c_height(delta0)
    b = Bodies.spheres(
        np.array([[0.0, 0.0, 0.0], _a_between(z), [2.0 * R, 0.0, z]]),
        R,
        M,
        E,
        ks_ratio=0.3,
        friction=mu,
        role=[FIXED, ACTIVE, FIXED],
        material=[0, 1, 2],
        index=[1, 0, 0],
        group=[0, -1, 1],
        dynamic=[False, True, False],
        blocked=[0, BLOCK_Y | BLOCK_RX | BLOCK_RZ, 0],
    )
    b.torque[1] = [0.0, -TAU, 0.0]  # rolls A up round B, towards the line BC
    sim = Simulation(b, MaterialTable.from_pairs(3, {(0, 1): WEAK}), DEMParams(dt_safety=0.5))
    assert list(sim.weak_partners(1)) == [0]
    return sim


def _over_closure(sim):
    return 4.0 * R - float(np.linalg.norm(sim.bodies.pos[2] - sim.bodies.pos[0]))


def _drive_to(sim, z, n):
    """Move C (kinematic) to height z in n steps, then stop it."""
    sim.set_velocity([2], [0.0, 0.0, (z - sim.bodies.pos[2, 2]) / (n * sim.dt)])
    sim.step(n)
    sim.set_velocity([2], [0.0, 0.0, 0.0])


def _settle(sim, n=60000):
    sim.step(n)
    assert sim.unbalanced_force() < 1e-5
    return float(sim.reaction_force(1)[2])


@pytest.mark.parametrize("mu", [0.0, 0.3])
def test_dem_force_through_the_alignment_stays_finite_and_elastically_bounded(mu):
    bound_factor = math.sqrt(1.0 + mu * mu)
    # far from the alignment the DEM is the rigid model
    d0 = 1e-2 * R
    sim = _toggle(d0, mu)
    f0 = _settle(sim)
    if mu == 0.0:  # (with friction the settled state is anywhere inside the Coulomb cone)
        assert f0 == pytest.approx(A.f_I(_c_height(d0) - 2 * R, R, TAU, 0.0, 1), rel=5e-3)
    # then C is brought to delta = 1e-3 r, and driven slowly through the alignment height
    # and beyond (quasi-statically: 200 000 steps over 1e-3 r)
    _drive_to(sim, _c_height(1e-3 * R), 20000)
    sim.step(40000)
    z0, z1 = sim.bodies.pos[2, 2], _c_height(0.0) + 2e-5 * R
    n = 200000
    sim.set_velocity([2], [0.0, 0.0, (z1 - z0) / (n * sim.dt)])
    peak, worst, delta_peak = 0.0, 0.0, math.nan
    for _ in range(n // 100):
        sim.step(100)
        delta = _over_closure(sim)
        f = sim.reaction_force(1)
        assert np.all(np.isfinite(f))
        fmag = float(np.linalg.norm(f))
        if delta <= 0.0:
            assert fmag == 0.0  # C out of reach: no force at all
            continue
        worst = max(worst, fmag / (KN * delta))
        if fmag > peak:
            peak, delta_peak = fmag, delta
    assert np.all(np.isfinite(sim.bodies.pos)) and np.all(np.isfinite(sim.bodies.vel))
    assert worst <= bound_factor * (1.0 + 1e-9)  # |F_C| <= sqrt(1 + mu^2) kn delta, always
    assert _over_closure(sim) < 0.0 and float(np.linalg.norm(sim.reaction_force(1))) == 0.0
    if mu == 0.0:
        # the force rose far above the rigid value at the start of the sweep, then stopped:
        # A snapped through near the predicted fold, at a force of order kn delta_f
        assert peak > 3.0 * A.f_I(_c_height(1e-3 * R) - 2 * R, R, TAU, 0.0, 1)
        assert peak <= KN * DELTA_FOLD
        assert 0.5 * DELTA_FOLD < delta_peak < 2.0 * DELTA_FOLD
        # where the rigid force exceeds the elastic capacity kn delta, the DEM stays below it
        d = 3e-5 * R
        assert A.f_I(_c_height(d) - 2 * R, R, TAU, 0.0, 1) > KN * d


def test_dem_force_at_a_fixed_over_closure_is_below_kn_delta():
    """C held at a fixed over-closure: the equilibrium force of the squeezed A obeys
    F <= kn delta while the rigid formula has already passed it."""
    d = 3e-4 * R  # above the fold: an equilibrium exists
    sim = _toggle(d, 0.0)
    f = _settle(sim, 120000)
    rigid = A.f_I(_c_height(d) - 2 * R, R, TAU, 0.0, 1)
    assert math.isfinite(f) and 0.0 < f <= KN * d
    assert f == pytest.approx(rigid, rel=0.15)  # still close to Eq. (16) here (observed 10 %)
