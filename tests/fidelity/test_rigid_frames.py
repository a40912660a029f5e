"""rigid-frames fidelity: scene reduction invariants and agreement with the elastic DEM."""

import numpy as np
import pytest

from catomenv import analytic as an
from catomenv.bench.accuracy import force_vector, measure_forces, rel_l2
from catomenv.config import configs_dir, load_config
from catomenv.errors import ConfigError
from catomenv.fidelity import make_backend
from catomenv.fidelity.rigid_frames import (
    RigidFramesDriver,
    driver_from_config,
    rigid_frames_scene,
)
from catomenv.measure.quasistatic import driver_from_config as elastic_driver
from catomenv.physics import ACTIVE, FIXED, STRONG
from catomenv.scenes import build_pump, build_square

E200 = 200e6


def _square_cfg(**over):
    ov = {
        "module.E": E200,
        "module.mu": 0.2,
        "program.kind": "lifting",
        "program.dH_start_r": 0.3,
        "program.dH_end_r": 1.5,
        "program.n_points": 3,
    }
    ov.update(over)
    return load_config(configs_dir() / "square_4x1_single.yaml").with_overrides(ov)


def test_rigid_scene_only_actives_dynamic_and_no_frame_frame_contacts():
    sc = build_square(4, 1, E=E200, mu=0.2)
    rs = rigid_frames_scene(sc)
    b = rs.bodies
    # only the active modules are dynamic, and they are exactly the scene's active ids
    np.testing.assert_array_equal(b.dynamic, b.role == ACTIVE)
    np.testing.assert_array_equal(np.sort(rs.active_ids), np.flatnonzero(b.role == ACTIVE))
    # every module of the upper wall's frame is driven with the wall and measured
    up = b.frame == b.frame[rs.upper_ids[0]]
    np.testing.assert_array_equal(np.sort(rs.upper_ids), np.flatnonzero(up & (b.role == FIXED)))
    assert not np.any(rs.materials.bond == STRONG)
    # the original scene is untouched
    assert np.count_nonzero(sc.bodies.dynamic) > np.count_nonzero(b.dynamic)
    drv = RigidFramesDriver(rs)
    assert drv.sim.params.skip_kinematic_pairs
    drv.sim.step(50)
    rows = drv.sim.verlet_pairs()
    dyn = b.dynamic
    assert np.all(dyn[rows[:, 0]] | dyn[rows[:, 1]]), "a kinematic-kinematic row was kept"
    c = drv.sim.contacts()
    assert c["i"].size > 0
    assert np.all(dyn[c["i"]] | dyn[c["j"]])
    assert not np.any(c["kind"] == STRONG)


def test_culling_keeps_reachable_modules_and_remaps_ids():
    sc = build_pump(3, column_above=12, E=E200, mu=0.04)
    rs = rigid_frames_scene(sc, travel=2 * sc.r)
    culled = rs.meta["rigid_frames"]["n_culled"]
    assert culled > 0
    assert rs.bodies.n == sc.bodies.n - culled
    b = rs.bodies
    assert np.all(b.role[rs.active_ids] == ACTIVE)
    assert np.all(b.role[rs.attached_ids[rs.attached_ids >= 0]] == FIXED)
    assert np.all(b.role[rs.line_end[rs.line_end >= 0]] == FIXED)
    np.testing.assert_allclose(b.pos[rs.active_ids], sc.bodies.pos[sc.active_ids])
    assert rs.meta["device_id"] in set(rs.upper_ids.tolist())
    # every kept fixed module is within the reach of some active module
    d = np.linalg.norm(b.pos[:, None] - b.pos[rs.active_ids][None], axis=2).min(axis=1)
    reach = 2 * sc.r + 2 * sc.r + sc.r  # travel + one attachment + margin
    far = (b.role == FIXED) & (d - 2 * b.radius > reach)
    far[rs.line_end[rs.line_end >= 0]] = False
    far[rs.upper_ids] = False
    assert not far.any()
    with pytest.raises(ConfigError, match="travel"):
        rigid_frames_scene(sc, travel=-1.0)


def test_rigid_frames_matches_elastic_on_the_mi_primitive_at_200_MPa():
    # M-I: the builder's frames are kinematic already; rigid-frames only drops
    # kinematic-kinematic rows, so the curves agree to 1e-3 (stated tolerance).
    cfg = load_config(configs_dir() / "primitive_m1.yaml").with_overrides(
        {"module.E": E200, "program.n_points": 3, "program.dH_start_r": 0.2,
         "program.dH_end_r": 1.8}
    )  # fmt: skip
    e = measure_forces(cfg, "elastic")
    r = measure_forces(cfg, "rigid-frames")
    fe, fr = force_vector(e), force_vector(r)
    assert np.all(np.isfinite(fe)) and np.all(fe > 0)
    assert rel_l2(fr, fe) < 1e-3


def test_rigid_frames_matches_elastic_on_a_small_square_at_200_MPa():
    # 4x1 single window, mu = 0.2, lifting at dH = 0.3, 0.9, 1.5 r (away from the multiples
    # of 2r where frame elasticity matters, Sec. 4.2): stated tolerance 2 % (the target).
    cfg = _square_cfg()
    e = measure_forces(cfg, "elastic")
    r = measure_forces(cfg, "rigid-frames")
    assert np.all(e["lifting"] > 0)
    assert rel_l2(r["lifting"], e["lifting"]) < 2e-2
    # fewer DEM rows: the frames' own contacts are gone
    rows = lambda drv: len(drv.sim.verlet_pairs())
    assert rows(driver_from_config(cfg)) < rows(elastic_driver(cfg))


def test_rigid_frames_is_deterministic():
    cfg = _square_cfg(**{"program.n_points": 2, "program.dH_end_r": 0.9})
    a = measure_forces(cfg, "rigid-frames")
    b = measure_forces(cfg, "rigid-frames")
    np.testing.assert_array_equal(a["lifting"], b["lifting"])
    assert a["steps"] == b["steps"]


def test_rigid_frames_backend_through_make_backend():
    be = make_backend("primitive", "rigid-frames", E=E200, mu=0.2)
    assert be.fidelity == "rigid-frames"
    assert be.n_active == 1
    assert np.count_nonzero(be.driver.sim.bodies.dynamic) == 1
    f = be.quasi_static_step(0.2 * be.r)
    # the env primitive starts at h = 0: one increment to h = 0.2 r, Eq. (16) (measured 2e-6)
    assert f == pytest.approx(an.f_I(0.2 * be.r, be.r, be.tau, 0.2), rel=1e-4)
    with pytest.raises(ConfigError, match="cull"):
        make_backend("primitive", "rigid-frames", cull="yes")
