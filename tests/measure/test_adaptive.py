"""The self-checking quasi-static program (catomenv.measure.adaptive): every point carries
its evidence, friction locks are refined away, non-unique points are flagged, and the easy
points cost nothing extra."""

import dataclasses
import math

import numpy as np
import pytest

from catomenv import analytic as an
from catomenv.config import configs_dir, load_config
from catomenv.errors import ConfigError
from catomenv.measure.adaptive import Refinement
from catomenv.measure.quasistatic import analytic_columns, driver_from_config, run_program
from catomenv.physics import RECONNECT_RELEASE

R = 65e-6
TAU = 16e-12


def _m1(**ov):
    return load_config(configs_dir() / "primitive_m1.yaml").with_overrides(
        {"program.kind": "lifting", "program.n_points": 2, "program.dH_end_r": 0.99, **ov}
    )


def _dev(cfg, curve):
    a = curve.arrays()
    return a["lifting_N"] / analytic_columns(cfg, a["dH_m"])["analytic_lifting_N"] - 1.0


def test_easy_points_are_measured_once_bit_for_bit_as_the_fixed_program():
    """Clean diagnostics: status converged at level 0, the same forces and steps as the
    fixed program (tolerance 0), so the check costs no DEM step."""
    cfg = load_config(configs_dir() / "primitive_m1.yaml").with_overrides(
        {"program.n_points": 3}
    )
    fixed = run_program(cfg.with_overrides({"program.tolerance": 0.0}))
    checked = run_program(cfg)
    pts_f = fixed.lifting + fixed.yielding
    pts_c = checked.lifting + checked.yielding
    assert [p.force for p in pts_f] == [p.force for p in pts_c]
    assert [p.steps for p in pts_f] == [p.steps for p in pts_c]
    assert fixed.steps == checked.steps
    for p in pts_c:
        assert p.status == "converged" and p.level == 0 and len(p.history) == 1
        assert p.diagnostics.unique and p.diagnostics.n_unmobilised == 0
        assert p.estimate <= 1e-3  # the friction deficit of a mobilised point
    assert all(p.status == "converged" and p.diagnostics is None for p in pts_f)


def test_a_friction_lock_of_the_fast_program_is_flagged_and_refined_to_the_slow_force():
    """M-I at mu = 0.2 with a short constant-speed final approach: friction is left inside
    the cone (several % off Eq. (16)); the diagnostics see it, the refinement brings the
    point to the slow program's force within the tolerance."""
    fast = {"program.creep_s0": 0.2, "program.creep_profile": "linear"}
    tol = 0.01
    locked = run_program(_m1(**fast, **{"program.tolerance": 0.0}))
    slow_cfg = _m1(**{"program.tolerance": 0.0, "program.speed": 0.005, "program.creep_s0": 10})
    slow = run_program(slow_cfg)
    assert np.max(np.abs(_dev(slow_cfg, slow))) < 1e-4
    assert np.max(np.abs(_dev(slow_cfg, locked))) > 0.03  # the lock
    cfg = _m1(**fast, **{"program.tolerance": tol})
    checked = run_program(cfg)
    for p, ref in zip(checked.lifting, slow.lifting):
        h0 = p.history[0]
        assert h0[3] > tol  # the friction deficit of the first setting flags it
        assert p.status == "refined" and p.level >= 1 and p.estimate <= tol
        assert abs(p.force / ref.force - 1.0) <= tol
        # a longer final approach gave it: a re-approach of the end state over 3 creep
        # lengths, or a slower re-measurement of the increment
        assert p.settings["creep_s0"] > 0.2
        if not p.settings["reapproach"]:
            assert p.settings["speed_m_per_s"] < 0.05
        assert p.steps > h0[2]  # the refinement's cost is counted


def _pump4(**ov):
    return load_config(configs_dir() / "pump_nz4.yaml").with_overrides(
        {"module.mu": 0.1, "module.E": 50e6, "program.max_refinements": 1, **ov}
    )


