"""The between-step observables (physics/observe.py) against their numpy definitions."""

import numpy as np

from catomenv.physics import DEMParams, Simulation
from catomenv.physics.detect import empty_contacts
from catomenv.physics.observe import any_within, unbalanced_ratio
from catomenv.scenes import UPPER_GROUP, build_m1

R = 65e-6


def _sim():
    s = build_m1(0.3 * R, mu=0.2, E=100e6)
    sim = Simulation(s.bodies, s.materials, DEMParams())
    sim.set_torque(s.active_ids, s.tau * s.torque_axis)
    sim.step(30)  # early transient: forces far from balance
    return s, sim


def _unbalanced_numpy(sim):
    b = sim.bodies
    res = np.linalg.norm(sim.body_forces[b.dynamic] + b.force[b.dynamic], axis=1)
    c = sim.contacts()
    f = np.linalg.norm(c["fn"][:, None] * c["normal"] + c["fs"], axis=1)
    return res.mean() / f.mean()


def test_unbalanced_ratio_and_wall_reaction_match_numpy():
    s, sim = _sim()
    want = _unbalanced_numpy(sim)
    assert want > 1e-3  # a state out of balance, so the check means something
    assert np.isclose(sim.unbalanced_force(), want, rtol=1e-12, atol=0)
    fz = sim.reaction_force(UPPER_GROUP)[2]
    assert fz != 0.0
    assert np.isclose(sim.reaction_force_z(UPPER_GROUP), fz, rtol=1e-12, atol=0)


def test_unbalanced_ratio_edge_cases():
    fc = np.zeros((2, 3))
    force = np.zeros((2, 3))
    dyn = np.array([True, False])
    C = empty_contacts(1, 2)  # no rows in use
    assert unbalanced_ratio(fc, force, dyn, C) == 0.0  # nothing at all
    force[0, 2] = 1e-9
    assert unbalanced_ratio(fc, force, dyn, C) == np.inf  # residual, no contact


def test_any_within_brute_force_and_skip_mask():
    rng = np.random.default_rng(3)
    pos = rng.uniform(0.0, 10 * R, (30, 3))
    a = rng.integers(0, 30, 12)
    b = rng.integers(0, 30, 12)
    skip = rng.random(12) < 0.3
    for d in (0.5 * R, 2 * R, 4 * R, 8 * R):
        dist = np.linalg.norm(pos[a] - pos[b], axis=1)
        assert any_within(pos, a, b, skip, d) == bool(np.any((dist < d) & ~skip))
    assert not any_within(pos, a, b, np.ones(12, dtype=bool), 1.0)  # all skipped
