"""Wedging by friction (Appendix A.1.2 and the remark on mu-bar in A.2).

Rigid side: the yield force is ``inf`` exactly where the paper's conditions hold (never NaN,
never negative). DEM side: a wedged structure compressed by the wall cannot move, so the
wall's work goes into the contact springs instead of into the torques and friction; the
quasi-static driver reports such a yield point as ``wedged`` (finite, elastically bounded
force) rather than as a yield force.
"""

import math

import numpy as np
import pytest

from catomenv import analytic as A
from catomenv.config import config_from_dict
from catomenv.errors import WedgedError
from catomenv.measure import measure_curve
from catomenv.measure.quasistatic import WEDGED_FRACTION, Approach, QuasiStaticDriver
from catomenv.scenes import build_m1, build_pump

R = 65e-6  # m
TAU = 16e-12  # N m
E = 100e6  # Pa
KN = E * R  # N/m, Yade kn of two equal spheres
UNIT = TAU / R  # N
BACK_R = 0.002  # yield program: wall moved down by BACK_R * r


def test_wedged_threshold_is_a_fraction_of_the_work():
    assert 0.0 < WEDGED_FRACTION < 1.0


# ---------------------------------------------------------------- rigid model (analytic)
def test_mu_bar_is_the_papers_value():
    """Remark in Appendix A.2: for k = sqrt(3)/2, mu-bar ~ 0.316."""
    assert A.wedging_mu_pump() == pytest.approx(0.316, abs=1e-3)


@pytest.mark.parametrize("Nz", [1, 2, 3, 4, 10])
def test_pump_below_mu_bar_never_wedges(Nz):
    mu = 0.99 * A.wedging_mu_pump()
    h = np.linspace(-R, R, 801)[:-1]
    for direction in (1, -1):
        f = A.f_III(h, R, TAU, Nz, mu, direction)
        assert np.all(np.isfinite(f)), (Nz, direction)
        assert np.all(f > 0.0)
    assert np.all(A.f_III(h, R, TAU, Nz, mu, -1) >= A.f_III(h, R, TAU, Nz, mu, 1) * (1 - 1e-12))


@pytest.mark.parametrize("Nz", [2, 4, 10])
def test_pump_compressed_above_mu_bar_is_inf_never_nan(Nz):
    h = np.linspace(-R, R, 801)[:-1]
    prev = 0
    for mu in (0.33, 0.4, 0.5):
        fy = A.f_III(h, R, TAU, Nz, mu, -1)
        fl = A.f_III(h, R, TAU, Nz, mu, 1)
        assert not np.isnan(fy).any() and not np.isnan(fl).any()
        assert np.all(fy > 0.0) and np.all(fl > 0.0)
        n_wedged = int(np.isinf(fy).sum())
        assert n_wedged > 0, f"no wedged h for mu = {mu} > mu-bar"
        assert n_wedged >= prev  # more friction, more wedged configurations
        prev = n_wedged
        ok = np.isfinite(fy)
        assert np.all(fy[ok] >= fl[ok] * (1 - 1e-12))  # f+ <= f- (A.1.2)


def test_pump_wedged_in_lifting_raises_wedged_error():
    with pytest.raises(WedgedError, match="wedged"):
        A.efficiency_pump(R, TAU, 4, 0.8)
    assert 0.0 < A.efficiency_pump(R, TAU, 4, 0.3) < 1.0


@pytest.mark.parametrize("mu", [0.2, 0.5, 0.8, 1.0])
def test_mi_yield_force_is_inf_exactly_where_conditions_19_20_hold(mu):
    lo, hi = A.h_range_I(R, 1.0)
    h = np.linspace(lo, hi, 2001)[:-1]
    alpha, beta = A.mi_angles(h, R, 1.0)
    cond19 = np.tan(beta) <= mu
    cond20 = np.sin(beta - alpha) / (1.0 + np.cos(beta - alpha)) <= mu
    # stay off the boundaries of the wedged set, where rounding decides
    lhs20 = np.sin(beta - alpha) / (1.0 + np.cos(beta - alpha))
    clear = (np.abs(lhs20 - mu) > 1e-9) & (np.abs(np.tan(beta) - mu) > 1e-9)
    fy = A.f_I(h, R, TAU, mu, -1)
    fl = A.f_I(h, R, TAU, mu, 1)
    assert not np.isnan(fy).any()
    assert np.array_equal(np.isinf(fy)[clear], (cond19 | cond20)[clear])
    assert np.all(np.isfinite(fl)) and np.all(fl > 0.0)  # lifting never wedges (A.1.2)
    if mu < 1.0:  # (19) falls outside I_alpha; the wedged set is alpha >= alpha_0 (21)
        a0 = A.wedging_alpha_I(mu)
        far = np.abs(alpha - a0) > 1e-9
        assert np.array_equal(np.isinf(fy)[far], (alpha >= a0)[far])