def test_straight_pump_column_is_indeterminate():
    """At the straight column (h = 0) every module also touches the opposite wall: the
    contact set admits a range of equilibrium forces (the settings agree here, but
    friction is not mobilised and the range stays), so the point is given as a status,
    not a force; 0.2 r further the column is a mechanism again and the force unique."""
    cfg = _pump4(**{"program.dH_end_r": 0.2, "program.n_points": 2})
    straight, mid = run_program(cfg).lifting
    assert straight.status == "indeterminate"
    assert math.isnan(straight.force) and np.isfinite(straight.measured)
    d = straight.diagnostics
    assert not d.unique and d.n_free > 0
    assert d.range_hi_N - d.range_lo_N > 0.01 * straight.measured
    # (the first setting leaves a lock there; one refinement level finds Eq. (6), a second
    # would confirm it: "budget" with max_refinements = 1)
    assert mid.status in ("converged", "refined", "budget") and mid.diagnostics.unique
    assert abs(mid.force / an.pump_force(mid.dH, R, TAU, 4, 0.1, 1) - 1) < 1e-3


def test_a_wall_nothing_touches_is_jammed_not_a_converged_zero():
    """The same pump reaching the next straight column (dH = 2r) from 1.6 r in 0.2 r
    increments stops short of the device: the force is 0 because nothing touches the
    wall, at every setting tried, and the status says so."""
    cfg = _pump4(**{"program.dH_start_r": 1.6, "program.dH_end_r": 2.0, "program.n_points": 3})
    a = run_program(cfg).arrays()
    assert list(a["lifting_status"][:2]) == ["converged", "converged"]
    assert a["lifting_status"][2] == "jammed"
    assert a["lifting_N"][2] == 0.0 and a["lifting_wall_contacts"][2] == 0
    assert a["lifting_level"][2] == 1  # a slower setting was tried before saying so


def test_stroke_past_the_climbing_room_is_refused():
    cfg = load_config(configs_dir() / "pump_nz10.yaml")
    with pytest.raises(ConfigError, match=r"program\.dH_end_r.*climbing room.*column_above"):
        cfg.with_overrides({"module.mu": 0.2, "program.dH_end_r": 6, "program.n_points": 61})
    ok = cfg.with_overrides({"program.dH_end_r": 6, "scene.column_above": 3})
    assert ok.program.dH_end_r == 6
    with pytest.raises(ConfigError, match="climbing room"):
        load_config(configs_dir() / "primitive_m1.yaml").with_overrides(
            {"program.dH_end_r": 4.5})


def test_refinement_settings_are_validated_and_slow_down():
    base = driver_from_config(_m1()).approach
    ref = Refinement(tolerance=0.02)
    a2 = ref.approach(base, 2)
    assert a2.speed == pytest.approx(base.speed * 0.25**2)
    assert a2.creep_s0 == pytest.approx(base.creep_s0 * 4)
    assert a2.creep_steps == 4 * base.creep_steps
    assert ref.approach(base, 0) is base
    for bad in ({"tolerance": 0.0}, {"tolerance": 2.0}, {"max_levels": -1}, {"budget": 0.5},
                {"speed_factor": 1.5}, {"reapproaches": -1}, {"back_creeps": 0.5}):  # fmt: skip
        with pytest.raises(ConfigError):
            dataclasses.replace(ref, **bad)


# ---------------------------------------------------------------- what refinement costs
def test_an_indeterminate_point_does_not_spend_the_whole_budget():
    """The straight pump column with the default refinement (4 levels, 40x budget): a
    re-approach of the end state reproduces the force without mobilising friction (so no
    second one is tried), one slower re-measurement reproduces the force and the
    unmobilised friction and the range stays wide, so the point is called indeterminate
    there instead of after all four levels (which cost 17x the first measurement)."""
    cfg = _pump4(**{"program.dH_end_r": 0.0, "program.n_points": 1,
                    "program.max_refinements": 4})  # fmt: skip
    (straight,) = run_program(cfg).lifting
    assert straight.status == "indeterminate" and math.isnan(straight.force)
    assert straight.level == 2 and straight.settings["reapproach"] == 0
    assert straight.steps <= 4 * straight.history[0][2]
    d = straight.diagnostics
    assert not d.unique and d.range_hi_N - d.range_lo_N > 0.01 * straight.measured


