"""Cohesive bonds: tensile and shear strength, strong vs weak moments, cantilever stiffness."""

import numpy as np
import pytest
from physics_helpers import KN, KR, KS, TAU, R, spheres

from catomenv.physics import (
    NO_BOND,
    STRONG,
    WEAK,
    DEMParams,
    MaterialTable,
    Simulation,
)


def _pair(kind, cn=np.inf, cs=np.inf, mu=0.0, dynamic=(False, False), **kw):
    b = spheres([[0, 0, 0], [2, 0, 0]], friction=mu, dynamic=list(dynamic), **kw)
    mt = MaterialTable.from_pairs(1, {(0, 0): kind}, normal_strength=cn, shear_strength=cs)
    return b, mt


@pytest.mark.parametrize("kind", [WEAK, STRONG])
def test_bond_breaks_in_tension_at_its_normal_strength_and_not_before(kind):
    cn = 1e3  # Pa: adhesion cn R^2 = 4.2e-6 N, reached at a stretch of 6.5e-10 m
    b, mt = _pair(kind, cn=cn)
    b.vel[1] = [1e-4, 0.0, 0.0]  # kinematic: displacement-controlled pull
    sim = Simulation(b, mt, DEMParams())
    adh = cn * R * R
    last_fn = None
    for _ in range(400):
        sim.step(1)
        c = sim.contacts()
        if c["i"].size == 0:
            break
        assert c["kind"][0] == kind
        last_fn = c["fn"][0]
    assert c["i"].size == 0, "the bond never broke"
    assert sim.n_broken == 1
    stretch = sim.bodies.pos[1, 0] - sim.bodies.pos[0, 0] - 2 * R
    step = 1e-4 * sim.dt
    # held while -Fn <= adhesion; broke at the first step beyond it
    assert -last_fn <= adh
    assert -last_fn > adh - 2 * KN * step
    assert stretch - step == pytest.approx(adh / KN, abs=2 * step)


def test_unbreakable_bond_survives_any_pull():
    b, mt = _pair(STRONG)
    b.vel[1] = [1e-2, 0.0, 0.0]
    sim = Simulation(b, mt, DEMParams())
    sim.step(2000)
    c = sim.contacts()
    assert c["kind"][0] == STRONG and c["fn"][0] < -1e-4


def test_shear_break_sets_breaking_state_and_contact_stays_frictional():
    cs = 1e3
    mu = 0.2
    b, mt = _pair(WEAK, cs=cs, mu=mu)
    b.pos[1, 0] -= 1e-9  # pre-compressed so that the frictional contact persists
    b.vel[1] = [0.0, 0.0, 1e-4]  # tangential, displacement-controlled
    sim = Simulation(b, mt, DEMParams())
    fn = KN * 1e-9
    limit = cs * R * R + mu * fn
    fs_hist = []
    for _ in range(600):
        sim.step(1)
        c = sim.contacts()
        fs_hist.append((int(c["kind"][0]), float(np.linalg.norm(c["fs"][0]))))
        if c["kind"][0] == NO_BOND:
            break
    kinds = [k for k, _ in fs_hist]
    assert kinds[-1] == NO_BOND and kinds[-2] == WEAK
    assert fs_hist[-2][1] <= limit
    assert fs_hist[-2][1] > limit - 2 * KS * 1e-4 * sim.dt
    # after SetBreakingState: still in contact, sliding on the friction cone mu Fn
    sim.step(50)
    c = sim.contacts()
    assert c["i"].size == 1 and c["kind"][0] == NO_BOND
    assert np.linalg.norm(c["fs"][0]) == pytest.approx(mu * c["fn"][0], rel=1e-6)
    assert sim.n_broken == 1


@pytest.mark.parametrize("axis", [1, 0])  # 1: bending (about y), 0: twist (about the normal x)
def test_strong_bond_resists_torque_with_kr_and_ktw(axis):
    b, mt = _pair(STRONG, dynamic=(False, True))
    b.torque[1, axis] = TAU
    sim = Simulation(b, mt, DEMParams(damping=0.3))
    sim.step(30000)
    # at rest (the pair's only contact force vanishes, so unbalancedForce is 0/0 here)
    assert np.linalg.norm(sim.bodies.angvel[1]) * sim.dt < 1e-6 * TAU / KR
    q = sim.bodies.quat[1]
    angle = 2 * np.arcsin(q[1 + axis])  # rotation about the torque axis, rad
    assert angle == pytest.approx(TAU / KR, rel=1e-4)  # kr = ktw = 2 R^2 ks here
    c = sim.contacts()
    m = c["moment_bending"][0] if axis == 1 else c["moment_twist"][0] * c["normal"][0]
    assert np.linalg.norm(m) == pytest.approx(TAU, rel=1e-4)


def test_weak_bond_carries_no_rolling_moment():
    b, mt = _pair(WEAK, dynamic=(False, True))
    b.torque[1, 1] = TAU
    sim = Simulation(b, mt, DEMParams(damping=0.3))
    sim.step(30000)
    c = sim.contacts()
    assert list(sim.weak_partners(1)) == [0]  # still attached...
    assert np.all(c["moment_bending"] == 0.0) and np.all(c["moment_twist"] == 0.0)
    # ...but it rolled around the fixed module, far beyond the strong-bond angle tau/kr
    p = sim.bodies.pos[1]
    orbit = np.arctan2(-p[2], p[0])  # centre position angle around body 0 (torque +y)
    assert orbit > 1e3 * TAU / KR
    assert np.linalg.norm(p - sim.bodies.pos[0]) == pytest.approx(2 * R, rel=1e-5)


