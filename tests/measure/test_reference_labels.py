"""Every scene kind names its rigid reference; Fig. 2 covers the five primitives."""

from catomenv.config import SCENE_KINDS, configs_dir, load_config
from catomenv.figures.fig2 import PRIMITIVES
from catomenv.measure import REFERENCE_LABEL


def test_every_scene_kind_has_a_reference_label():
    assert set(REFERENCE_LABEL) == set(SCENE_KINDS)


def test_fig2_runs_one_config_per_primitive_at_mu_0():
    assert [p[0] for p in PRIMITIVES] == ["M-I", "M-II", "M-III", "M-IV", "M-V"]
    kinds = []
    for _, name, _ in PRIMITIVES:
        cfg = load_config(configs_dir() / f"{name}.yaml")
        assert cfg.module.mu == 0.0  # the references are frictionless
        kinds.append(cfg.scene.kind)
    assert kinds == ["primitive_m1", "primitive_m2", "pump", "primitive_m4", "primitive_m5"]


def test_every_primitive_reports_its_local_h():
    import numpy as np

    from catomenv import analytic as an
    from catomenv.measure.quasistatic import analytic_columns
    from catomenv.scenes import mi_local_h

    for _, name, _ in PRIMITIVES:
        cfg = load_config(configs_dir() / f"{name}.yaml")
        sc, r = cfg.scene, cfg.scene.r
        dH = np.linspace(cfg.program.dH_start_r, cfg.program.dH_end_r, 4) * r
        h = analytic_columns(cfg, dH)["h_m"]
        h0 = sc.h_start_r * r + dH
        want = {"primitive_m1": mi_local_h(h0, r), "pump": an.pump_h(h0, r)}.get(sc.kind, h0)
        assert np.allclose(h, want, rtol=0, atol=1e-12 * r), name
        # and the rigid reference is defined on the whole configured stroke
        assert np.all(np.isfinite(analytic_columns(cfg, dH)["analytic_frictionless_N"]))
