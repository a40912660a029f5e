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
        assert p.settings["creep_s0"] > 0.2 and p.settings["speed_m_per_s"] < 0.05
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
                {"speed_factor": 1.5}):  # fmt: skip
        with pytest.raises(ConfigError):
            dataclasses.replace(ref, **bad)
