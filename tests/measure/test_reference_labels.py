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
