"""The tolerance selector and the accuracy bench's error / Pareto helpers."""

import math

import numpy as np
import pytest

from catomenv.bench.accuracy import pareto, rel_l2
from catomenv.config import Config
from catomenv.errors import ConfigError
from catomenv.fidelity.select import config_for_tolerance, load_table, select_setting

TABLE = [
    {"scene": "square", "level": "elastic", "setting": "ref", "overrides": {"dem.dt_safety": 0.3},
     "wall_s": 9.0, "error": 0.0},
    {"scene": "square", "level": "elastic", "setting": "default", "overrides": {},
     "wall_s": 3.0, "error": 0.05},
    {"scene": "square", "level": "rigid-frames", "setting": "default", "overrides": {},
     "wall_s": 1.0, "error": 0.16},
    {"scene": "square", "level": "rigid-frames", "setting": "fast",
     "overrides": {"program.creep_steps": 1000}, "wall_s": 0.5, "error": 0.17},
    {"scene": "square", "level": "analytic", "setting": "default", "overrides": {},
     "wall_s": 1e-3, "error": 0.164},
    {"scene": "square", "level": "yade", "setting": "default", "overrides": {},
     "wall_s": 1e-4, "error": 0.0},
    {"scene": "pump", "level": "analytic", "setting": "default", "overrides": {},
     "wall_s": 1e-3, "error": 0.9},
]  # fmt: skip


@pytest.mark.parametrize(
    "tol,expected",
    [
        (0.2, ("analytic", "default")),
        (0.165, ("analytic", "default")),
        (0.16, ("rigid-frames", "default")),
        (0.1, ("elastic", "default")),
        (0.01, ("elastic", "ref")),
        (0.0, ("elastic", "ref")),
    ],
)
def test_selector_returns_cheapest_setting_meeting_tolerance(tol, expected):
    row = select_setting(TABLE, tol, "square")
    assert (row["level"], row["setting"]) == expected
    # no cheaper row of the scene meets the tolerance
    ok = [r for r in TABLE if r["scene"] == "square" and r["level"] != "yade"
          and r["error"] <= tol]  # fmt: skip
    assert row["wall_s"] == min(r["wall_s"] for r in ok)


def test_selector_raises_naming_tolerance_and_best_available():
    with pytest.raises(ConfigError, match=r"tolerance = 0\.5.*best available error is 0\.9"):
        select_setting(TABLE, 0.5, "pump")
    with pytest.raises(ConfigError, match="analytic/default"):
        select_setting(TABLE, 0.5, "pump")
    with pytest.raises(ConfigError, match="tolerance"):
        select_setting(TABLE, -0.1, "square")
    with pytest.raises(ConfigError, match="no speed-vs-error rows"):
        select_setting(TABLE, 0.1, "mi")


def test_selector_never_picks_yade_and_treats_nan_as_unusable():
    rows = TABLE + [{"scene": "square", "level": "rigid-frames", "setting": "broken",
                     "overrides": {}, "wall_s": 1e-6, "error": math.nan}]  # fmt: skip
    row = select_setting(rows, 1.0, "square")
    assert (row["level"], row["setting"]) == ("analytic", "default")


def test_config_for_tolerance_applies_the_chosen_overrides(tmp_path):
    cfg = Config()  # square 8x2 by default
    new, fid, row = config_for_tolerance(cfg, 0.175, TABLE)
    assert fid == "analytic"
    new, fid, row = config_for_tolerance(cfg, 0.0, TABLE)
    assert fid == "elastic" and new.dem.dt_safety == 0.3 and cfg.dem.dt_safety != 0.3
    p = tmp_path / "t.json"
    p.write_text('{"rows": []}')
    assert load_table(p) == []
    with pytest.raises(ConfigError, match="does not exist"):
        load_table(tmp_path / "missing.json")


def test_rel_l2_and_pareto_closed_forms():
    ref = np.array([3.0, 4.0, np.nan])
    assert rel_l2(ref, ref) == 0.0
    # ||(0.3, 0.4)|| / ||(3, 4)|| = 0.1, the NaN entry of the reference is skipped
    assert rel_l2(np.array([3.3, 4.4, 1.0]), ref) == pytest.approx(0.1, rel=1e-12)
    assert rel_l2(np.array([3.0, np.inf, 0.0]), ref) == math.inf
    with pytest.raises(ConfigError):
        rel_l2(np.ones(2), ref)
    pts = [(1.0, 0.5), (2.0, 0.1), (3.0, 0.2), (0.5, 0.9), (2.0, 0.1)]
    assert pareto(pts) == [True, True, False, True, True]


def test_bench_accuracy_replot_writes_table_and_png(tmp_path):
    import json

    from catomenv.cli import main

    rows = []
    for r in TABLE[:5]:
        rows.append({**r, "time_s": r["wall_s"], "cpu_s": r["wall_s"], "steps": 10,
                     "error_off2r": r["error"] / 2, "speedup_vs_elastic_default": 1.0,
                     "pareto": False, "lifting_N": [1.0], "yield_N": [1.0]})  # fmt: skip
    mask = pareto([(r["time_s"], r["error"]) for r in rows[1:]])
    for r, m in zip(rows[1:], mask):
        r["pareto"] = m
    meta = {"date": "x", "quick": True, "total_s": 1.0, "scenes": ["square"],
            "scene_info": {"square": {"config": "square_8x2_single", "desc": "d"}}}  # fmt: skip
    src = tmp_path / "in.json"
    src.write_text(json.dumps({"meta": meta, "rows": rows}))
    out = tmp_path / "out"
    assert main(["bench", "accuracy", "--replot", str(src), "--out", str(out)]) == 0
    md = (out / "speed-vs-error.md").read_text()
    # analytic (fastest) and elastic/default (most accurate non-reference) are on the front
    assert md.count("| **yes** |") == sum(mask) and "| analytic | default |" in md
    assert (out / "speed-vs-error.png").stat().st_size > 5000


def test_analytic_fidelity_refuses_friction_where_the_reference_is_frictionless():
    from catomenv.config import configs_dir, load_config
    from catomenv.fidelity.select import FRICTIONLESS_ONLY, run_at_fidelity

    for kind in FRICTIONLESS_ONLY:
        cfg = load_config(configs_dir() / f"primitive_{kind[-2:]}.yaml")
        assert cfg.scene.kind == kind
        f = np.array([p.force for p in run_at_fidelity(cfg, "analytic").lifting])
        assert np.all(np.isfinite(f)) and np.all(f > 0)  # mu = 0: the linkage force
        with pytest.raises(ConfigError, match="module.mu must be 0"):
            run_at_fidelity(cfg.with_overrides({"module.mu": 0.1}), "analytic")
