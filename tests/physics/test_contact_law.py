"""Normal contact against the closed form, Coulomb friction, stiffness formulas."""

import math

import numpy as np
import pytest
from physics_helpers import KN, KS, E, M, R, spheres

from catomenv.physics import (
    BLOCK_RX,
    BLOCK_RY,
    BLOCK_RZ,
    BLOCK_X,
    BLOCK_Y,
    DEMParams,
    MaterialTable,
    Simulation,
    critical_dt,
)
from catomenv.physics.contact import pair_stiffness


def test_stiffness_formulas_match_yade_numbers():
    # Yade prints kn = 6500 N/m, ks = 1950 N/m, kr = ktw = 1.64775e-5 N m/rad for the catoms
    kn, ks, kr, ktw, mu = pair_stiffness(R, E, 0.3, 0.4, R, E, 0.3, 0.2, 2.0, 2.0)
    assert kn == pytest.approx(6500.0, rel=1e-12)
    assert ks == pytest.approx(1950.0, rel=1e-12)
    assert kr == pytest.approx(1.64775e-5, rel=1e-12)
    assert ktw == pytest.approx(1.64775e-5, rel=1e-12)
    assert mu == 0.2
    # unequal spheres: kn = 2 E1R1 E2R2 / (E1R1 + E2R2)
    kn2, ks2, *_ = pair_stiffness(R, E, 0.3, 0.0, 2 * R, 3 * E, 0.5, 0.0, 2.0, 2.0)
    a, b = E * R, 3 * E * 2 * R
    assert kn2 == pytest.approx(2 * a * b / (a + b), rel=1e-14)
    assert ks2 == pytest.approx(2 * a * 0.3 * b * 0.5 / (a * 0.3 + b * 0.5), rel=1e-14)


def test_pwave_time_step():
    b = spheres([[0, 0, 0]])
    assert critical_dt(b) == pytest.approx(1.592e-7, rel=1e-3)


@pytest.mark.parametrize("m2_factor", [1.0, 2.5])
def test_two_sphere_collision_half_period_and_peak_overlap(no_cohesion, m2_factor):
    """Undamped head-on impact: contact time pi sqrt(m_eff/kn), peak overlap v0 sqrt(m_eff/kn)."""
    b = spheres([[0, 0, 0], [2.0 + 1e-6, 0, 0]])
    b.mass[1] *= m2_factor
    b.inertia[1] *= m2_factor
    v0 = 1e-2
    b.vel[0, 0] = v0
    sim0 = Simulation(b, no_cohesion, DEMParams(damping=0.0))
    dt = sim0.critical_dt / 200.0
    sim = Simulation(b, no_cohesion, DEMParams(dt=dt, damping=0.0))
    m_eff = M * M * m2_factor / (M + M * m2_factor)
    t_half = math.pi * math.sqrt(m_eff / KN)
    peak = v0 * math.sqrt(m_eff / KN)
    n_contact = 0
    max_overlap = 0.0
    for _ in range(int(3 * t_half / dt) + 2000):
        sim.step(1)
        c = sim.contacts()
        if c["i"].size:
            n_contact += 1
            max_overlap = max(max_overlap, float(c["overlap"][0]))
        elif n_contact:
            break
    assert n_contact * dt == pytest.approx(t_half, rel=5e-3)
    assert max_overlap == pytest.approx(peak, rel=1e-3)
    # momentum is conserved and the spheres separate with the elastic velocities
    p = M * sim.bodies.vel[0, 0] + M * m2_factor * sim.bodies.vel[1, 0]
    assert p == pytest.approx(M * v0, rel=1e-12)
    v2_el = 2 * M * v0 / (M + M * m2_factor)
    assert sim.bodies.vel[1, 0] == pytest.approx(v2_el, rel=2e-3)


def _sliding_scene(t_over_mu_n, mu=0.5):
    """A sphere pressed by N onto a fixed sphere, pulled tangentially by T; rotations blocked."""
    b = spheres([[0, 0, 0], [0, 0, 2.0]], friction=mu, dynamic=[False, True])
    b.blocked[1] = BLOCK_Y | BLOCK_RX | BLOCK_RY | BLOCK_RZ
    n_load = 1e-7
    b.force[1] = [0.0, 0.0, -n_load]
    sim = Simulation(b, MaterialTable.from_pairs(1, {}), DEMParams(damping=0.3))
    sim.step(10000)  # settle under the normal load first
    assert sim.unbalanced_force() < 1e-6
    for k in range(1, 101):  # ramp the tangential load quasi-statically (no overshoot)
        sim.set_force([1], [k / 100 * t_over_mu_n * mu * n_load, 0.0, -n_load])
        sim.step(200)
    return sim, n_load, mu


@pytest.mark.parametrize("ratio", [0.9, 0.99])
def test_coulomb_below_threshold_sticks(ratio):
    sim, n_load, mu = _sliding_scene(ratio)
    sim.step(20000)
    c = sim.contacts()
    assert c["i"].size == 1
    fs = np.linalg.norm(c["fs"][0])
    # static: the shear force carries the tangential load, below mu Fn
    assert fs == pytest.approx(ratio * mu * n_load, rel=1e-3)
    assert fs < mu * c["fn"][0]
    x1 = sim.bodies.pos[1, 0]
    sim.step(20000)
    # no further slip: the displacement is the elastic one, T/(ks alpha), and it stays
    assert abs(sim.bodies.pos[1, 0] - x1) < 1e-3 * ratio * mu * n_load / KS
    assert x1 == pytest.approx(ratio * mu * n_load / KS, rel=1e-3)
    assert sim.energy()["friction_dissipation"] < 1e-6 * sim.energy()["external_work"]


@pytest.mark.parametrize("ratio", [1.01, 1.1])
def test_coulomb_above_threshold_slides(ratio):
    sim, n_load, mu = _sliding_scene(ratio)
    sim.step(20000)
    x1 = sim.bodies.pos[1, 0]
    sim.step(20000)
    x2 = sim.bodies.pos[1, 0]
    c = sim.contacts()
    fs = np.linalg.norm(c["fs"][0])
    assert fs == pytest.approx(mu * c["fn"][0], rel=1e-9)  # on the Coulomb cone
    # keeps sliding: far beyond the elastic displacement, and accelerating (net force > 0)
    assert x2 - x1 > 100 * mu * n_load / KS
    assert sim.energy()["friction_dissipation"] > 0.0


def test_blocked_dofs_have_no_motion():
    sim, *_ = _sliding_scene(1.1)
    sim.step(2000)
    assert sim.bodies.pos[1, 1] == 0.0
    assert np.all(sim.bodies.angvel[1] == 0.0)
    assert BLOCK_X == 1
