"""``catomenv bench configs`` without Yade: options, per-point accounting, the increments Yade
repeats, the Yade program's parameters, and the table / JSON schema."""

import argparse
import ast
import json
import math

import numpy as np
import pytest

from catomenv.bench import _yade
from catomenv.bench import configs as bc
from catomenv.cli import main
from catomenv.config import configs_dir, load_config
from catomenv.errors import ConfigError
from catomenv.measure.quasistatic import driver_from_config, run_program

SHIPPED = ["primitive_m1", "primitive_m2", "primitive_m3", "primitive_m4", "primitive_m5",
           "pump_nz4", "pump_nz10", "square_4x1_single", "square_8x2_single",
           "square_8x6_single", "square_12x2_double", "square_12x6_double"]  # fmt: skip


def _args(**kw):
    p = argparse.ArgumentParser()
    bc.add_arguments(p)
    a = p.parse_args([])
    for k, v in kw.items():
        setattr(a, k, v)
    return a


def _fixed(name, **over):
    cfg = load_config(configs_dir() / f"{name}.yaml")
    return cfg.with_overrides({"program.tolerance": 0.0, **over})


def test_scene_configs_are_the_shipped_scenes_and_no_rl_config():
    names = bc.scene_configs()
    assert set(SHIPPED) <= set(names)
    assert not [n for n in names if n.startswith(("train_", "eval_", "rl_"))]
    for n in names:  # every one is a scene config the CLI can measure
        assert load_config(configs_dir() / f"{n}.yaml").scene.kind


def test_config_option_validation_names_the_option():
    known = bc.scene_configs()
    assert bc.parse_configs("all", known) == known
    assert bc.parse_configs(" pump_nz4 ,primitive_m1", known) == ["pump_nz4", "primitive_m1"]
    with pytest.raises(ConfigError, match="--configs.*train_ppo_pump"):
        bc.parse_configs("train_ppo_pump", known)
    with pytest.raises(ConfigError, match="--configs"):
        bc.parse_configs(" , ", known)
    names, cold = bc.check_args(_args(configs="pump_nz4,primitive_m5", cold="first"), known)
    assert names == ["pump_nz4", "primitive_m5"] and cold == {"pump_nz4"}
    assert bc.check_args(_args(configs="pump_nz4", cold="none"), known)[1] == set()
    assert bc.check_args(_args(configs="pump_nz4,primitive_m5", cold="all"), known)[1] == {
        "pump_nz4", "primitive_m5"}  # fmt: skip
    with pytest.raises(ConfigError, match="--configs"):  # cold list outside --configs
        bc.check_args(_args(configs="pump_nz4", cold="primitive_m5"), known)
    for bad in (0, 51):
        with pytest.raises(ConfigError, match="--yade-points"):
            bc.check_args(_args(yade_points=bad), known)
    for bad in (0, 21):
        with pytest.raises(ConfigError, match="--repeat"):
            bc.check_args(_args(repeat=bad), known)
    for bad in (-1, 101):
        with pytest.raises(ConfigError, match="--reconcile"):
            bc.check_args(_args(reconcile=bad), known)
    for bad in (0.0, -1.0, math.nan):
        with pytest.raises(ConfigError, match="--yade-budget"):
            bc.check_args(_args(yade_budget=bad), known)


def test_cli_rejects_an_unknown_config_with_exit_2(capsys):
    assert main(["bench", "configs", "--configs", "nope", "--no-yade", "--no-cli"]) == 2
    assert "--configs" in capsys.readouterr().err