def test_a_lattice_point_whose_range_is_open_below_stops_after_one_reapproach():
    """Fig. 8 (8x2, mu = 0.2) at dH = 2r: pinched modules hold a self-stress that friction
    carries at any size and that lowers the wall force, so the contact set has no lifting
    limit state. The first setting and a re-approach of its end state both end with the
    range open below: indeterminate, for a third of the first cost (a slower
    re-measurement took 1.6x the first cost, three of them 25x, before)."""
    cfg = load_config(configs_dir() / "square_8x2_single.yaml").with_overrides(
        {"module.E": 200e6, "program.kind": "lifting", "program.dH_start_r": 1.6,
         "program.dH_end_r": 2.0, "program.n_points": 2})  # fmt: skip
    before, lattice = run_program(cfg).lifting
    assert before.status == "converged"
    assert lattice.status == "indeterminate" and lattice.level == 1
    assert lattice.settings["reapproach"] == 1
    assert [h[4] for h in lattice.history] == [math.inf, math.inf]  # open at both settings
    assert lattice.diagnostics.range_lo_N == -math.inf
    assert lattice.history[0][3] > 0.01  # flagged: friction not mobilised
    assert lattice.steps <= 1.5 * lattice.history[0][2]


def test_a_strut_lock_is_refined_not_called_indeterminate():
    """The held-out 4x2 square (mu = 0.3, E = 100 MPa) at 3.3 r: the fast program leaves a
    module friction-locked as a strut (several times Eq. (1)); its equilibrium range is
    unbounded *above* at the first two settings and bounded below by Eq. (1), the
    lifting limit state. The refinement goes on to the first setting with clean
    diagnostics and gives Eq. (1) (the slow program's force), without a confirmation
    level: an early stop on "unbounded at two settings" would call it indeterminate."""
    cfg = load_config(configs_dir() / "square_4x1_single.yaml").with_overrides(
        {"scene.Nx": 2, "module.mu": 0.3, "module.E": 100e6, "program.kind": "lifting",
         "program.dH_start_r": 3.0, "program.dH_end_r": 3.3, "program.n_points": 2})  # fmt: skip
    _, lock = run_program(cfg).lifting
    eq1 = an.square_force(lock.dH, R, TAU, 4, 2, 0.3, 1, 1)
    assert lock.history[0][1] > 2.0 * eq1  # the lock
    assert lock.history[0][4] == math.inf and lock.history[1][4] == math.inf
    assert lock.status == "refined" and lock.level == 2
    # no re-approach of the end state was tried: an unbounded range is a self-stress the
    # increment's path set, only a slower increment undoes it
    assert [h[0] for h in lock.history] == [0, 1, 2] and lock.settings["reapproach"] == 0
    assert abs(lock.force / eq1 - 1.0) < 1e-3
    h = lock.history[-1]
    assert h[3] <= 0.01 and h[4] <= 0.01  # accepted on clean diagnostics
    assert lock.estimate <= 0.01
    assert lock.steps <= 10 * lock.history[0][2]


def test_a_frozen_deficit_stops_the_refinement_with_status_budget():
    """The shipped pump (mu = 0.04) at the straight column: a pair of counter-rotating
    modules sticks (3.8 % of the wall force of friction not mobilised) and a slower
    setting reproduces the force and that friction exactly (so does a re-approach before
    it). Re-measuring the increment cannot release it, so the refinement stops after one
    slower level (four before, 9x the cost) and the point is not certified: budget, with
    the deficit as its estimate."""
    cfg = load_config(configs_dir() / "pump_nz4.yaml").with_overrides(
        {"program.dH_end_r": 0.0, "program.n_points": 1})
    (p,) = run_program(cfg).lifting
    assert p.status == "budget" and p.level == 2 and p.settings["reapproach"] == 0
    d0, d1 = p.history[0][3], p.history[2][3]
    assert d1 > 0.01 and abs(d1 - d0) <= 0.01 * d1
    assert abs(p.history[2][1] / p.history[0][1] - 1.0) <= 0.01
    assert p.estimate >= d1 and np.isfinite(p.force)


def _diag(force, lo, hi, deficit=0.0):
    from catomenv.measure.diagnose import PointDiagnostics

    return PointDiagnostics(unique=False, range_lo_N=lo, range_hi_N=hi, friction_deficit=deficit,
                            n_free=1)  # fmt: skip


