"""Parameters, errors, determinism, detection, outputs (stress, reaction, unbalanced force)."""

import math

import numpy as np
import pytest
from physics_helpers import KN, TAU, M, R, spheres

from catomenv.errors import ConfigError, InstabilityError
from catomenv.physics import (
    BLOCK_RX,
    BLOCK_RY,
    BLOCK_RZ,
    NO_BOND,
    STRONG,
    WEAK,
    DEMParams,
    MaterialTable,
    Simulation,
    critical_dt,
)
from catomenv.physics.detect import candidate_pairs


@pytest.mark.parametrize(
    "kw, field",
    [
        ({"dt": -1.0}, "DEMParams.dt"),
        ({"dt_safety": 1.5}, "DEMParams.dt_safety"),
        ({"damping": 1.0}, "DEMParams.damping"),
        ({"damping": float("nan")}, "DEMParams.damping"),
        ({"detect_tol": -1e-3}, "DEMParams.detect_tol"),
        ({"verlet_skin": 0.0}, "DEMParams.verlet_skin"),
        ({"verlet_skin": 1e-4, "detect_tol": 1e-3}, "DEMParams.verlet_skin"),
        ({"max_contacts_per_body": 0}, "DEMParams.max_contacts_per_body"),
        ({"watchdog": "yes"}, "DEMParams.watchdog"),
        ({"alpha_kr": -1.0}, "DEMParams.alpha_kr"),
    ],
)
def test_bad_params_name_the_field(kw, field):
    with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
        DEMParams(**kw)


def test_params_are_frozen():
    p = DEMParams()
    with pytest.raises(AttributeError):
        p.dt = 1e-9


def test_dt_above_critical_is_refused_with_the_numbers(no_cohesion):
    b = spheres([[0, 0, 0], [2, 0, 0]])
    crit = critical_dt(b)
    with pytest.raises(ConfigError, match=r"DEMParams\.dt = .* above the critical") as e:
        Simulation(b, no_cohesion, DEMParams(dt=1.01 * crit))
    assert f"{crit:.6g}" in str(e.value)
    sim = Simulation(b, no_cohesion, DEMParams(dt=crit))
    assert sim.dt == crit
    assert Simulation(b, no_cohesion, DEMParams(dt_safety=0.3)).dt == pytest.approx(0.3 * crit)


def test_bad_scene_inputs(no_cohesion):
    b = spheres([[0, 0, 0], [2, 0, 0]], material=[0, 3])
    with pytest.raises(ConfigError, match="Bodies.material"):
        Simulation(b, no_cohesion)
    sim = Simulation(spheres([[0, 0, 0], [2, 0, 0]], dynamic=[False, True]), no_cohesion)
    with pytest.raises(ConfigError, match="kinematic"):
        sim.set_velocity([1], [1.0, 0, 0])
    with pytest.raises(ConfigError, match="torque"):
        sim.set_torque([1], [[1.0, 2.0]])
    with pytest.raises(ConfigError, match="NaN"):
        sim.set_torque([1], [np.nan, 0, 0])
    with pytest.raises(ConfigError, match="ids"):
        sim.set_torque([5], [0, 0, 0])


def test_instability_is_reported_with_step_body_and_quantity(no_cohesion):
    b = spheres([[0, 0, 0], [2, 0, 0], [4, 0, 0]], dynamic=[True, True, True])
    b.force[1] = [0.0, 1e3, 0.0]  # absurd load: |v| dt exceeds 0.1 r within a few steps
    sim = Simulation(b, no_cohesion, DEMParams())
    with pytest.raises(InstabilityError) as e:
        sim.step(10000)
    assert e.value.body == 1
    assert e.value.quantity == "velocity"
    assert 0 < e.value.step < 10000
    a = 1e3 / M
    # the first step at which a n dt^2 > 0.1 r
    assert e.value.step == math.ceil(0.1 * R / (a * sim.dt**2))


def test_nan_torque_written_by_a_driver_is_caught(no_cohesion):
    sim = Simulation(spheres([[0, 0, 0]]), no_cohesion)
    sim.bodies.torque[0, 2] = np.nan
    with pytest.raises(InstabilityError) as e:
        sim.step(3)
    assert e.value.quantity == "angular velocity" and e.value.step == 1


