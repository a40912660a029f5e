"""Config validation: typed sections, unknown keys refused by name, ranges checked."""

from pathlib import Path

import pytest

from catomenv import analytic as an
from catomenv.config import config_from_dict, configs_dir, load_config
from catomenv.errors import ConfigError
from catomenv.scenes import build_scene

# scene configs (the agents' train_*/eval_* configs in the same folder have another schema)
CONFIGS = sorted(
    p for p in configs_dir().glob("*.yaml") if p.stem.startswith(("primitive_", "square_", "pump_"))
)


def test_configs_exist():
    names = {p.stem for p in CONFIGS}
    assert {"primitive_m1", "square_8x2_single", "square_12x2_double", "pump_nz10"} <= names


@pytest.mark.parametrize("path", CONFIGS, ids=lambda p: p.stem)
def test_every_config_validates_and_builds(path: Path):
    cfg = load_config(path)
    assert cfg.name == path.stem
    scene = build_scene(cfg)
    assert scene.n_active == scene.n_active_analytic
    if cfg.scene.kind == "square":
        assert scene.n_active == an.n_active_square(
            cfg.scene.Nz, cfg.scene.Nx, cfg.scene.window_int
        )


def test_contract_leaf_keys():
    cfg = config_from_dict(
        {
            "scene": {"kind": "square", "r": 1e-4, "Nz": 4, "Nx": 1, "window": "double"},
            "module": {"E": 5e7, "mu": 0.3},
            "actuation": {"tau": 1e-11},
        }
    )
    assert (cfg.scene.r, cfg.scene.Nz, cfg.scene.Nx, cfg.scene.window) == (1e-4, 4, 1, "double")
    assert (cfg.module.E, cfg.module.mu, cfg.actuation.tau) == (5e7, 0.3, 1e-11)
    assert config_from_dict({"scene": {"window": 1}}).scene.window == "single"


@pytest.mark.parametrize(
    "data,match",
    [
        ({"scene": {"Nz": 8, "Nxx": 2}}, "Nxx"),
        ({"modul": {"E": 1e8}}, "modul"),
        ({"module": {"E": 1e8, "friction": 0.1}}, "friction"),
        ({"program": {"steps": 3}}, "steps"),
    ],
)
def test_unknown_keys_refused_by_name(data, match):
    with pytest.raises(ConfigError, match=match):
        config_from_dict(data)


@pytest.mark.parametrize(
    "data,match",
    [
        ({"module": {"mu": -0.1}}, "module.mu"),
        ({"module": {"E": 0.0}}, "module.E"),
        ({"actuation": {"tau": -1e-12}}, "actuation.tau"),
        ({"scene": {"r": -1.0}}, "scene.r"),
        ({"scene": {"Nz": 1}}, "scene.Nz"),
        ({"scene": {"Nx": 0}}, "scene.Nx"),
        ({"scene": {"Nz": 2.5}}, "scene.Nz"),
        ({"scene": {"window": "triple"}}, "scene.window"),
        ({"scene": {"kind": "hexagon"}}, "scene.kind"),
        ({"dem": {"damping": 1.5}}, "dem.damping"),
        ({"program": {"dH_start_r": 2.0, "dH_end_r": 1.0}}, "program.dH_end_r"),
        ({"program": {"kind": "yield"}}, "program.kind"),
        ({"module": {"mu": "abc"}}, "module.mu"),
    ],
)
def test_ranges(data, match):
    with pytest.raises(ConfigError, match=match):
        config_from_dict(data)


def test_overrides_are_validated():
    cfg = load_config(configs_dir() / "square_8x2_single.yaml")
    c2 = cfg.with_overrides({"module.mu": 0.0, "module.E": 50e6})
    assert (c2.module.mu, c2.module.E, c2.scene.Nz) == (0.0, 50e6, cfg.scene.Nz)
    with pytest.raises(ConfigError, match="bogus"):
        cfg.with_overrides({"module.bogus": 1})
    with pytest.raises(ConfigError, match="module.mu"):
        cfg.with_overrides({"module.mu": -1})


def test_missing_file_and_bad_yaml(tmp_path):
    with pytest.raises(ConfigError, match="does not exist"):
        load_config(tmp_path / "nope.yaml")
    p = tmp_path / "bad.yaml"
    p.write_text("scene: [1, 2\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_config(p)
