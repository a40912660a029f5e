"""M-I primitive and pump scenes: geometry against the rigid formulas of the Appendix."""

import math

import numpy as np
import pytest

from catomenv import analytic as an
from catomenv.errors import ConfigError
from catomenv.physics.state import NO_BOND, WEAK
from catomenv.scenes import build_m1, build_pump, mi_local_h, min_gap, touching_pairs

R = 65e-6


@pytest.mark.parametrize("h_r", [-1.0, -0.5, 0.0, 0.4, 0.95])
def test_m1_geometry_matches_eq17(h_r):
    s = build_m1(h_r * R, r=R)
    b = s.bodies
    a = s.active_ids[0]
    c = s.upper_ids[0]
    t = s.attached_ids[0, 0]
    assert np.isclose(np.linalg.norm(b.pos[a] - b.pos[t]), 2 * R)  # A on B
    assert np.isclose(np.linalg.norm(b.pos[a] - b.pos[c]), 2 * R)  # A touches C
    assert np.isclose(b.pos[c, 0] - b.pos[t, 0], 2 * R)  # |BC| horizontal = 2kr, k = 1
    assert np.isclose(b.pos[c, 2] - b.pos[t, 2], 2 * R + h_r * R)
    alpha, beta = an.mi_angles(h_r * R, R, 1.0)
    d = (b.pos[a] - b.pos[t]) / (2 * R)
    assert np.allclose([d[0], d[2]], [math.cos(alpha), math.sin(alpha)])
    d = (b.pos[c] - b.pos[a]) / (2 * R)
    assert np.allclose([d[0], d[2]], [math.cos(beta), math.sin(beta)])
    assert min_gap(b) > -1e-9 * R


def test_m1_range_and_local_h():
    with pytest.raises(ConfigError, match="h_start"):
        build_m1(1.0 * R, r=R)
    h0 = an.h0(R)
    assert np.isclose(mi_local_h(2 * R - h0 + 0.1 * R, R), -h0 + 0.1 * R)
    assert np.isclose(mi_local_h(0.3 * R, R), 0.3 * R)


def test_pump_straight_column_and_fig6_assignment():
    s = build_pump(6, r=R)
    b = s.bodies
    pa = b.pos[s.active_ids]
    assert np.allclose(pa[:, :2], 0.0, atol=1e-12)  # h = 0: straight column on the axis
    assert np.allclose(np.diff(pa[:, 2]), 2 * R)
    assert min_gap(b) > -1e-9 * R
    i, j = touching_pairs(b)
    bond = s.materials.bond
    for n, a in enumerate(s.active_ids):
        for t in s.attached_ids[n]:
            # weakly attached to two wall modules at planar distance 2kr = sqrt(3) r
            assert bond[b.material[a], b.material[t]] == WEAK
            assert np.isclose(np.linalg.norm(b.pos[a] - b.pos[t]), 2 * R)
            assert np.isclose(abs(b.pos[t, 0] - b.pos[a, 0]), 2 * an.K_PUMP * R)
        if n:
            # consecutive modules: opposite walls, opposite rotations, no cohesion
            p = s.active_ids[n - 1]
            assert b.pos[s.attached_ids[n, 0], 0] * b.pos[s.attached_ids[n - 1, 0], 0] < 0
            assert np.allclose(s.torque_axis[n], -s.torque_axis[n - 1])
            assert bond[b.material[a], b.material[p]] == NO_BOND
        nb = set(j[i == a]) | set(i[j == a])
        top = max(b.index[o] for o in nb)
        assert all(b.index[t] == top for t in s.attached_ids[n])


@pytest.mark.parametrize("h_r", [-0.9, -0.3, 0.5, 0.99])
def test_pump_geometry_matches_eqs_27_29(h_r):
    Nz = 5
    s = build_pump(Nz, h_start=h_r * R, r=R)
    b = s.bodies
    pa = b.pos[s.active_ids]
    # consecutive modules touch, each sits 2r from its two wall modules
    assert np.allclose(np.linalg.norm(np.diff(pa, axis=0), axis=1), 2 * R)
    for n in range(Nz):
        for t in s.attached_ids[n]:
            assert np.isclose(np.linalg.norm(pa[n] - b.pos[t]), 2 * R)
    assert min_gap(b) > -1e-9 * R
    # the device touches the top module from above
    dev = s.upper_ids[0]
    assert np.isclose(np.linalg.norm(b.pos[dev] - pa[-1]), b.radius[dev] + R)


def test_m2_m5_primitives_bond_as_defined():
    from catomenv.physics import DEMParams, Simulation
    from catomenv.scenes.primitives import build_m2, build_m5

    s2 = build_m2(r=R)
    s5 = build_m5(r=R)
    for s in (s2, s5):
        assert min_gap(s.bodies) > -1e-9 * R
        sim = Simulation(s.bodies, s.materials, DEMParams())
        for n, a in enumerate(s.active_ids):
            want = sorted(t for t in s.attached_ids[n] if t >= 0)
            assert list(sim.weak_partners(a)) == want
    # M-II: both modules climb B the same way; M-V: one module on two structures
    assert np.allclose(s2.torque_axis[0], s2.torque_axis[1])
    assert s5.attached_ids[0, 0] >= 0 and s5.attached_ids[0, 1] >= 0
    b = s5.bodies
    assert b.frame[s5.attached_ids[0, 0]] != b.frame[s5.attached_ids[0, 1]]