# ---------------------------------------------------------------------- DEM (elastic)
def _lift_then_yield(scene):
    """Settle, one lifting point (creep up), one yield point (wall down by BACK_R r)."""
    drv = QuasiStaticDriver(scene, damping=0.3, dt_safety=0.5, approach=Approach())
    a = drv.approach
    drv.relax(10 * a.unbalanced_tol, 10 * a.force_rtol)
    lift = drv.increment(drv.creep)
    yld = drv.increment(-BACK_R * R)
    return drv, lift, yld


@pytest.mark.parametrize(
    "mu, h_r, wedged",
    [
        (0.0, 0.9, False),
        (0.2, 0.0, False),
        (1.0, -0.5, False),  # alpha = -14 deg < alpha_0(1.0) = 0
        (0.6, 0.9, True),  # alpha = 27 deg > alpha_0(0.6) = 23.4 deg
        (1.0, 0.5, True),  # alpha = 14.5 deg > alpha_0(1.0) = 0
    ],
)
def test_dem_mi_compressed_in_the_wedged_zone_is_reported_wedged(mu, h_r, wedged):
    h = h_r * R
    assert np.isinf(A.f_I(h - BACK_R * R, R, TAU, mu, -1)) == wedged  # the rigid verdict
    drv, lift, yld = _lift_then_yield(build_m1(h, mu=mu, E=E))
    for p in (lift, yld):
        assert math.isfinite(p.force) and math.isfinite(p.unbalanced)
    assert np.all(np.isfinite(drv.sim.bodies.pos)) and np.all(np.isfinite(drv.sim.bodies.vel))
    assert lift.force == pytest.approx(A.f_I(h, R, TAU, mu, 1), rel=0.03)
    assert yld.wedged is wedged
    assert lift.wedged is False  # only a compression can wedge
    # the stored fraction dU/W separates the two regimes by orders of magnitude
    if wedged:
        assert yld.stored_fraction > WEDGED_FRACTION
        assert yld.force > 50 * lift.force  # far above any torque-limited force
        # ... yet bounded by elasticity: the A-C overlap grew by at most the compression
        assert yld.force <= (1 + mu) * (lift.force + KN * BACK_R * R)
    else:
        assert yld.stored_fraction < 0.2 * WEDGED_FRACTION
        assert yld.force < 10 * UNIT
        if mu <= 0.2:  # (at mu = 1 the DEM yields below Eq. (16), see docs/stability.md)
            assert yld.force == pytest.approx(A.f_I(h - BACK_R * R, R, TAU, mu, -1), rel=0.02)


@pytest.mark.parametrize(
    "Nz, mu, wedged",
    [
        (2, 0.3, False),  # below mu-bar: no wedging anywhere
        (2, 0.5, True),
        (3, 0.5, True),
    ],
)
def test_dem_pump_compressed_above_mu_bar_is_reported_wedged(Nz, mu, wedged):
    h = 0.8 * R
    assert np.isinf(A.f_III(h - BACK_R * R, R, TAU, Nz, mu, -1)) == wedged
    drv, lift, yld = _lift_then_yield(build_pump(Nz, h_start=h, mu=mu, E=E, planar=True))
    assert math.isfinite(lift.force) and math.isfinite(yld.force)
    assert np.all(np.isfinite(drv.sim.bodies.pos))
    assert yld.wedged is wedged
    if wedged:
        assert yld.stored_fraction > WEDGED_FRACTION
        assert yld.force > 50 * Nz * UNIT
    else:
        assert yld.stored_fraction < 0.2 * WEDGED_FRACTION
        assert yld.force < 20 * Nz * UNIT


def _m1_config(mu, h_r):
    return config_from_dict(
        {
            "name": "wedge_probe",
            "scene": {"kind": "primitive_m1", "h_start_r": h_r, "column_above": 2},
            "module": {"E": E, "mu": mu},
            "dem": {"dt_safety": 0.5},
            "program": {
                "kind": "lifting_yield",
                "dH_start_r": 0.0,
                "dH_end_r": 0.0,
                "n_points": 1,
                "back_r": BACK_R,
            },
        }
    )


@pytest.mark.parametrize("mu, wedged", [(0.2, False), (1.0, True)])
def test_measurement_table_has_a_wedged_column(mu, wedged):
    cols, _ = measure_curve(_m1_config(mu, 0.5))
    assert "yield_wedged" in cols
    assert list(cols["yield_wedged"]) == [int(wedged)]
    assert np.all(np.isfinite(cols["yield_N"])) and np.all(np.isfinite(cols["lifting_N"]))
    assert np.isinf(cols["analytic_yield_N"][0]) == wedged
