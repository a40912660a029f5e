"""Quasi-static DEM programs (Sec. 4.1) against the rigid formulas of the Appendix."""

import numpy as np
import pytest

from catomenv import analytic as an
from catomenv.config import configs_dir, load_config
from catomenv.measure import measure_curve
from catomenv.measure.quasistatic import driver_from_config

R = 65e-6
TAU = 16e-12


def _m1(mu, n=4):
    return load_config(configs_dir() / "primitive_m1.yaml").with_overrides(
        {"module.mu": mu, "program.n_points": n, "program.dH_start_r": 0.1, "program.dH_end_r": 1.8}
    )


@pytest.mark.parametrize("mu", [0.0, 0.2])
def test_m1_primitive_within_one_percent_of_eq16(mu):
    cols, info = measure_curve(_m1(mu))
    h = cols["h_m"]
    lift = an.f_I(h, R, TAU, mu, 1)
    yld = an.f_I(cols["h_yield_m"], R, TAU, mu, -1)
    assert np.all(cols["lifting_converged"] == 1) and np.all(cols["yield_converged"] == 1)
    assert np.max(np.abs(cols["lifting_N"] / lift - 1)) <= 0.01
    assert np.max(np.abs(cols["yield_N"] / yld - 1)) <= 0.01
    if mu == 0.0:  # frictionless: lifting = yield = Eq. (16), only elastic corrections
        assert np.max(np.abs(cols["lifting_N"] / lift - 1)) < 1e-4
    else:  # lifting < frictionless < yield (Appendix A.1.2)
        f0 = an.f_I(h, R, TAU, 0.0, 1)
        assert np.all(cols["lifting_N"] < f0) and np.all(cols["yield_N"] > f0 * 1.05)


def test_measurement_is_deterministic():
    a, _ = measure_curve(_m1(0.2, n=2))
    b, _ = measure_curve(_m1(0.2, n=2))
    for k in ("lifting_N", "yield_N", "lifting_steps", "yield_steps"):
        assert np.array_equal(a[k], b[k])


def test_square_frictionless_matches_eq1_and_deactivates():
    cfg = load_config(configs_dir() / "square_4x1_single.yaml").with_overrides(
        {
            "module.mu": 0.0,
            "program.kind": "lifting",
            "program.n_points": 3,
            "program.dH_start_r": 0.5,
            "program.dH_end_r": 2.5,
        }
    )
    cols, _ = measure_curve(cfg)
    F = an.square_force(cols["dH_m"], R, TAU, 4, 1, 0.0)
    assert np.max(np.abs(cols["lifting_N"] / F - 1)) < 2e-3


def test_deactivated_modules_are_released_and_force_vanishes():
    # Nz = 2: one row of 4 modules climbing down the central line; all deactivate by
    # dH = 2 sqrt(3) r (Eq. (5)); without release they would jam (mN forces)
    cfg = load_config(configs_dir() / "square_4x1_single.yaml").with_overrides(
        {"scene.Nz": 2, "module.mu": 0.0, "program.kind": "lifting"}
    )
    d = driver_from_config(cfg)
    d.relax(1e-2, 1e-2)
    f0 = d.increment(0.5 * R).force
    assert f0 == pytest.approx(an.square_force(0.5 * R, R, TAU, 2, 1, 0.0), rel=2e-3)
    p = d.increment(4.0 * R - d.dH)
    assert d.released.all()
    assert abs(p.force) < 1e-3 * TAU / R


def test_pump_frictionless_matches_eq6():
    cfg = load_config(configs_dir() / "pump_nz4.yaml").with_overrides(
        {
            "scene.Nz": 3,
            "module.mu": 0.0,
            "program.n_points": 2,
            "program.dH_start_r": 0.3,
            "program.dH_end_r": 1.4,
        }
    )
    cols, _ = measure_curve(cfg)
    F = an.pump_force(cols["dH_m"], R, TAU, 3, 0.0)
    assert np.max(np.abs(cols["lifting_N"] / F - 1)) < 0.01


def test_creep_factor_scales_with_compliance_and_friction():
    from catomenv.measure.quasistatic import creep_factor
    from catomenv.scenes import build_m1, build_pump, build_square

    assert creep_factor(build_square(8, 2, r=R, mu=0.2)) == 1.0
    assert creep_factor(build_square(16, 1, r=R, mu=0.1)) == pytest.approx(1.8**2 * 2)
    assert creep_factor(build_square(8, 2, r=R, mu=0.5)) == pytest.approx(2.5)
    assert creep_factor(build_pump(20, r=R)) == pytest.approx(2.0)
    assert creep_factor(build_m1(0.0, r=R)) == 1.0