def _random_scene(seed=3):
    rng = np.random.default_rng(seed)
    g = np.stack(np.meshgrid(*[np.arange(4)] * 3, indexing="ij"), -1).reshape(-1, 3) * 2.0
    b = spheres(
        g + rng.normal(scale=1e-4, size=g.shape),
        friction=0.3,
        material=rng.integers(0, 2, len(g)),
        role=rng.integers(0, 2, len(g)),
        index=rng.integers(0, 4, len(g)),
    )
    b.vel[:] = rng.normal(scale=1e-2, size=g.shape)
    b.angvel[:] = rng.normal(scale=100.0, size=g.shape)
    b.torque[::5] = [0, 0, TAU]
    return b, MaterialTable.from_pairs(2, {(0, 0): STRONG, (0, 1): WEAK, (1, 1): WEAK})


def test_same_inputs_give_bit_identical_outputs():
    runs = []
    for _ in range(2):
        b, mt = _random_scene()
        sim = Simulation(b, mt, DEMParams())
        sim.step(3000)
        c = sim.contacts()
        runs.append(
            (
                sim.bodies.pos.copy(),
                sim.bodies.quat.copy(),
                c["fs"],
                c["kind"],
                sim.energy()["balance_error"],
            )
        )
    for a, b_ in zip(*runs):
        assert np.array_equal(a, b_)


def test_candidate_pairs_match_brute_force():
    rng = np.random.default_rng(0)
    pos = rng.uniform(0, 20 * R, size=(300, 3))
    rad = rng.uniform(0.5 * R, 1.5 * R, size=300)
    skin = 0.05 * R
    pi, pj, cnt = candidate_pairs(pos, rad, skin)
    got = set(zip(pi[:cnt].tolist(), pj[:cnt].tolist()))
    d = np.linalg.norm(pos[:, None] - pos[None], axis=2)
    i, j = np.nonzero(np.triu(d < rad[:, None] + rad[None] + skin, k=1))
    assert got == set(zip(i.tolist(), j.tolist()))
    assert all(np.diff(pi[:cnt] * 300 + pj[:cnt]) > 0)  # sorted by (i, j)


@pytest.mark.parametrize("kind", [STRONG, NO_BOND])
def test_shear_state_survives_verlet_rebuilds_under_load(kind):
    """A loaded pair dragged by its kinematic body across many Verlet rebuilds against the
    same pair at rest (undamped, so the dynamics are Galilean invariant): the shear force,
    the normal force and the bond moments must agree at every check, rebuilds included.
    A rebuild that dropped or zeroed the interaction state would release the shear spring
    (a jump of the order of the load) and the body would oscillate about another state."""
    n_load = 1e-7
    t_load = 0.3 * 0.5 * n_load  # 0.3 of the Coulomb limit (the undamped peak stays below)
    un0 = n_load / KN  # start at the static overlap: no normal oscillation
    runs = {}
    for moving in (False, True):
        b = spheres([[0, 0, 0], [0, 0, 2 - un0 / R]], friction=0.5, dynamic=[False, True])
        b.force[1] = [t_load, 0.5 * t_load, -n_load]
        if kind == NO_BOND:  # no rolling resistance: keep the frictional contact sticking
            b.blocked[1] = BLOCK_RX | BLOCK_RY | BLOCK_RZ
        if moving:
            b.vel[:] = [2e-2, -1e-2, 5e-3]  # both bodies: the pair drifts as a whole
        mt = MaterialTable.from_pairs(1, {(0, 0): STRONG} if kind == STRONG else {})
        runs[moving] = Simulation(b, mt, DEMParams(damping=0.0))
    rest, move = runs[False], runs[True]
    fs_seen = []
    for _ in range(40):
        rest.step(1013)  # not a multiple of the ~78-step period of the shear oscillation
        move.step(1013)
        c0, c1 = rest.contacts(), move.contacts()
        assert c0["kind"].tolist() == c1["kind"].tolist() == [kind]
        fs_seen.append(np.linalg.norm(c0["fs"]))
        np.testing.assert_allclose(c1["fs"], c0["fs"], rtol=0, atol=1e-6 * t_load)
        np.testing.assert_allclose(c1["fn"], c0["fn"], rtol=1e-6)
        np.testing.assert_allclose(c1["moment_bending"], c0["moment_bending"], rtol=0,
                                   atol=1e-6 * t_load * R)  # fmt: skip
    # the shear spring carries the load (ringing undamped about it)
    assert t_load < max(fs_seen) < 3.0 * t_load
    assert rest.n_rebuilds == 1 and move.n_rebuilds > 10
    half_skin = 0.5 * DEMParams().verlet_skin * R
    assert np.linalg.norm(move.bodies.pos[0] - rest.bodies.pos[0]) > 10 * half_skin


