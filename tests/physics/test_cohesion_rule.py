"""The modified cohesion law of Sec. 3.3: index rule, ties, both-ways rule, reconnect modes."""

import numpy as np
import pytest
from physics_helpers import TAU, R, spheres

from catomenv.physics import (
    ACTIVE,
    FIXED,
    RECONNECT_HOLD,
    RECONNECT_INDEX_RULE,
    RECONNECT_RELEASE,
    STRONG,
    WEAK,
    DEMParams,
    MaterialTable,
    Simulation,
)

A_MAT, C_MAT = 0, 1
AC = MaterialTable.from_pairs(2, {(A_MAT, C_MAT): WEAK})


def _row_and_roller(n=4, reconnect=RECONNECT_INDEX_RULE, friction=0.3):
    """Fixed kinematic row C0..C(n-1) (indices ascending) and an active module on top of C0."""
    pos = [[2 * k, 0, 0] for k in range(n)] + [[0, 0, 2]]
    b = spheres(
        pos,
        friction=friction,
        role=[FIXED] * n + [ACTIVE],
        material=[C_MAT] * n + [A_MAT],
        index=list(range(n)) + [0],
        dynamic=[False] * n + [True],
    )
    b.reconnect[n] = reconnect
    b.torque[n] = [0.0, TAU, 0.0]  # rolls towards +x
    return b