def test_per_point_accounting():
    b = bc.per_point_block(4, 2.0, 1.0, 20000)
    assert b["ms_per_point_wall"] == 500.0 and b["ms_per_point_cpu"] == 250.0
    assert b["steps_per_point"] == 5000.0 and set(bc.BLOCK_KEYS) <= set(b)
    with pytest.raises(ValueError, match="forces"):
        bc.per_point_block(0, 1.0, 1.0, 1)
    # a skipped yield point (0 steps, the square at dH ~ 0) is not a measured force
    assert bc.measured_forces([10, 10, 10], [0, 7, 7]) == 5
    assert bc.measured_forces([10, 10]) == 2
    r = bc.ratios(bc.per_point_block(2, 1.0, 1.0, 100),
                  {**bc.per_point_block(2, 30.0, 20.0, 150),
                   "ms_per_point_cpu_no_reconnect": 5000.0})  # fmt: skip
    assert r == {"cpu_per_point": 20.0, "wall_per_point": 30.0, "steps_per_point": 1.5,
                 "cpu_per_point_no_reconnect": 10.0}  # fmt: skip
    pts = [{"released": 0}, {"released": 0}, {"released": 1}, {"released": 1}]
    assert bc.before_deactivation(pts) == 2
    assert bc.before_deactivation(pts[:2]) == 2
    assert bc.before_deactivation(pts[2:]) == 0


def test_clock_stops_the_program_and_its_plan_reproduces_the_forces():
    """The first k forces of the fixed program; replaying the plan's increments on a fresh
    driver (what the Yade script does) gives the same forces and steps, bit for bit."""
    cfg = _fixed("primitive_m1", **{"program.n_points": 5, "program.creep_steps": 600})
    clock = bc.PointClock(limit=3)
    with pytest.raises(bc.StopAfter):
        run_program(cfg, on_point=clock)
    pts = clock.points
    assert [p["kind"] for p in pts] == ["lifting", "yield", "lifting"]
    plan = bc.plan_from_points(pts, cfg, clock.driver.creep)
    rough = bc.plan_from_points(pts)  # differences of dH: equal to rounding
    assert [k for k, _ in rough] == [k for k, _ in plan]
    assert [d for _, d in rough] == pytest.approx([d for _, d in plan], rel=1e-9)
    back = cfg.program.back_r * cfg.scene.r
    assert plan[0][1] > 0 and plan[2][1] > 0
    assert plan[1][1] == -back
    assert sum(dz for _, dz in plan) == pytest.approx(pts[-1]["dH_m"], rel=1e-12)
    steps = [p["steps_total"] for p in pts]
    assert steps == sorted(steps) and steps[0] - pts[0]["point_steps"] > 0  # settling
    assert all(b["wall_s"] >= a["wall_s"] for a, b in zip(pts, pts[1:]))
    drv = driver_from_config(cfg)
    a = drv.approach
    drv.relax(10 * a.unbalanced_tol, 10 * a.force_rtol)
    for (_kind, dz), p in zip(plan, pts):
        q = drv.increment(dz)
        assert q.force == p["force_N"] and q.steps == p["point_steps"]
        assert drv.steps == p["steps_total"]
    # the same plan, dt and approach are what the Yade program is given
    par = _yade.scene_program_params(drv.scene, plan, dt=drv.sim.dt, approach=a,
                                     creep=drv.creep, creep_steps=drv.creep_steps,
                                     damping=cfg.dem.damping, cpu_budget_s=10.0)  # fmt: skip
    assert par["plan"] == [list(x) for x in plan] and par["dt"] == drv.sim.dt
    assert par["creep_steps"] == drv.creep_steps == 600
    for k in _yade.PROGRAM_KEYS:
        assert par[k] == getattr(a, k)
    assert len(par["scene"]["pos"]) == drv.sim.bodies.n
    json.dumps(par)


def test_yade_program_parameters_are_validated():
    cfg = _fixed("primitive_m1")
    drv = driver_from_config(cfg)
    kw = dict(dt=drv.sim.dt, approach=drv.approach, creep=drv.creep,
              creep_steps=drv.creep_steps, damping=0.3)  # fmt: skip
    for plan, msg in (([], "plan must not be empty"), ([("lift", 1e-6)], "kind"),
                      ([("lifting", -1e-6)], "dz > 0"), ([("yield", 1e-6)], "dz < 0"),
                      ([("lifting",)], r"plan\[0\]"), ([("lifting", 1.0)], "dz")):  # fmt: skip
        with pytest.raises(ConfigError, match=msg):
            _yade.scene_program_params(drv.scene, plan, **kw)
    with pytest.raises(ConfigError, match="dt"):
        _yade.scene_program_params(drv.scene, [("lifting", 1e-6)], **{**kw, "dt": 0.0})
    with pytest.raises(ConfigError, match="cpu_budget_s"):
        _yade.scene_program_params(drv.scene, [("lifting", 1e-6)], cpu_budget_s=-1, **kw)


