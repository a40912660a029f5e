"""Energy ledger and momentum conservation."""

import numpy as np
from physics_helpers import TAU, R, spheres

from catomenv.physics import (
    ACTIVE,
    BLOCK_X,
    BLOCK_Y,
    FIXED,
    STRONG,
    WEAK,
    DEMParams,
    MaterialTable,
    Simulation,
)


def _caged_cluster():
    """Two frictionless dynamic spheres squeezed between kinematic ones (contacts stay closed)."""
    d = 2.0 - 2e-5  # pre-compression 1.3e-9 m per contact
    core = [[0, 0, 0], [d, 0, 0]]
    cage = [
        [-d, 0, 0],
        [2 * d, 0, 0],
        [0, d, 0],
        [0, -d, 0],
        [0, 0, d],
        [0, 0, -d],
        [d, d, 0],
        [d, -d, 0],
        [d, 0, d],
        [d, 0, -d],
    ]
    b = spheres(core + cage, friction=0.0, dynamic=[True] * 2 + [False] * len(cage))
    b.vel[0] = [2e-3, 1.3e-3, -0.7e-3]
    b.vel[1] = [-1e-3, 0.4e-3, 1.1e-3]
    return b


def test_frictionless_undamped_energy_has_no_drift(no_cohesion):
    sim = Simulation(_caged_cluster(), no_cohesion, DEMParams(damping=0.0))
    n_live = sim.n_contacts
    total = []
    for _ in range(1000):
        sim.step(100)
        e = sim.energy()
        total.append(e["kinetic"] + e["elastic"])
        assert sim.n_contacts == n_live  # no contact opened or closed
    total = np.array(total)
    e0 = total[0]
    assert e0 > 0
    # 1e5 steps: the mean energy over the first and the last 10 % agree to 1e-6
    drift = abs(total[-100:].mean() - total[:100].mean()) / e0
    assert drift <= 1e-6
    assert np.abs(total - e0).max() / e0 < 1e-4  # bounded oscillation (symplectic scheme)
    assert abs(sim.energy()["balance_error"]) / e0 < 1e-4


def test_ledger_closes_with_friction_damping_torque_and_kinematic_work():
    """A pressed sphere on a spinning kinematic sphere: sliding friction, damping, torque,
    external force and kinematic-body work, all on persistent contacts."""
    b = spheres([[0, 0, 0], [0, 0, 2.0]], friction=0.3, dynamic=[False, True])
    b.blocked[1] = BLOCK_X | BLOCK_Y
    b.force[1] = [0.0, 0.0, -2e-7]
    b.torque[1] = [0.0, 1.5 * 0.3 * 2e-7 * R, 0.0]  # above the friction torque mu N r
    b.angvel[0] = [0.0, 1e4, 0.0]  # rad/s
    sim = Simulation(b, MaterialTable.from_pairs(1, {}), DEMParams(damping=0.3))
    for _ in range(40):
        sim.step(1000)
    e = sim.energy()
    scale = max(
        abs(e[k])
        for k in (
            "friction_dissipation",
            "damping_dissipation",
            "torque_work",
            "kinematic_work",
            "external_work",
        )
    )
    assert e["friction_dissipation"] > 0.1 * scale
    assert e["damping_dissipation"] > 0.0
    assert abs(e["kinematic_work"]) > 0.1 * scale
    assert abs(e["balance_error"]) < 1e-3 * scale


def test_ledger_closes_for_rolling_active_module():
    """An active module rolling over a fixed row and reattaching (impacts, bond breaking)."""
    n = 3
    b = spheres(
        [[2 * k, 0, 0] for k in range(n)] + [[0, 0, 2]],
        friction=0.3,
        role=[FIXED] * n + [ACTIVE],
        material=[1] * n + [0],
        index=list(range(n)) + [0],
        dynamic=[False] * n + [True],
    )
    b.torque[n] = [0.0, TAU, 0.0]
    sim = Simulation(b, MaterialTable.from_pairs(2, {(0, 1): WEAK}), DEMParams(dt_safety=0.1))
    sim.step(60000)
    assert list(sim.weak_partners(n)) == [1]
    e = sim.energy()
    assert abs(e["balance_error"]) < 1e-3 * e["torque_work"]


def _free_cluster():
    """Five spheres: a strongly bonded pair, a weakly bonded pair and a frictional one."""
    b = spheres(
        [[0, 0, 0], [2, 0, 0], [2, 2, 0], [0, 2, 0], [3.999, 0, 0]],
        friction=0.4,
        role=[FIXED, FIXED, FIXED, ACTIVE, FIXED],
        material=[0, 0, 1, 2, 3],
    )
    rng = np.random.default_rng(7)
    b.vel[:] = rng.normal(scale=2e-3, size=(5, 3))
    b.angvel[:] = rng.normal(scale=20.0, size=(5, 3))
    mt = MaterialTable.from_pairs(4, {(0, 0): STRONG, (1, 2): WEAK})
    return b, mt


def _momenta(sim):
    b = sim.bodies
    x_prev = b.pos - b.vel * sim.dt  # leapfrog: L = sum m x_n x v_{n+1/2} + I w
    p = (b.mass[:, None] * b.vel).sum(axis=0)
    L = (b.mass[:, None] * np.cross(x_prev, b.vel)).sum(axis=0) + (
        b.inertia[:, None] * b.angvel
    ).sum(axis=0)
    return p, L


def test_free_cluster_conserves_linear_and_angular_momentum():
    b, mt = _free_cluster()
    sim = Simulation(b, mt, DEMParams(damping=0.0))
    c = sim.contacts()
    kinds = {(int(i), int(j)): int(k) for i, j, k in zip(c["i"], c["j"], c["kind"])}
    assert kinds == {(0, 1): STRONG, (0, 3): 0, (1, 2): 0, (1, 4): 0, (2, 3): WEAK}
    sim.step(1)
    p0, l0 = _momenta(sim)
    sim.step(20000)
    p1, l1 = _momenta(sim)
    assert sim.n_rebuilds >= 2  # bodies flew apart: contacts survived rebuilds
    pscale = np.abs(b.mass[:, None] * b.vel).sum()
    lscale = np.abs(b.inertia[:, None] * b.angvel).sum()
    assert np.abs(p1 - p0).max() < 1e-12 * pscale
    assert np.abs(l1 - l0).max() < 1e-10 * lscale


def test_ledger_closes_when_a_bond_breaks():
    """A kinematic module drags a bonded one until the bond breaks in tension; the freed
    module flies off: kinematic work = kinetic + elastic + fracture + damping."""
    b = spheres([[0, 0, 0], [2, 0, 0]], dynamic=[False, True])
    b.vel[0] = [-2e-3, 0.0, 0.0]
    mt = MaterialTable.from_pairs(1, {(0, 0): STRONG}, normal_strength=1e3)
    sim = Simulation(b, mt, DEMParams(damping=0.1))
    sim.step(30000)
    assert sim.n_broken == 1 and sim.n_contacts == 0
    e = sim.energy()
    assert e["fracture_dissipation"] > 0.0
    assert e["kinetic"] > 0.0
    assert e["kinematic_work"] > 0.0
    assert abs(e["balance_error"]) < 1e-3 * e["kinematic_work"]