def test_reaction_force_stress_and_unbalanced_force():
    """A dynamic sphere pressed between two kinematic walls (groups 1 and 2)."""
    b = spheres([[0, 0, -2], [0, 0, 0], [0, 0, 2]], dynamic=[False, True, False], group=[1, -1, 2])
    f = 2e-7
    b.force[1] = [0.0, 0.0, f]  # pushes up into the top wall (the bottom stays just touching)
    sim = Simulation(b, MaterialTable.from_pairs(1, {}), DEMParams(damping=0.3))
    sim.step(20000)
    assert sim.unbalanced_force() < 1e-6
    assert sim.reaction_force(2) == pytest.approx([0.0, 0.0, f], rel=1e-6, abs=1e-20)
    assert np.all(sim.reaction_force(1) == 0.0)
    assert set(sim.reaction_forces()) == {1, 2}
    s = sim.stress()
    un = f / KN
    v = 4.0 / 3.0 * math.pi * R**3
    # sigma = (1/V) f (x) l: compression along z is negative (Yade's sign)
    assert s[1, 2, 2] == pytest.approx(-f * (R - un / 2) / v, rel=1e-9)
    assert s[2, 2, 2] == pytest.approx(-f * (R - un / 2) / v, rel=1e-9)
    assert np.abs(s[1] - np.diag(np.diag(s[1]))).max() < 1e-9 * abs(s[1, 2, 2])
    # an unbalanced state: remove the wall's support by pulling the load away
    sim.set_force([1], [0.0, 0.0, -f])
    sim.step(1)
    assert sim.unbalanced_force() > 0.5


def test_kinematic_body_moves_with_prescribed_velocity(no_cohesion):
    b = spheres([[0, 0, 0]], dynamic=[False])
    sim = Simulation(b, no_cohesion, DEMParams())
    sim.set_velocity([0], [1e-3, 0, 0], angvel=[0, 0, 10.0])
    sim.step(1000)
    assert sim.bodies.pos[0, 0] == pytest.approx(1000 * sim.dt * 1e-3, rel=1e-12)
    q = sim.bodies.quat[0]
    assert 2 * math.atan2(q[3], q[0]) == pytest.approx(1000 * sim.dt * 10.0, rel=1e-9)
    assert sim.time == pytest.approx(1000 * sim.dt, rel=1e-12) and sim.n_steps == 1000


def test_bare_benchmark_kernel_matches_the_full_kernel_on_a_bonded_packing():
    """The benchmark's lower bound runs the same law: bit-identical on a static bond list."""
    from catomenv.bench.dem import bare_groups, packing
    from catomenv.physics.bare import bare_steps

    b, mt = packing(4, 3, 3)
    full = Simulation(b, mt, DEMParams())
    ref = Simulation(b, mt, DEMParams())
    live = ref.contacts()["i"].size
    assert live == ref.verlet_pairs().shape[0]  # every Verlet row is a bond here
    full.step(300)
    assert bare_steps(300, *bare_groups(ref)) == 300
    assert full.n_rebuilds == 1
    assert np.array_equal(full.bodies.pos, ref.bodies.pos)
    assert np.array_equal(full.bodies.quat, ref.bodies.quat)
    assert np.abs(ref.bodies.pos - b.pos).max() > 0  # it moved (torques on every 7th module)


def test_stretched_bond_outside_the_verlet_range_is_kept():
    """An unbreakable bond pulled to 0.2 r: the pair leaves the candidate range of later
    rebuilds, but live interactions are never dropped."""
    b = spheres([[0, 0, 0], [2, 0, 0]])
    b.vel[1] = [1e-1, 0.0, 0.0]
    b.dynamic[:] = False
    sim = Simulation(b, MaterialTable.from_pairs(1, {(0, 0): WEAK}), DEMParams())
    steps = int(0.2 * R / (1e-1 * sim.dt))
    sim.step(steps)
    assert sim.n_rebuilds > 5
    c = sim.contacts()
    stretch = sim.bodies.pos[1, 0] - 2 * R
    assert stretch > 0.1 * R > DEMParams().verlet_skin * R
    assert c["kind"].tolist() == [WEAK]
    assert c["fn"][0] == pytest.approx(KN * c["overlap"][0], rel=1e-12)
    # forces are those of the last step, before its final drift of v dt
    assert -c["overlap"][0] == pytest.approx(stretch - 1e-1 * sim.dt, rel=1e-9)