def test_limit_end_of_the_range_accepts_lifting_at_its_bottom_and_yield_at_its_top():
    from catomenv.measure.adaptive import clean_estimate, limit_open

    floor, tol = TAU / R, 0.01
    F = 1e-5
    # lifting at the bottom of a 5 % range: the rest of the range is the yield side
    d = _diag(F, 0.998 * F, 1.05 * F, deficit=0.003)
    assert d.limit_gap(F, floor, True) == pytest.approx(0.002)
    assert clean_estimate(F, d, tol, floor, True) == pytest.approx(0.005)
    # the same range is not clean for a yield point at its bottom
    assert clean_estimate(F, d, tol, floor, False) is None
    assert clean_estimate(1.049 * F, d, tol, floor, False) is not None
    # friction not mobilised: never clean
    assert clean_estimate(F, _diag(F, F, 1.05 * F, deficit=0.02), tol, floor, True) is None
    # open towards the limit state: no lifting force, however the DEM ends
    op = _diag(F, -math.inf, 1.01 * F)
    assert limit_open(op, True) and not limit_open(op, False)
    assert clean_estimate(F, op, tol, floor, True) is None
    # open on the other side (a strut lock above Eq. (1)): refinable
    strut = _diag(3 * F, F, math.inf)
    assert not limit_open(strut, True) and limit_open(strut, False)
    assert strut.limit_gap(3 * F, floor, True) == pytest.approx(2 / 3)


def test_a_released_module_that_did_not_slip_is_not_counted_as_unmobilised_friction():
    """A released module (a free sphere) is carried along by its neighbours: where it does
    not slip, its sticking friction is no lock of the mechanism (the uniqueness analysis,
    where it is a free body, says whether it changes the wall force)."""
    from catomenv.measure.diagnose import contact_table

    cfg = load_config(configs_dir() / "primitive_m1.yaml")
    drv = driver_from_config(cfg)
    drv.sim.step(200)
    drv.mark_reference()  # no slip since: every contact sticks
    t = contact_table(drv)
    act = drv.scene.active_ids[0]
    touches = (t["i"] == act) | (t["j"] == act)
    frictional = np.isfinite(t["mobilisation"]) & touches & (t["fn"] > 0)
    assert np.any(t["considered"] & frictional)
    drv.released[:] = True
    t = contact_table(drv)
    assert not np.any(t["considered"] & frictional)


# ------------------------------------------------- impacts of drifting released modules
def test_a_released_module_that_touches_nothing_is_stopped_and_one_that_touches_is_not():
    """A free sphere keeps its velocity (no force, so no local damping): the refinement
    brings it to rest, the quasi-static limit of its motion; a released module still in
    contact, and every other body, keep theirs."""
    cfg = load_config(configs_dir() / "square_4x1_single.yaml")
    drv = driver_from_config(cfg)
    drv.sim.step(100)
    b = drv.sim.bodies
    act = drv.scene.active_ids
    drv.released[:2] = True  # as check_deactivation does: torque 0, weak bonds broken
    b.reconnect[act[:2]] = RECONNECT_RELEASE
    drv.sim.set_torque(act[:2], (0.0, 0.0, 0.0))
    drv.sim.step(2)
    b.pos[act[0]] += np.array([0.0, 50 * R, 0.0])  # far from everything: free flight
    b.vel[act[0]] = 1e-3
    b.angvel[act[0]] = 10.0
    drv.sim.step(1)  # the contact list of the new positions
    before, spin = b.vel.copy(), b.angvel.copy()
    assert np.all(before[act[0]] == 1e-3) and np.any(before[act[1]] != 0.0)
    assert drv.stop_free_released() == 1
    assert not b.vel[act[0]].any() and not b.angvel[act[0]].any()
    assert np.array_equal(b.angvel[act[1]], spin[act[1]])
    others = np.ones(b.n, dtype=bool)
    others[act[0]] = False
    assert np.array_equal(b.vel[others], before[others])
    drv.released[:] = False
    assert drv.stop_free_released() == 0


