"""Efficiency (Eqs. (8)-(9)), the measure command, the elastic backend and sigma_zz."""

import csv

import numpy as np
import pytest

from catomenv import analytic as an
from catomenv.cli import main
from catomenv.config import configs_dir, load_config
from catomenv.errors import ConfigError
from catomenv.measure.efficiency import analytic_sampled_efficiency, cycle_efficiency

R = 65e-6
TAU = 16e-12


def test_cycle_efficiency_of_the_rigid_curve():
    cfg = load_config(configs_dir() / "square_8x2_single.yaml")
    d = np.linspace(0, 2 * R, 401)
    eta = analytic_sampled_efficiency(cfg, d)
    exact = an.efficiency_square(R, TAU, 8, 2, cfg.module.mu, 1)
    assert eta == pytest.approx(exact, rel=2e-3)
    assert eta < 1.0
    f = an.square_force(d, R, TAU, 8, 2, 0.0) / 48
    assert cycle_efficiency(d, f * 48, 48, TAU, an.DPHI_SQUARE, R) == pytest.approx(1.0, rel=2e-3)
    with pytest.raises(ConfigError):
        cycle_efficiency(d[:1], f[:1], 48, TAU, an.DPHI_SQUARE, R)


def test_measure_command_writes_csv_and_png(tmp_path):
    cfg = tmp_path / "m1.yaml"
    text = (configs_dir() / "primitive_m1.yaml").read_text()
    text = text.replace("n_points: 25", "n_points: 2")
    cfg.write_text(text)
    out = tmp_path / "out"
    assert (
        main(["measure", str(cfg), "--out", str(out), "--no-progress", "--set", "module.mu=0.1"])
        == 0
    )
    with open(out / "force.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 2
    for k in ("dH_m", "h_m", "lifting_N", "yield_N", "analytic_lifting_N", "analytic_yield_N"):
        assert k in rows[0]
    for r in rows:
        f = float(r["lifting_N"])
        assert f == pytest.approx(an.f_I(float(r["h_m"]), R, TAU, 0.1, 1), rel=0.01)
    assert (out / "force.png").stat().st_size > 1000
    assert main(["measure", str(cfg), "--out", str(out), "--set", "module.bogus=1"]) == 2


def test_elastic_backend_primitive():
    from catomenv.fidelity.elastic import ElasticBackend

    b = ElasticBackend("primitive", mu=0.0, n_reattach=1)
    assert b.n_active == 1 and b.elongation == 0.0
    f = b.quasi_static_step(0.3 * R)
    assert f == pytest.approx(an.f_I(b.elongation, R, TAU, 0.0, 1), rel=1e-3)
    st = b.module_state()
    alpha, _ = an.mi_angles(b.elongation, R)
    assert st["phase"][0] == pytest.approx(alpha, abs=1e-4)
    assert st["working"][0] and st["attachment"][0] == 0
    # rolling without slip on B: the module turns by 2 alpha (Sec. 4.2)
    assert b.torque_work() == pytest.approx(TAU * 2 * alpha, rel=2e-3)
    with pytest.raises(ConfigError, match="bogus"):
        ElasticBackend("primitive", bogus=1)
    with pytest.raises(ConfigError, match="torque"):
        b.set_controls(np.zeros(2), np.zeros(2, dtype=np.int8))


def test_sigma_zz_of_pump_actives_is_compressive():
    from catomenv.measure.stress import stress_maps

    cfg = load_config(configs_dir() / "pump_nz4.yaml").with_overrides(
        {"scene.Nz": 3, "module.mu": 0.0}
    )
    maps, scene = stress_maps(cfg, [0.0])
    s = maps[0][1][scene.active_ids]
    # the column is compressed between the walls and the device; forces ~ tau/r
    assert np.all(s < 0)
    assert np.all(np.abs(s) < 50 * TAU / R / (np.pi * R**2))
