"""Smooth final approach and skip_kinematic_pairs of the quasi-static driver (Sec. 4.1)."""

import dataclasses

import numpy as np
import pytest

from catomenv import analytic as an
from catomenv.config import configs_dir, load_config
from catomenv.errors import ConfigError
from catomenv.measure.quasistatic import Approach, QuasiStaticDriver, run_program
from catomenv.scenes import build_scene, mi_local_h

R = 65e-6
TAU = 16e-12


def _cfg(n=2):
    return load_config(configs_dir() / "primitive_m1.yaml").with_overrides(
        {"program.n_points": n, "program.dH_start_r": 0.3, "program.dH_end_r": 1.2}
    )


def test_bad_creep_profile_names_the_parameter():
    with pytest.raises(ConfigError, match="creep_profile"):
        Approach(creep_profile="cubic")
    with pytest.raises(ConfigError, match="creep_chunk"):
        Approach(creep_chunk=0)


def test_smooth_creep_moves_the_wall_by_exactly_dz_and_stops():
    cfg = _cfg()
    scene = build_scene(cfg)
    drv = QuasiStaticDriver(scene, approach=Approach(creep_profile="smooth", creep_chunk=7))
    z0 = drv.sim.bodies.pos[scene.upper_ids, 2].copy()
    dz = 3e-3 * R
    n = drv.creep_move(dz, 101)  # 101 = 14 chunks of 7 + one of 3
    assert n == 101 and drv.steps == 101
    moved = drv.sim.bodies.pos[scene.upper_ids, 2] - z0
    assert np.allclose(moved, dz, rtol=1e-9, atol=0.0)
    assert np.all(drv.sim.bodies.vel[scene.upper_ids] == 0.0)
    assert drv.dH == pytest.approx(dz, rel=1e-12)


def test_skip_kinematic_pairs_leaves_the_m1_forces_bit_identical():
    cfg = _cfg()
    out = []
    for skip in (False, True):
        scene = build_scene(cfg)
        scene.meta["skip_kinematic_pairs"] = skip
        curve = run_program(cfg, scene=scene)
        out.append([p.force for p in curve.lifting + curve.yielding])
    assert out[0] == out[1]


def test_smooth_creep_reaches_eq16_closer_than_the_linear_one():
    cfg = _cfg(n=2)
    base = Approach.from_program(cfg.program)
    dev = {}
    for prof in ("linear", "smooth"):
        ap = dataclasses.replace(base, creep_profile=prof, creep_steps=1000)
        curve = run_program(cfg, scene=build_scene(cfg), approach=ap)
        dH = np.array([p.dH for p in curve.yielding])
        h = mi_local_h(cfg.scene.h_start_r * R + dH, R)
        f = np.array([p.force for p in curve.yielding])
        dev[prof] = float(np.max(np.abs(f / an.f_I(h, R, TAU, cfg.module.mu, -1) - 1)))
    assert dev["smooth"] < 1e-3
    assert dev["smooth"] < 0.2 * dev["linear"]