def test_contact_capacity_grows_instead_of_dropping(no_cohesion):
    b = spheres(np.stack(np.meshgrid(*[np.arange(3)] * 3, indexing="ij"), -1).reshape(-1, 3) * 2)
    small = Simulation(b, no_cohesion, DEMParams(max_contacts_per_body=1))
    big = Simulation(b, no_cohesion, DEMParams(max_contacts_per_body=64))
    assert small.n_capacity_growths == 1 and big.n_capacity_growths == 0
    assert small.capacity >= 54 and big.capacity == 64 * 27 // 2
    assert small.n_contacts == big.n_contacts == 54  # 3 * 3 * 3 * 2 lattice bonds


def test_critical_dt_includes_the_bond_rotation_limit():
    """Strong bonds add rotational springs: dt_rot = min sqrt(2 I / sum max(kr, ktw))."""
    g = np.stack(np.meshgrid(*[np.arange(3)] * 3, indexing="ij"), -1).reshape(-1, 3) * 2
    b = spheres(g)
    sim = Simulation(b, MaterialTable.from_pairs(1, {(0, 0): STRONG}), DEMParams())
    kr = 2 * R * R * 0.3 * KN
    inertia = 0.4 * M * R * R
    assert sim.rotational_dt == pytest.approx(math.sqrt(2 * inertia / (6 * kr)), rel=1e-12)
    assert sim.critical_dt == sim.rotational_dt < sim.pwave_dt == critical_dt(b)
    assert sim.dt == pytest.approx(0.3 * sim.rotational_dt, rel=1e-12)
    free = Simulation(b, MaterialTable.from_pairs(1, {}), DEMParams())
    assert free.rotational_dt == math.inf and free.critical_dt == critical_dt(b)


def test_large_initial_overlap_is_refused_unless_allowed(no_cohesion):
    b = spheres([[0, 0, 0], [1.95, 0, 0]])
    with pytest.raises(ConfigError, match=r"bodies 0 and 1 .*DEMParams\.max_initial_overlap"):
        Simulation(b, no_cohesion)
    sim = Simulation(b, no_cohesion, DEMParams(max_initial_overlap=0.1))
    assert sim.initial_overlap["relative"] == pytest.approx(0.05, rel=1e-9)


def test_skip_kinematic_pairs_keeps_the_dynamics_and_drops_only_those_pairs():
    """Kinematic column (strong bonds between kinematic modules, its foot pulled down) with
    a pressed dynamic module bonded on top: skipping the kinematic-kinematic pairs leaves
    the motion bit-identical; only those pairs vanish (their forces and elastic energy),
    and the ledger still closes."""
    mt = MaterialTable.from_pairs(1, {(0, 0): STRONG})
    runs = {}
    for skip in (False, True):
        b = spheres([[0, 0, 0], [0, 0, 2], [0, 0, 4], [0, 0, 6]], dynamic=[False] * 3 + [True])
        b.force[3] = [0.0, 0.0, -1e-7]
        b.torque[3] = [0.0, TAU, 0.0]
        b.vel[0] = [0.0, 0.0, -1e-4]  # stretches the kinematic bond (0, 1)
        sim = Simulation(b, mt, DEMParams(skip_kinematic_pairs=skip))
        sim.step(3000)
        runs[skip] = sim
    full, skip = runs[False], runs[True]
    assert np.array_equal(full.bodies.pos, skip.bodies.pos)
    assert np.array_equal(full.bodies.quat, skip.bodies.quat)
    pairs = lambda s: sorted(zip(s.contacts()["i"].tolist(), s.contacts()["j"].tolist()))
    assert pairs(full) == [(0, 1), (1, 2), (2, 3)]
    assert pairs(skip) == [(2, 3)]
    assert np.array_equal(full.body_forces[3], skip.body_forces[3])
    assert np.all(skip.body_forces[0] == 0.0) and np.any(full.body_forces[0] != 0.0)
    e = skip.energy()
    assert abs(e["balance_error"]) < 1e-6 * e["torque_work"] + 1e-25
    with pytest.raises(ConfigError, match=r"DEMParams\.skip_kinematic_pairs"):
        DEMParams(skip_kinematic_pairs="yes")