def test_an_impact_lock_after_deactivation_is_refined_by_one_reapproach():
    """Fig. 8 (8x2, mu = 0.2, 200 MPa) after the first deactivation: released modules
    drift through the windows at the speed they came free with and hit the frames; the
    fast program's points at 3.6 r and 3.8 r end with the pushed contacts inside their
    cones, 5-15 % above Eq. (1). One re-approach of the end state (the drifting modules
    stopped, the wall backed off and crept back over 3 final approaches) gives Eq. (1)
    within 1e-3 for less than half the cost of the first measurement; before it took two
    or three 4x and 16x slower re-measurements (7-25x the first cost)."""
    cfg = load_config(configs_dir() / "square_8x2_single.yaml").with_overrides(
        {"module.E": 200e6, "program.kind": "lifting", "program.dH_start_r": 3.4,
         "program.dH_end_r": 3.8, "program.n_points": 3,
         # re-approaches only: the first point, the 45 deg contact at 3.4 r after one
         # 3.4 r long increment, would take 1 M steps of slower re-measurements
         "program.max_refinements": 0})  # fmt: skip
    drifting = []

    def free_released_speeds(drv, point, kind, k):
        b = drv.sim.bodies
        c = drv.sim.contacts()
        touching = np.zeros(b.n, dtype=bool)
        touching[c["i"][c["fn"] > 0]] = touching[c["j"][c["fn"] > 0]] = True
        ids = drv.scene.active_ids[drv.released]
        drifting.append(np.linalg.norm(b.vel[ids[~touching[ids]]], axis=1))

    pts = run_program(cfg, on_point=free_released_speeds).lifting[1:]
    for p, v in zip(pts, drifting[1:]):
        eq1 = an.square_force(p.dH, R, TAU, 8, 2, 0.2, 1, 1)
        h0 = p.history[0]
        assert h0[1] > 1.05 * eq1 and h0[3] > 0.05  # the lock, and the deficit that flags it
        assert p.status == "refined" and p.level == 1 and p.settings["reapproach"] == 1
        # (without stopping the drifting modules: 1.1e-3 off at 3.8 r)
        assert abs(p.force / eq1 - 1.0) < 3e-4 and p.estimate <= 0.01
        assert p.steps - h0[2] < 0.5 * h0[2]
        assert v.size > 0 and not v.any()  # released modules in free flight, at rest


def test_a_unique_force_held_by_unmobilised_friction_is_locked_not_budget():
    """Pump Nz = 4 at mu = 0.3 (rigid frames) under the paper's rule, past its first dead
    centre as the relaxation program with a 4x longer final approach leaves it: the
    column kept a weak-bond self-stress from its last reconnection and is friction-locked
    (a quarter of the rigid model's force). At every setting friction stays far from
    mobilised, slower settings reproduce the force, and the contact set's wall force is
    unique, so the point is certified as the force of that state (locked), not left in
    budget."""
    import dataclasses

    import gymnasium as gym

    from catomenv.measure.adaptive import measure_point

    env = gym.make("catomenv/PumpActuator-v1", Nz=4, mu=0.3, task="push", w_energy=0.0,
                   fidelity="rigid-frames", creep_s0=120.0, creep_steps=12000)  # fmt: skip
    env.reset(seed=0)
    a = np.zeros(env.action_space.shape, np.float32)
    for _ in range(34):
        env.step(a)
    b = env.unwrapped.backend
    p = measure_point(b.driver, b.cycle / 32, Refinement(tolerance=0.01))
    d = p.diagnostics
    assert p.status == "locked", (p.status, p.history)
    assert d.unique and d.relaxed and d.friction_deficit > 0.5 and p.level >= 1
    forces = [h[1] for h in p.history]
    assert len(forces) >= 2 and abs(forces[-1] / forces[-2] - 1.0) <= 0.01
    assert p.estimate <= 0.01 and np.isfinite(p.force) and p.force == p.measured
    # the rigid model's force there is about four times larger: a locked state, not the
    # mechanism's (the history's question, docs/guides/fidelity.md)
    assert p.force < 0.5 * an.pump_force(b.driver.dH, R, TAU, 4, 0.3, 1)
    # an independent solver finds the same force for that state: the implicit equilibrium
    # at the same wall position
    drv = b.driver
    drv.approach = dataclasses.replace(drv.approach, solver="implicit")
    q = drv.increment(0.0)
    assert q.solver.status == "converged"
    assert abs(q.force / p.force - 1.0) < 1e-4
