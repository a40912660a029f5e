"""Time step: 0.9x the critical step is stable, above it is refused; a 1e6-step undamped
frictionless run conserves energy within the scheme's error.

Stability theory used here. Leapfrog is stable for a mode of angular frequency w iff
w dt < 2. Yade's P-wave estimate ``R / sqrt(E / rho)`` covers the translational modes; a
strong bond adds bending and twisting springs kr = ktw = 2 R^2 ks (alphaKr = 2) on the
rotations, whose stiffest mode in a bonded lattice is the checkerboard rotation (neighbours
turning in opposite senses, relative rotation 2 theta on every bond). Gershgorin's bound on
the rotational block gives w^2 <= 2 S_i / I_i with S_i the sum of max(kr, ktw) over the
strong bonds of body i, i.e. dt_rot = min_i sqrt(2 I_i / S_i); the checkerboard mode of an
infinite lattice reaches it. For catoms: cubic packing (6 bonds) dt_rot = 0.965 x P-wave,
close-packed (12 bonds) 0.682 x P-wave, so the P-wave estimate alone is not a safe limit.
"""

import math

import numpy as np
import pytest

from catomenv.errors import ConfigError, InstabilityError
from catomenv.physics import (
    STRONG,
    Bodies,
    DEMParams,
    MaterialTable,
    Simulation,
    critical_dt,
)
from catomenv.scenes import build_square

R = 65e-6  # m
M = 0.69e-9  # kg
E = 100e6  # Pa
EPS = np.finfo(float).eps
BONDED = MaterialTable.from_pairs(1, {(0, 0): STRONG})
FREE = MaterialTable.from_pairs(1, {})


def _cubic(n, young=E):
    idx = np.stack(np.meshgrid(*[np.arange(n)] * 3, indexing="ij"), -1).reshape(-1, 3)
    b = Bodies.spheres(idx * 2.0 * R, R, M, young, ks_ratio=0.3, friction=0.3)
    parity = (-1.0) ** idx.sum(axis=1)
    return b, parity


def _fcc(n):
    cell = np.array([[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]])
    g = np.stack(np.meshgrid(*[np.arange(n)] * 3, indexing="ij"), -1).reshape(-1, 1, 3)
    pts = (g + cell[None]).reshape(-1, 3) * (2.0 * R * math.sqrt(2.0))
    return Bodies.spheres(pts, R, M, E, ks_ratio=0.3, friction=0.3)


def _excite(b, parity=None, seed=0):
    rng = np.random.default_rng(seed)
    b.vel[:] = rng.normal(scale=1e-4, size=b.vel.shape)
    b.angvel[:] = rng.normal(scale=1.0, size=b.angvel.shape)
    if parity is not None:  # the checkerboard rotation, the stiffest mode of a bonded lattice
        b.angvel[:, 1] += parity
    b.vel[~b.dynamic] = 0.0  # kinematic walls stay at rest (no work done on the scene)
    b.angvel[~b.dynamic] = 0.0
    return b


def _scenes():
    cubic, parity = _cubic(6)
    soft_stiff, _ = _cubic(4)
    rng = np.random.default_rng(5)
    soft_stiff.young[:] = 10.0 ** rng.uniform(6.0, 10.0, soft_stiff.n)  # 1 MPa .. 10 GPa
    sq = build_square(4, 1, "single", E=E, mu=0.2).bodies
    return {
        "cubic_bonded_6x6x6": (_excite(cubic, parity), BONDED),
        "fcc_bonded_3x3x3": (_excite(_fcc(3)), BONDED),
        "cubic_frictional_contrast": (_excite(soft_stiff, seed=1), FREE),
        "square_4x1": (_excite(sq, seed=2), None),
    }


SCENES = _scenes()


def _materials(name):
    b, mt = SCENES[name]
    if mt is None:
        mt = build_square(4, 1, "single", E=E, mu=0.2).materials
    return b.copy(), mt


def _total(sim):
    e = sim.energy()
    return e["kinetic"] + e["elastic"]


@pytest.mark.parametrize("name", list(SCENES))
def test_dt_at_0p9_of_the_critical_step_is_stable_undamped(name):
    b, mt = _materials(name)
    crit = Simulation(b, mt, DEMParams()).critical_dt
    assert crit <= critical_dt(b)  # never above the P-wave estimate
    sim = Simulation(b, mt, DEMParams(dt=0.9 * crit, damping=0.0))
    sim.step(1)
    e0 = _total(sim)
    n_live = sim.n_contacts
    sim.step(10000)
    e1 = _total(sim)
    assert np.all(np.isfinite(sim.bodies.pos)) and np.all(np.isfinite(sim.bodies.angvel))
    # below the limit the linearised scheme conserves the staggered energy exactly; what is
    # left is geometric nonlinearity, of the order of the rotation amplitude
    # |w0| / w_max ~ 3 rad/s * dt / 2 ~ 3e-7 (bound with margin: 1e-4)
    if sim.n_contacts == n_live:
        assert abs(e1 / e0 - 1.0) < 1e-4, (name, e1 / e0 - 1.0)
    else:  # frictional contacts opened or slid: no growth at least
        assert e1 <= e0 * (1.0 + 1e-4)