def cantilever_tip_deflection(n_bonds, force, r, ks, kr):
    """Closed form for a discrete chain of equal spheres clamped at body 0, tip force F.

    Bond b (1..n) has its contact point at x = (2b-1) r and carries the shear force F and
    the moment M_b = F r (2n - 2b + 1); the relative rotation is M_b/kr, so the rotation of
    body b is phi_b = sum_{c<=b} M_c/kr. The shear displacement at contact b is
    u_b - u_{b-1} - r (phi_b + phi_{b-1}) = F/ks, hence
    u_n = n F/ks + r sum_b (phi_b + phi_{b-1}).
    """
    m = force * r * (2 * n_bonds - 2 * np.arange(1, n_bonds + 1) + 1)
    phi = np.concatenate([[0.0], np.cumsum(m / kr)])
    return n_bonds * force / ks + r * np.sum(phi[1:] + phi[:-1])


def test_cantilever_chain_deflection_matches_rotational_and_shear_springs():
    n = 4
    b = spheres([[2 * k, 0, 0] for k in range(n)], dynamic=[False] + [True] * (n - 1))
    f = 1e-8
    b.force[n - 1] = [0.0, 0.0, f]
    mt = MaterialTable.from_pairs(1, {(0, 0): STRONG})
    sim = Simulation(b, mt, DEMParams(damping=0.3))
    sim.step(60000)
    assert sim.unbalanced_force() < 1e-5
    expected = cantilever_tip_deflection(n - 1, f, R, KS, KR)
    assert sim.bodies.pos[n - 1, 2] == pytest.approx(expected, rel=1e-4)
    # the rotational springs give most of it (shear springs alone: 3 F/ks)
    assert expected > 5 * (n - 1) * f / KS
    # the clamp carries the tip force (reaction on the kinematic body 0)
    assert sim.reaction_force(-1)[2] == pytest.approx(f, rel=1e-5)


def _stretched_pair(kind, stretch_steps=300, mu=0.0, shear=False):
    """An unbreakable bond loaded by a kinematic pull (tension, or shear if ``shear``)."""
    b, mt = _pair(kind, mu=mu)
    if shear:
        b.pos[1, 0] -= 1e-9  # pre-compressed: Fn = KN 1e-9 > 0
        b.vel[1] = [0.0, 0.0, 1e-4]
    else:
        b.vel[1] = [1e-4, 0.0, 0.0]
    sim = Simulation(b, mt, DEMParams(track_energy=True))
    sim.step(stretch_steps)
    sim.set_velocity([1], [0.0, 0.0, 0.0])  # at rest, as the relaxed states it is used on
    sim.step(1)
    return sim


@pytest.mark.parametrize("kind", [WEAK, STRONG])
def test_break_overloaded_bonds_in_tension_by_kind(kind):
    """The strength check of the env backends (Simulation.break_overloaded_bonds): the
    contact law's criterion -Fn > S, on the current state, per bond kind."""
    sim = _stretched_pair(kind)
    c = sim.contacts()
    load = -c["fn"][0]
    assert load > 0 and c["kind"][0] == kind
    other = (np.inf, 0.5 * load) if kind == WEAK else (0.5 * load, np.inf)
    assert len(sim.break_overloaded_bonds(*other)) == 0  # the other kind's strength
    assert len(sim.break_overloaded_bonds(1.01 * load, 1.01 * load)) == 0  # strong enough
    assert sim.contacts()["kind"][0] == kind and sim.n_broken == 0
    broken = sim.break_overloaded_bonds(0.99 * load, 0.99 * load)
    np.testing.assert_array_equal(broken, [[0, 1]])
    # broken in tension: erased as the contact law erases it, its energy a fracture loss
    assert sim.contacts()["i"].size == 0 and sim.n_broken == 1
    e = sim.energy()
    assert e["fracture_dissipation"] == pytest.approx(0.5 * load**2 / KN, rel=1e-9)
    sim.step(5)
    assert sim.contacts()["i"].size == 0
    assert abs(sim.energy()["balance_error"]) < 1e-6 * e["fracture_dissipation"]


def test_break_overloaded_bonds_in_shear_beyond_friction():
    mu = 0.2
    sim = _stretched_pair(WEAK, stretch_steps=200, mu=mu, shear=True)
    c = sim.contacts()
    fn, fs = c["fn"][0], np.linalg.norm(c["fs"][0])
    assert fn > 0 and fs > mu * fn
    S = fs - mu * fn  # the strength the shear load needs beyond friction
    err0 = sim.energy()["balance_error"]  # of the pre-compressed start, before any break
    assert len(sim.break_overloaded_bonds(1.01 * S, np.inf)) == 0
    assert len(sim.break_overloaded_bonds(0.99 * S, np.inf)) == 1
    c = sim.contacts()
    assert c["i"].size == 1 and c["kind"][0] == NO_BOND  # compressed: stays frictional
    sim.step(5)  # the next steps bring the shear force to the friction limit
    c = sim.contacts()
    assert c["kind"][0] == NO_BOND
    assert np.linalg.norm(c["fs"][0]) == pytest.approx(mu * c["fn"][0], rel=1e-6)
    e = sim.energy()  # the released shear energy went to friction: the ledger still closes
    assert e["friction_dissipation"] > 0.1 * e["elastic"]
    assert abs(e["balance_error"] - err0) < 1e-9 * (e["friction_dissipation"] + e["elastic"])