def test_active_module_rolls_without_slip_and_reattaches_by_index():
    n = 4
    sim = Simulation(_row_and_roller(n), AC, DEMParams())
    a = n
    assert list(sim.weak_partners(a)) == [0]
    chunk = 25
    partner = 0
    switches = []
    prev_pos = sim.bodies.pos[a].copy()
    samples = []
    for _ in range(6000):
        sim.step(chunk)
        p = sim.bodies.pos[a]
        wp = list(sim.weak_partners(a))
        assert len(wp) == 1  # always attached to exactly one module of the row
        if wp[0] != partner:
            new = wp[0]
            assert new == partner + 1  # ascending indices, one module at a time
            # the switch happened when the new module came into geometric contact
            d_now = np.linalg.norm(p - sim.bodies.pos[new])
            d_before = np.linalg.norm(prev_pos - sim.bodies.pos[new])
            assert d_now <= 2 * R < d_before
            # ... i.e. at 30 degrees from the vertical over the old module
            ang = np.degrees(np.arctan2(p[0] - sim.bodies.pos[partner, 0], p[2]))
            step_deg = np.degrees(np.linalg.norm(p - prev_pos) / (2 * R))
            assert abs(ang - 30.0) <= step_deg + 1e-6
            switches.append(sim.n_steps)
            partner = new
        elif partner == 1:
            # rolling on C1: orbit angle alpha of the centre and rotation theta of the module
            x = p - sim.bodies.pos[1]
            q = sim.bodies.quat[a]
            samples.append((np.arctan2(x[0], x[2]), 2 * np.arctan2(q[2], q[0])))
        prev_pos = p.copy()
        if partner == n - 1:
            break
    assert len(switches) == n - 1
    alpha, theta = np.array(samples).T
    theta = np.unwrap(theta)
    assert alpha.max() - alpha.min() > np.radians(55)  # rolled over most of the 60 degrees
    # rolling without slip over an equal sphere: d(theta) = 2 d(alpha), i.e. w = 2 alpha_dot
    slope = np.polyfit(alpha, theta, 1)[0]
    assert slope == pytest.approx(2.0, rel=1e-4)
    # after the impact transient of the reattachment, theta - 2 alpha stays constant
    late = slice(len(alpha) // 10, None)
    resid = theta[late] - 2 * alpha[late]
    assert resid.max() - resid.min() < 1e-5


def test_no_slip_exactly_while_attached():
    """Relative tangential velocity at the bonded contact vanishes (ratio of w to orbit rate)."""
    sim = Simulation(_row_and_roller(2), AC, DEMParams())
    sim.step(8000)
    b = sim.bodies
    x = b.pos[2] - b.pos[0]
    n = x / np.linalg.norm(x)
    v_contact = b.vel[2] + np.cross(b.angvel[2], -R * n)  # C0 is at rest
    v_t = v_contact - n * (v_contact @ n)
    assert np.linalg.norm(v_t) < 1e-3 * np.linalg.norm(b.vel[2])
    assert np.linalg.norm(b.vel[2]) > 0


def test_tie_attaches_to_every_cohering_neighbour_with_the_max_index():
    # A between two fixed modules of index 1 (as in the pump) and one of index 0 below
    b = spheres(
        [[-np.sqrt(3), 0, 1], [np.sqrt(3), 0, 1], [0, 0, -2], [0, 0, 0]],
        role=[FIXED, FIXED, FIXED, ACTIVE],
        material=[C_MAT] * 3 + [A_MAT],
        index=[1, 1, 0, 0],
        dynamic=[False] * 3 + [True],
    )
    sim = Simulation(b, AC, DEMParams())
    assert sim.n_contacts == 3
    assert list(sim.weak_partners(3)) == [0, 1]
    sim.set_torque([3], [0.0, TAU, 0.0])  # wedged between the two: stays attached to both
    sim.step(5000)
    assert list(sim.weak_partners(3)) == [0, 1]


def test_max_index_is_over_all_neighbours_cohering_or_not():
    # A touches C (cohering, index 0) and X (non-cohering material 2, index 5)
    mt = MaterialTable.from_pairs(3, {(A_MAT, C_MAT): WEAK})
    b = spheres(
        [[0, 0, -2], [2, 0, 0], [0, 0, 0]],
        role=[FIXED, FIXED, ACTIVE],
        material=[C_MAT, 2, A_MAT],
        index=[0, 5, 0],
        dynamic=[False, False, True],
    )
    sim = Simulation(b, mt, DEMParams())
    assert sim.n_contacts == 2
    assert list(sim.weak_partners(2)) == []
    # same scene with X given index 0: A attaches to C
    b.index[1] = 0
    assert list(Simulation(b, mt, DEMParams()).weak_partners(2)) == [0]


def test_rule_must_hold_both_ways_for_two_active_modules():
    mt = MaterialTable.from_pairs(3, {(0, 1): WEAK})
    b = spheres([[0, 0, 0], [2, 0, 0]], role=[ACTIVE, ACTIVE], material=[0, 1], index=[3, 2])
    assert list(Simulation(b, mt, DEMParams()).weak_partners(0)) == [1]
    # a third (non-cohering) module of index 9 touching the second one: the second no
    # longer sees the first as its highest-index neighbour, so no bond although the first does
    b3 = spheres(
        [[0, 0, 0], [2, 0, 0], [2, 2, 0]],
        role=[ACTIVE, ACTIVE, FIXED],
        material=[0, 1, 2],
        index=[3, 2, 9],
    )
    sim = Simulation(b3, mt, DEMParams())
    assert sim.n_contacts == 2
    assert list(sim.weak_partners(0)) == []


def _pressed_roller(reconnect):
    b = spheres(
        [[0, 0, 0], [0, 0, 2]], role=[FIXED, ACTIVE], material=[C_MAT, A_MAT], dynamic=[False, True]
    )
    b.force[1] = [0.0, 0.0, -1e-7]  # keeps the contact closed after the bond is released
    b.reconnect[1] = reconnect
    return b


def test_release_breaks_weak_bonds_and_index_rule_restores_them():
    sim = Simulation(_pressed_roller(RECONNECT_INDEX_RULE), AC, DEMParams())
    sim.step(100)
    assert list(sim.weak_partners(1)) == [0]
    sim.bodies.reconnect[1] = RECONNECT_RELEASE
    sim.step(1)
    assert list(sim.weak_partners(1)) == []
    assert sim.n_contacts == 1  # SetBreakingState: the contact stays, frictional
    sim.step(1000)
    assert list(sim.weak_partners(1)) == []
    sim.bodies.reconnect[1] = RECONNECT_INDEX_RULE
    sim.step(1)
    assert list(sim.weak_partners(1)) == [0]


def test_hold_keeps_the_current_bond_and_makes_none():
    n = 3
    sim = Simulation(_row_and_roller(n, reconnect=RECONNECT_HOLD), AC, DEMParams())
    assert list(sim.weak_partners(n)) == []  # HOLD creates nothing, not even initially
    sim = Simulation(_row_and_roller(n), AC, DEMParams())
    sim.bodies.reconnect[n] = RECONNECT_HOLD
    sim.step(40000)
    c = sim.contacts()
    touching = set(c["j"][c["i"] == 1]) | set(c["i"][c["j"] == 1])
    assert n in touching  # it reached the next module...
    assert list(sim.weak_partners(n)) == [0]  # ...but did not reattach


def test_initial_bonds_within_detection_tolerance():
    mt = MaterialTable.from_pairs(1, {(0, 0): STRONG})
    gap = 0.5e-3  # relative to r, inside detect_tol = 1e-3
    b = spheres([[0, 0, 0], [2 + gap, 0, 0], [4 + gap + 2.5e-3, 0, 0]])
    sim = Simulation(b, mt, DEMParams(detect_tol=1e-3))
    c = sim.contacts()
    assert list(zip(c["i"], c["j"], c["kind"])) == [(0, 1, STRONG)]
    sim2 = Simulation(b, mt, DEMParams(detect_tol=3e-3))
    assert sim2.contacts()["i"].size == 2