def test_yade_scripts_listing_and_syntax():
    names = _yade.scripts()
    assert "scene_program" in names and "scene_points" in names and "_shared" not in names
    with pytest.raises(ConfigError, match="unknown"):
        _yade._script_path("_shared")
    for f in _yade.SCRIPTS_DIR.glob("*.py"):
        ast.parse(f.read_text(), filename=str(f))
    src = (_yade.SCRIPTS_DIR / "scene_program.py").read_text()
    assert "import _shared" in src and "sys.argv[0]" in src


def _fake_yade(name, pts, drv, budget):
    n = min(2, len(pts))
    b = bc.per_point_block(n, 0.9, 0.8, 10000)
    b.update(reconnect_cpu_s=0.2, ms_per_point_cpu_no_reconnect=300.0, compared_points=n,
             with_settle={**bc.per_point_block(n, 1.0, 0.9, 11000),
                          "ms_per_point_cpu_no_reconnect": 350.0},
             max_rel_force_diff=1e-5)  # fmt: skip
    return b


def test_bench_row_schema_and_table(monkeypatch, tmp_path):
    """One real config through the bench (in-process and fixed runs, no CLI); Yade replaced
    by a stub: the row has every key, the accounting adds up, the tables print."""
    monkeypatch.setattr(bc, "run_yade_on", _fake_yade)
    row = bc.bench_config("primitive_m5", _args(no_cli=True, yade_points=2, repeat=2), False,
                          True)  # fmt: skip
    for k, t in bc.SCHEMA.items():
        assert isinstance(row[k], t), k
    ip = row["in_process"]
    cfg = load_config(configs_dir() / "primitive_m5.yaml")
    assert ip["forces"] == cfg.program.n_points == ip["cli_points"]  # lifting only
    assert ip["steps_per_point"] * ip["forces"] == pytest.approx(ip["steps"])
    assert ip["ms_per_point_cpu"] == pytest.approx(1e3 * ip["cpu_s"] / ip["forces"])
    assert sum(ip["statuses"].values()) == ip["forces"]
    assert row["program"]["self_checking"] and row["program"]["tolerance"] == 0.01
    fx = row["ours_fixed"]
    assert fx["forces"] == 2 and len(fx["points"]) == 2 and fx["first_n"]["forces"] == 2
    assert len(fx["repeat_cpu_s"]) == 2 and fx["cpu_s"] == min(fx["repeat_cpu_s"])
    assert row["ratios"]["steps_per_point"] == pytest.approx(
        5500.0 / fx["first_n"]["steps_per_point"])
    text = bc.format_tables({"configs": {"primitive_m5": row}})
    assert "primitive_m5" in text and "what each figure counts" in text
    assert "self-chk" in text and "x cpu" in text
    rec = {k: {"what": v, "rounds": [bc.per_point_block(50, 0.2, 0.1, 253000)] * 2}
           for k, v in bc.RECONCILE.items()}  # fmt: skip
    text = bc.format_tables({"configs": {"primitive_m5": row}, "reconcile_m1": rec})
    assert "M-I per point" in text and all(k in text for k in bc.RECONCILE)
    assert "5060" in text  # 253000 steps / 50 forces
    json.dumps(row, default=float)
    md = bc.markdown_table({"configs": {"primitive_m5": row}}).splitlines()
    assert len(md) == 3 and md[2].startswith("| primitive_m5 | 11 | 8 |")
    assert md[2].count("|") == md[0].count("|") == 11 and "k = 2:" in md[2]


def test_cli_run_reports_wall_cpu_and_the_clis_own_count():
    r = bc.run_cli("primitive_m5", cold=False)
    cfg = load_config(configs_dir() / "primitive_m5.yaml")
    assert r["summary_points"] == cfg.program.n_points and r["steps"] > 0
    assert r["wall_s"] > r["summary_wall_s"] > 0 and r["cpu_s"] > 0
    assert r["summary_ms_per_point"] == pytest.approx(
        1e3 * r["summary_wall_s"] / r["summary_points"])
    assert r["command"] == "catomenv measure configs/primitive_m5.yaml --out DIR"
    assert np.isfinite(r["cpu_s"])


