"""``catomenv measure --select-fidelity`` / ``--fidelity`` and the config's ``fidelity`` key."""

import json

import numpy as np
import pytest

from catomenv import analytic as an
from catomenv.cli import main
from catomenv.config import config_from_dict, configs_dir, load_config
from catomenv.errors import ConfigError

R = 65e-6
TAU = 16e-12

TABLE = {
    "rows": [
        {"scene": "mi", "level": "elastic", "setting": "ref", "overrides": {},
         "wall_s": 1.0, "time_s": 1.0, "error": 0.0},
        {"scene": "mi", "level": "rigid-frames", "setting": "soft10",
         "overrides": {"module.E": 1e7}, "wall_s": 0.1, "time_s": 0.1, "error": 0.01},
        {"scene": "mi", "level": "analytic", "setting": "default", "overrides": {},
         "wall_s": 1e-4, "time_s": 1e-4, "error": 0.05},
    ]
}  # fmt: skip


def _cfg(tmp_path):
    p = tmp_path / "m1.yaml"
    p.write_text((configs_dir() / "primitive_m1.yaml").read_text()
                 .replace("n_points: 25", "n_points: 2"))  # fmt: skip
    t = tmp_path / "table.json"
    t.write_text(json.dumps(TABLE))
    return p, t


def test_measure_select_fidelity_picks_the_cheapest_setting(tmp_path):
    cfg, table = _cfg(tmp_path)
    out = tmp_path / "o"
    args = ["measure", str(cfg), "--out", str(out), "--no-progress", "--table", str(table)]
    assert main(args + ["--select-fidelity", "0.02"]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["fidelity"] == "rigid-frames" and s["setting"] == "rigid-frames/soft10"
    assert s["n_kinematic"] == s["n_bodies"] - 1  # only the active module is dynamic
    assert main(args + ["--select-fidelity", "0.1"]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["fidelity"] == "analytic" and s["steps"] == 0
    # no setting is that accurate except the reference itself (error 0)
    assert main(args + ["--select-fidelity", "0.0"]) == 0
    assert json.loads((out / "summary.json").read_text())["setting"] == "elastic/ref"
    table.write_text(json.dumps({"rows": TABLE["rows"][1:]}))
    assert main(args + ["--select-fidelity", "0.001"]) == 2  # ConfigError -> exit code 2


def test_config_fidelity_key_and_rigid_frames_measurement(tmp_path):
    cfg = load_config(configs_dir() / "primitive_m1.yaml")
    assert cfg.fidelity == "elastic"
    d = cfg.to_dict()
    d["fidelity"] = "rigid-frames"
    d["program"]["n_points"] = 2
    d["program"]["kind"] = "lifting"
    c2 = config_from_dict(d)
    assert c2.fidelity == "rigid-frames"
    from catomenv.measure import measure_curve

    cols, info = measure_curve(c2)
    assert info["fidelity"] == "rigid-frames"
    np.testing.assert_allclose(
        cols["lifting_N"], an.f_I(cols["h_m"], R, TAU, cfg.module.mu, 1), rtol=0.01
    )
    d["fidelity"] = "fast"
    with pytest.raises(ConfigError, match="fidelity"):
        config_from_dict(d)
    with pytest.raises(ConfigError, match="fidelity"):
        cfg.with_overrides({"fidelity": "bogus"})