@pytest.mark.parametrize("name", ["cubic_bonded_6x6x6", "fcc_bonded_3x3x3"])
def test_bonded_lattices_get_the_rotational_limit(name):
    b, mt = _materials(name)
    sim = Simulation(b, mt, DEMParams())
    i_min = float(b.inertia.min())
    kr = 2.0 * R * R * 0.3 * E * R  # alphaKr = 2
    z = 6 if name.startswith("cubic") else 12
    assert sim.critical_dt == pytest.approx(math.sqrt(2.0 * i_min / (z * kr)), rel=1e-9)
    assert sim.critical_dt < critical_dt(b)


@pytest.mark.parametrize("name", list(SCENES))
def test_dt_above_the_critical_step_is_refused_with_a_message(name):
    b, mt = _materials(name)
    crit = Simulation(b, mt, DEMParams()).critical_dt
    with pytest.raises(ConfigError) as e:
        Simulation(b, mt, DEMParams(dt=1.001 * crit))
    msg = str(e.value)
    assert "DEMParams.dt" in msg and "critical" in msg and f"{crit:.6g}" in msg
    assert "\n" not in msg


def test_p_wave_step_on_a_close_packed_bonded_block_is_refused_not_run():
    """0.9x P-wave is unstable for a strongly bonded fcc block (w dt = 2 x 0.9 / 0.682 > 2:
    the watchdog fires within ~15 steps); it must be refused up front, not fail later."""
    b, mt = _materials("fcc_bonded_3x3x3")
    with pytest.raises(ConfigError, match=r"DEMParams\.dt"):
        Simulation(b, mt, DEMParams(dt=0.9 * critical_dt(b), damping=0.0))
    sim = Simulation(b, mt, DEMParams(dt_safety=0.9, damping=0.0))  # 0.9 x the true limit
    sim.step(10000)
    assert np.all(np.isfinite(sim.bodies.angvel))


def test_instability_above_the_limit_is_caught_by_the_watchdog():
    """What the refusal protects against: an over-large step (forced by scaling the
    inertia after construction) blows up and is stopped with a diagnostic."""
    b, mt = _materials("cubic_bonded_6x6x6")
    sim = Simulation(b, mt, DEMParams(dt_safety=0.9, damping=0.0))
    sim._inv_inertia *= 2.0  # the rotational modes now have w dt = 0.9 * sqrt(2) * 2 > 2
    with pytest.raises(InstabilityError) as e:
        sim.step(2000)
    assert e.value.quantity == "angular velocity"
    assert 0 <= e.value.body < b.n and 0 < e.value.step < 2000


def test_million_step_undamped_frictionless_run_stays_within_the_rounding_bound():
    """Two strongly bonded catoms oscillating along their axis, no damping, no friction.

    Leapfrog with the staggered kinetic energy K = m v_{n-1/2} v_{n+1/2} / 2 conserves
    K + kn u^2 / 2 exactly for this linear oscillator, so the only error is rounding: each
    position update loses at most eps |x| / 2 with |x| <= 2r, i.e. a relative energy error
    <= eps (2r) / A per step and body (A: oscillation amplitude of the overlap). Worst case
    (no cancellation) over N steps and 2 bodies: 2 N eps (2r) / A = 1.3e-5 here; rounding
    errors that do not conspire add up like a random walk, 2 sqrt(N) eps (2r) / A = 1.3e-8,
    which we allow 10x (observed: 2-4e-9).
    """
    b = Bodies.spheres([[0.0, 0.0, 0.0], [2.0 * R, 0.0, 0.0]], R, M, E, friction=0.0)
    v = 1e-2  # m/s
    b.vel[0] = [v, 0.0, 0.0]
    b.vel[1] = [-v, 0.0, 0.0]
    sim = Simulation(b, BONDED, DEMParams(damping=0.0))
    sim.step(1)
    e0 = _total(sim)
    n = 10**6
    omega = math.sqrt(2.0 * E * R / M)  # relative motion: reduced mass m/2, kn = E r
    amp = 2.0 * v / omega  # amplitude of the overlap, m
    bound = 2.0 * n * EPS * (2.0 * R) / amp
    walk = 2.0 * math.sqrt(n) * EPS * (2.0 * R) / amp
    worst = 0.0
    for _ in range(100):
        sim.step(n // 100)
        worst = max(worst, abs(_total(sim) / e0 - 1.0))
    assert sim.n_steps == n + 1
    assert np.array_equal(sim.bodies.pos[:, 1:], np.zeros((2, 2)))  # stays 1-D
    assert worst < bound, (worst, bound)
    assert worst < 10.0 * walk, (worst, walk)