def test_solvers_option_validation():
    known = bc.scene_configs()
    assert bc.parse_solvers("relax, implicit") == ["relax", "implicit"]
    for bad in ("", "relax,relax", "newton", "relax,fast"):
        with pytest.raises(ConfigError, match="--solvers"):
            bc.check_args(_args(solvers=bad), known)


def _cols(forces, statuses, yforces=None, ystatuses=None):
    n = len(forces)
    return {"dH_m": np.arange(n, dtype=float), "lifting_N": np.asarray(forces, float),
            "lifting_status": np.asarray(statuses, object),
            "dH_yield_m": np.arange(n, dtype=float),
            "yield_N": np.asarray(yforces if yforces is not None else [np.nan] * n, float),
            "yield_status": np.asarray(ystatuses or [""] * n, object)}  # fmt: skip


def test_solver_agreement_counts_certified_points_and_flags():
    ref = _cols([1.0, 2.0, 4.0, 1e-9, 3.0], ["converged", "refined", "jammed", "converged",
                                              "converged"],
                [0.5, np.nan, 1.0, 1.0, 1.0], ["converged", "", "converged", "wedged",
                                               "converged"])  # fmt: skip
    other = _cols([1.0, 2.1, 9.0, 2e-9, np.nan], ["converged", "converged", "jammed",
                                                  "converged", "indeterminate"],
                  [0.5, np.nan, 1.0, 1.0, 1.0], ["converged", "", "converged", "converged",
                                                 "converged"])  # fmt: skip
    a = bc.solver_agreement(ref, other, 0.01)
    # certified: lifting 0, 1, 3 and yield 0, 2, 4 (the yield at 1 was not measured);
    # lifting 4: certified by ref only
    assert a["certified"] == 6
    assert [(x["kind"], x["dH_m"], x["status"]) for x in a["other_flagged"]] == [
        ("lifting", 4.0, "indeterminate")]
    # lifting 1: 5 % off; lifting 3: 1e-9 N against a force scale of 1e-3 * 4 N: no difference
    assert [(x["kind"], x["dH_m"]) for x in a["above_tolerance"]] == [("lifting", 1.0)]
    assert a["above_tolerance"][0]["rel"] == pytest.approx(0.05)
    assert a["max_rel"] == pytest.approx(0.05) and a["median_rel"] == pytest.approx(0.0, abs=1e-9)
    # not certified by ref: lifting 2 (jammed, also flagged), yield 3 (wedged, not flagged)
    assert [(x["kind"], x["ref_status"], x["status"]) for x in a["ref_flagged"]] == [
        ("lifting", "jammed", "jammed"), ("yield", "wedged", "converged")]
    assert a["ref_flagged_also_flagged"] == 1
    same = bc.solver_agreement(ref, ref, 0.01)
    assert same["max_rel"] == 0.0 and same["other_flagged"] == []


def test_bench_row_with_two_solvers(monkeypatch):
    """primitive_m5 run with both solvers: the implicit block, its agreement over every
    certified point and the solver table."""
    monkeypatch.setattr(bc, "run_yade_on", _fake_yade)
    row = bc.bench_config("primitive_m5", _args(no_cli=True, yade_points=2, repeat=1,
                                                solvers="relax,implicit"), False, True)
    assert row["program"]["solver"] == "relax"
    o = row["solvers"]["implicit"]
    a = o["agreement"]
    assert a["certified"] == row["in_process"]["forces"]  # every M-V point certified
    assert a["max_rel"] < 0.01 and not a["above_tolerance"]
    assert o["speedup_in_process_cpu"] == pytest.approx(
        row["in_process"]["ms_per_point_cpu"] / o["in_process"]["ms_per_point_cpu"])
    assert o["ours_fixed"]["first_n"]["forces"] == 2 and o["ratios"]["cpu_per_point"] > 0
    md = bc.markdown_table({"configs": {"primitive_m5": row}})
    assert "| primitive_m5 | 11 | implicit |" in md and "Median in-process speed-up" in md
