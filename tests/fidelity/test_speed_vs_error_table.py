"""The shipped speed-vs-error table (what ``fidelity.select`` and ``measure --tolerance``
read) still describes the current code: every scene, level and setting it names exists
with the same overrides, and cheap rows re-measure within their recorded error."""

import math

import numpy as np
import pytest

from catomenv.bench import accuracy as acc
from catomenv.config import configs_dir, load_config
from catomenv.fidelity.select import BENCH_SCENE, LEVELS, load_table

ROWS = load_table()  # the default table, wherever fidelity.select finds it
SETTINGS = {(lev, name): fn for lev, name, fn in acc.SETTINGS}


def _base(scene):
    name, full, _quick = acc.SCENES[scene]
    return load_config(configs_dir() / f"{name}.yaml").with_overrides(full)


def _row(scene, level, setting):
    (r,) = [r for r in ROWS if (r["scene"], r["level"], r["setting"]) == (scene, level, setting)]
    return r


def test_every_row_names_a_scene_level_and_setting_of_the_current_code():
    assert {r["scene"] for r in ROWS} == set(acc.SCENES) == set(BENCH_SCENE.values())
    for r in ROWS:
        if r["level"] == "yade":  # the reference simulator, never chosen by the selector
            continue
        assert r["level"] in LEVELS, r["level"]
        key = (r["level"], r["setting"])
        assert key in SETTINGS, f"{r['scene']}: setting {key} no longer exists"
        base = _base(r["scene"])
        ov = SETTINGS[key](base)
        assert ov is not None and ov == pytest.approx(r["overrides"]), (r["scene"], key)
        cfg = base.with_overrides(ov) if ov else base  # the overrides still validate
        n = cfg.program.n_points
        assert len(r["lifting_N"]) == n and len(r["dH_m"]) == n
        np.testing.assert_allclose(r["dH_m"][-1], cfg.program.dH_end_r * cfg.scene.r, rtol=1e-12)
        assert math.isfinite(r["error"]) and r["error"] >= 0.0 and r["time_s"] > 0.0
    for sc in acc.SCENES:  # each scene has its reference and the three levels
        assert _row(sc, "elastic", "ref")["error"] == 0.0
        assert {r["level"] for r in ROWS if r["scene"] == sc} >= set(LEVELS)


def _remeasure(scene, level, setting):
    base = _base(scene)
    ov = SETTINGS[(level, setting)](base)
    res = acc.measure_forces(base.with_overrides(ov) if ov else base, level)
    ref = _row(scene, "elastic", "ref")
    return acc.force_vector(res), acc.force_vector(
        {"lifting": ref["lifting_N"], "yield": ref["yield_N"]}
    )


@pytest.mark.parametrize(
    "scene,level,setting",
    [("mi", "analytic", "default"), ("mi", "elastic", "default"),
     ("mi", "rigid-frames", "soft100-creep1000")],
)  # fmt: skip
def test_cheap_rows_remeasure_within_their_recorded_error(scene, level, setting):
    row = _row(scene, level, setting)
    f, ref = _remeasure(scene, level, setting)
    recorded = acc.force_vector({"lifting": row["lifting_N"], "yield": row["yield_N"]})
    # the re-measured curve agrees with the stored one within the row's own error, and its
    # error against the stored reference is the recorded one (same code: bit for bit;
    # allowed: rounding-level changes of the kernels)
    assert acc.rel_l2(f, recorded) <= max(row["error"], 1e-9)
    assert acc.rel_l2(f, ref) == pytest.approx(row["error"], rel=0.1, abs=1e-9)


def test_uncertified_points_are_counted_and_measured_forces_kept():
    cols = {"lifting_status": np.array(["converged", "indeterminate", "refined", "budget"],
                                       dtype=object),
            "yield_status": np.array(["", "wedged", "converged", "converged"], dtype=object)}
    assert acc.uncertified(cols) == 3
    assert acc.uncertified({}) == 0
    for r in ROWS:  # the shipped table compares numbers wherever the reference has one
        assert r.get("uncertified", 0) >= 0
        if r["level"] in ("elastic", "rigid-frames"):
            ref = _row(r["scene"], "elastic", "ref")
            have = np.isfinite(np.asarray(ref["lifting_N"], float))
            assert np.isfinite(np.asarray(r["lifting_N"], float)[have]).all(), (
                r["scene"], r["level"], r["setting"])
