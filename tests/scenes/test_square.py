"""Square linear actuator scene: counts vs Eqs. (4)-(5), geometry, materials, indexes."""

import numpy as np
import pytest

from catomenv import analytic as an
from catomenv.physics.state import ACTIVE, FIXED, NO_BOND, STRONG, WEAK
from catomenv.scenes import build_square, min_gap, touching_pairs
from catomenv.scenes.square import UPPER_FRAME, active_levels

R = 65e-6
CASES = [
    (2, 1, "single"),
    (4, 1, "single"),
    (8, 2, "single"),
    (5, 3, "single"),
    (12, 2, "double"),
    (9, 4, "double"),
    (11, 1, "double"),
    (3, 2, "double"),
]


@pytest.mark.parametrize("Nz,Nx,window", CASES)
def test_active_count_equals_eqs_4_5(Nz, Nx, window):
    s = build_square(Nz, Nx, window, r=R)
    n1, n2 = an.n_groups(0.0, R, Nz, Nx, 1 if window == "single" else 2)
    assert int((s.bodies.role == ACTIVE).sum()) == n1 + n2 == s.n_active
    # Eq. (4): n_x rows of actives deactivate together; n_x = 2 Nx (Nx + 1)
    assert s.n_active % (2 * Nx * (Nx + 1)) == 0
    # one row leaves group 1 at dH = 2r (Sec. 3.1.1); count the topmost upper-frame row
    top = [
        a
        for a in s.active_ids
        if s.rolling_direction[list(s.active_ids).index(a)] > 0
        and round(s.bodies.pos[a, 2] / (2 * R)) == Nz - 1
    ]
    bot = [
        a
        for a in s.active_ids
        if s.rolling_direction[list(s.active_ids).index(a)] < 0
        and round(s.bodies.pos[a, 2] / (2 * R)) == 2
    ]
    n1b, n2b = an.n_groups(2.0 * R * 1.0001, R, Nz, Nx, 1 if window == "single" else 2)
    assert len(top) + len(bot) == n2b == n1 - n1b


@pytest.mark.parametrize("Nz,Nx,window", CASES[:6])
def test_no_overlap_and_lattice_contacts(Nz, Nx, window):
    s = build_square(Nz, Nx, window, r=R)
    assert min_gap(s.bodies) > -1e-9 * R
    # every body is on the lattice of spacing 2r
    q = s.bodies.pos / (2 * R)
    assert np.allclose(q, np.round(q), atol=1e-9)
    assert s.bodies.n == (2 * Nx + 1) ** 2 * (Nz + 2) - (
        0 if window == "single" else sum(1 for lvl in _gap_sites(Nz, Nx, window))
    )


def _gap_sites(Nz, Nx, window):
    for i in range(-Nx, Nx + 1):
        for j in range(-Nx, Nx + 1):
            if (i + j) % 2:
                fr = UPPER_FRAME if max(abs(i), abs(j)) % 2 == 0 else 0
                for _, g in active_levels(Nz, window, fr):
                    if g >= 0:
                        yield (i, j, g)


@pytest.mark.parametrize("Nz,Nx,window", [(8, 2, "single"), (9, 3, "double")])
def test_fourfold_symmetry(Nz, Nx, window):
    s = build_square(Nz, Nx, window, r=R)
    b = s.bodies
    rot = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    key = lambda p, x: {(tuple(np.round(pp / (2 * R)).astype(int)), *xx) for pp, xx in zip(p, x)}
    attrs = np.stack([b.role, b.material, b.frame, b.dynamic.astype(int)], axis=1).tolist()
    assert key(b.pos, attrs) == key(b.pos @ rot.T, attrs)
    # the torque axes rotate with the structure
    pa = b.pos[s.active_ids]
    ax = {tuple(np.round(p / (2 * R)).astype(int)): a for p, a in zip(pa, s.torque_axis)}
    for p, a in zip(pa @ rot.T, s.torque_axis @ rot.T):
        assert np.allclose(ax[tuple(np.round(p / (2 * R)).astype(int))], a)


def test_materials_and_rolling_lines():
    Nz, Nx = 8, 2
    s = build_square(Nz, Nx, "single", r=R)
    b, bond = s.bodies, s.materials.bond
    i, j = touching_pairs(b)
    for a, c in zip(i, j):
        kind = bond[b.material[a], b.material[c]]
        if b.role[a] == FIXED and b.role[c] == FIXED:
            # strong within a frame, nothing between frames (layers slide freely)
            assert kind == (STRONG if b.frame[a] == b.frame[c] else NO_BOND)
    nbr = {k: set() for k in range(b.n)}
    for a, c in zip(i, j):
        nbr[a].add(c)
        nbr[c].add(a)
    zhat = np.array([0.0, 0.0, 1.0])
    for n, a in enumerate(s.active_ids):
        t = s.attached_ids[n, 0]
        # weak with the rolling line, which is the next layer towards the centre
        assert bond[b.material[a], b.material[t]] == WEAK
        assert np.isclose(np.linalg.norm(b.pos[t] - b.pos[a]), 2 * R)
        assert np.linalg.norm(b.pos[t, :2]) < np.linalg.norm(b.pos[a, :2])
        # highest index among ALL neighbours, strictly above every other cohering one
        others = nbr[a] - {t}
        assert all(b.index[t] >= b.index[o] for o in others)
        assert all(
            b.index[t] > b.index[o] for o in others if bond[b.material[a], b.material[o]] != NO_BOND
        )
        # the next module along the rolling direction has the next index
        d = s.rolling_direction[n]
        nxt = np.flatnonzero(np.all(np.isclose(b.pos, b.pos[t] + d * 2 * R * zhat), axis=1))
        if nxt.size and b.role[nxt[0]] == FIXED and b.frame[nxt[0]] == b.frame[t]:
            assert b.index[nxt[0]] == b.index[t] + 1
        # torque: horizontal, perpendicular to the radial direction; the rolling sense
        # (e_r x z for climbing up) makes the module orbit its rolling line upwards
        ax = s.torque_axis[n]
        assert abs(ax[2]) < 1e-12 and abs(ax @ s.roll_radial[n]) < 1e-12
        orbit = np.cross(ax, s.roll_radial[n])  # direction the centre moves
        assert np.sign(orbit[2]) == d
        # upper-frame actives climb up, lower-frame ones climb down (Sec. 2.3.1)
        assert d == (1 if b.frame[t] != UPPER_FRAME else -1)


def test_double_window_gap_away_from_pushed_module():
    s = build_square(12, 2, "double", r=R)
    b = s.bodies
    occupied = {tuple(np.round(p / (2 * R)).astype(int)) for p in b.pos}
    for n, a in enumerate(s.active_ids):
        i, j, z = np.round(b.pos[a] / (2 * R)).astype(int)
        d = s.rolling_direction[n]
        assert (i, j, z + d) in occupied  # the pushed module touches it
        if 1 <= z - d <= 12:
            assert (i, j, z - d) not in occupied  # empty space on the other side


def test_walls():
    s = build_square(4, 1, "single", r=R)
    b = s.bodies
    assert np.all(~b.dynamic[s.upper_ids]) and np.all(~b.dynamic[s.lower_ids])
    assert np.allclose(b.pos[s.upper_ids, 2], 5 * 2 * R)
    assert np.allclose(b.pos[s.lower_ids, 2], 0.0)
    assert s.upper_ids.size == s.lower_ids.size == 9
    assert int((~b.dynamic).sum()) == 18
