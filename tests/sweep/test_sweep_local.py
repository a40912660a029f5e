"""catomenv.sweep on this machine: grids, config hashes, the driver's files, --resume after a
killed driver, failed and lost runs, the engine the figure sweeps use (no Ray needed)."""

import csv
import functools
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from catomenv.cli import main as cli_main
from catomenv.config import configs_dir, load_config
from catomenv.errors import ConfigError, EngineError
from catomenv.measure import measure_curve
from catomenv.sweep import (
    LocalEngine,
    config_hash,
    current_engine,
    expand,
    make_engine,
    parse_grid,
    run_point,
    run_sweep,
    use_engine,
)
from catomenv.sweep.worker import cpu_budget, identity, source_hash

SMALL = {"program.n_points": 4, "program.dH_end_r": 0.6}


@pytest.fixture(scope="module")
def base():
    return load_config(configs_dir() / "primitive_m1.yaml").with_overrides(SMALL)


def _rows(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


# --- grids and hashes -----------------------------------------------------------------


def test_parse_grid_reads_yaml_scalars_and_refuses_bad_items():
    g = parse_grid(["module.mu=0.1, 0.2", "scene.window=single,double", "module.E=1e8"])
    assert g == {"module.mu": [0.1, 0.2], "scene.window": ["single", "double"],
                 "module.E": [1e8]}  # fmt: skip
    for bad, match in (
        (["module.mu"], "SECTION.KEY=V1,V2"),
        (["module.mu=0.1", "module.mu=0.2"], "given twice"),
        (["module.mu="], "comma-separated"),
        (["module.mu=0.1,,0.2"], "comma-separated"),
    ):
        with pytest.raises(ConfigError, match=match):
            parse_grid(bad)


def test_expand_is_the_cartesian_product_last_key_fastest(base):
    runs = expand(base, {"module.mu": [0.1, 0.3], "module.E": [5e7, 1e8, 2e8]})
    assert [r.index for r in runs] == list(range(6))
    assert [(r.values["module.mu"], r.values["module.E"]) for r in runs] == [
        (0.1, 5e7), (0.1, 1e8), (0.1, 2e8), (0.3, 5e7), (0.3, 1e8), (0.3, 2e8)
    ]  # fmt: skip
    assert runs[4].cfg.module.mu == 0.3 and runs[4].cfg.module.E == 1e8
    assert len({r.hash for r in runs}) == 6
    assert expand(base, {}) == [expand(base, {})[0]] and expand(base, {})[0].cfg == base


def test_expand_validates_every_point_naming_it(base):
    with pytest.raises(ConfigError, match=r"grid point \{'module.mu': 3.0\}: module.mu = 3.0"):
        expand(base, {"module.mu": [0.1, 3.0]})
    with pytest.raises(ConfigError, match="unknown key"):
        expand(base, {"module.nu": [0.1]})
    with pytest.raises(ConfigError, match="same config"):
        expand(base, {"module.mu": [0.1, 0.10]})


def test_config_hash_names_the_config_not_the_object(base):
    a = base.with_overrides({"module.mu": 0.25})
    b = load_config(configs_dir() / "primitive_m1.yaml")
    b = b.with_overrides({**SMALL, "module.mu": 0.25})
    assert a is not b and config_hash(a) == config_hash(b)
    assert config_hash(a) != config_hash(base.with_overrides({"module.mu": 0.2500001}))
    assert len(config_hash(a)) == 16
    # grid values are the validated ones (window 2 -> "double")
    sq = load_config(configs_dir() / "square_4x1_single.yaml")
    assert expand(sq, {"scene.window": [2]})[0].values == {"scene.window": "double"}


# --- the driver -----------------------------------------------------------------------

GRID = {"module.mu": [0.1, 0.3], "module.E": [5e7, 1e8]}


@pytest.fixture(scope="module")
def serial_sweep(base, tmp_path_factory):
    out = tmp_path_factory.mktemp("serial")
    s = run_sweep(base, GRID, out, engine=LocalEngine(1), progress=False)
    return out, s


def test_sweep_files_and_columns_are_the_measurement(base, serial_sweep):
    out, s = serial_sweep
    assert (s["runs"], s["ok"], s["failed"], s["skipped"]) == (4, 4, 0, 0)
    rows = _rows(out / "sweep.csv")
    header = list(rows[0])
    cols, _ = measure_curve(expand(base, GRID)[2].cfg)
    assert header[:7] == ["run", "config_hash", "module.mu", "module.E", "run_status",
                          "error", "point"]  # fmt: skip
    assert header[7:] == list(cols)  # every column the measurement returns, in its order
    assert len(rows) == 4 * len(cols["dH_m"])
    mine = [r for r in rows if r["run"] == "2"]
    assert {r["module.mu"] for r in mine} == {"0.3"}
    assert {r["module.E"] for r in mine} == {"50000000"}
    assert [int(r["point"]) for r in mine] == list(range(len(cols["dH_m"])))
    np.testing.assert_allclose([float(r["lifting_N"]) for r in mine], cols["lifting_N"],
                               rtol=1e-9)  # fmt: skip
    man = json.loads((out / "manifest.json").read_text())
    assert man["versions"]["source"] == source_hash() and man["versions"]["numba"]
    assert man["grid"] == {"module.mu": [0.1, 0.3], "module.E": [5e7, 1e8]}
    assert man["base_hash"] == config_hash(base)
    runs = expand(base, GRID)
    assert [(e["config_hash"], e["status"]) for e in man["runs"]] == [(r.hash, "ok") for r in runs]
    for r in runs:  # each run's own files; the config travels with the result
        rec = json.loads((out / "runs" / r.hash / "result.json").read_text())
        assert rec["status"] == "ok" and rec["config_hash"] == r.hash
        assert rec["config"] == r.cfg.to_dict()
        assert (out / "runs" / r.hash / "force.csv").read_text().startswith("dH_m,")


def test_pool_and_serial_give_the_same_sweep_csv(base, serial_sweep, tmp_path):
    out, _ = serial_sweep
    with LocalEngine(2) as eng:
        run_sweep(base, GRID, tmp_path, engine=eng, progress=False)
    assert (tmp_path / "sweep.csv").read_bytes() == (out / "sweep.csv").read_bytes()
    pids = {json.loads(p.read_text())["worker"]["pid"] for p in tmp_path.glob("runs/*/result.json")}
    assert os.getpid() not in pids  # it really ran in children


def test_existing_sweep_refused_without_resume_and_resume_skips_done(base, serial_sweep, tmp_path):
    out, _ = serial_sweep
    with pytest.raises(ConfigError, match="--resume"):
        run_sweep(base, GRID, out, engine=LocalEngine(1), progress=False)
    calls = []

    def counting(cfg):
        calls.append(config_hash(cfg))
        return run_point(cfg)

    s = run_sweep(base, {**GRID, "module.E": [5e7, 1e8, 2e8]}, tmp_path / "grown",
                  engine=LocalEngine(1), progress=False)  # fmt: skip
    assert s["runs"] == 6
    # a grown grid over a finished sweep: only the new points run
    import shutil

    shutil.copytree(out, tmp_path / "resumed")
    s = run_sweep(base, {**GRID, "module.E": [5e7, 1e8, 2e8]}, tmp_path / "resumed",
                  engine=LocalEngine(1), resume=True, progress=False, fn=counting)  # fmt: skip
    new = expand(base, {"module.mu": [0.1, 0.3], "module.E": [2e8]})
    assert (s["skipped"], s["ok"]) == (4, 6) and sorted(calls) == sorted(r.hash for r in new)
    assert (tmp_path / "resumed" / "sweep.csv").read_bytes() == (
        tmp_path / "grown" / "sweep.csv"
    ).read_bytes()


def test_resume_refuses_results_of_another_catomenv(base, serial_sweep, tmp_path):
    import shutil

    out, _ = serial_sweep
    shutil.copytree(out, tmp_path / "old")
    man = json.loads((tmp_path / "old" / "manifest.json").read_text())
    man["versions"]["source"] = "0123456789ab"
    (tmp_path / "old" / "manifest.json").write_text(json.dumps(man))
    with pytest.raises(ConfigError, match="0123456789ab.*mix results"):
        run_sweep(base, GRID, tmp_path / "old", engine=LocalEngine(1), resume=True,
                  progress=False)  # fmt: skip


def _fails_for_high_mu(cfg):
    if cfg.module.mu > 0.2:
        raise RuntimeError(f"refusing mu = {cfg.module.mu}")
    return measure_curve(cfg, progress=False)


def test_a_failed_run_is_recorded_and_the_others_go_on(base, serial_sweep, tmp_path):
    out, _ = serial_sweep
    fn = functools.partial(run_point, task=_fails_for_high_mu)
    with LocalEngine(2) as eng:
        s = run_sweep(base, GRID, tmp_path, engine=eng, progress=False, fn=fn)
    assert (s["ok"], s["failed"]) == (2, 2)
    rows = _rows(tmp_path / "sweep.csv")
    bad = [r for r in rows if r["run_status"] == "failed"]
    assert [r["run"] for r in bad] == ["2", "3"]  # one row per failed run
    assert all(r["error"] == "RuntimeError: refusing mu = 0.3" and r["dH_m"] == "" for r in bad)
    good = [r for r in rows if r["run_status"] == "ok"]
    assert good == [r for r in _rows(out / "sweep.csv") if r["run"] in ("0", "1")]
    failed = [json.loads(p.read_text()) for p in (tmp_path / "runs").glob("*/result.json")]
    assert sum("Traceback" in r.get("traceback", "") for r in failed) == 2
    # --resume redoes the failed runs (with a task that now works) and only them
    s = run_sweep(base, GRID, tmp_path, engine=LocalEngine(1), resume=True, progress=False)
    assert (s["skipped"], s["ok"], s["failed"]) == (2, 4, 0)
    assert (tmp_path / "sweep.csv").read_bytes() == (out / "sweep.csv").read_bytes()


def _kill_self_once(marker_dir, cfg):
    """SIGKILL this worker process the first time it sees cfg (a lost worker)."""
    marker = os.path.join(marker_dir, config_hash(cfg))
    if not os.path.exists(marker):
        open(marker, "w").close()
        os.kill(os.getpid(), signal.SIGKILL)
    return run_point(cfg)


def _always_die(cfg):
    if cfg.module.mu > 0.2:
        os.kill(os.getpid(), signal.SIGKILL)
    return run_point(cfg)


def test_local_pool_retries_a_killed_worker_and_gives_up_on_a_crasher(base, serial_sweep,
                                                                       tmp_path):  # fmt: skip
    out, _ = serial_sweep
    cfgs = [r.cfg for r in expand(base, GRID)]
    with LocalEngine(2, max_retries=1) as eng:
        res = eng.map(cfgs, functools.partial(_kill_self_once, str(tmp_path)))
        assert [r["status"] for r in res] == ["ok"] * 4  # every run was killed once
        assert len(os.listdir(tmp_path)) == 4
        res = eng.map(cfgs, _always_die)
    assert [r["status"] for r in res] == ["ok", "ok", "failed", "failed"]
    assert "WorkerLost" in res[2]["error"] and "2 times" in res[2]["error"]
    ref = [r for r in _rows(out / "sweep.csv") if r["run"] == "0"]
    assert [f"{v:.10g}" for v in res[0]["columns"]["lifting_N"]] == [r["lifting_N"] for r in ref]


def test_resume_after_a_killed_driver_redoes_only_the_missing_runs(base, tmp_path):
    grid = ["--grid", "module.mu=0.05,0.1,0.15,0.2,0.25,0.3"]
    common = ["sweep", str(configs_dir() / "primitive_m1.yaml"), *grid,
              "--set", "program.n_points=12", "--no-progress", "--workers", "1"]  # fmt: skip
    out = tmp_path / "killed"
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen([sys.executable, "-m", "catomenv.cli", *common, "--out", str(out)],
                            env=env, start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
    deadline = time.monotonic() + 120
    while len(list(out.glob("runs/*/result.json"))) < 2:
        assert proc.poll() is None, "the sweep finished before it could be killed"
        assert time.monotonic() < deadline
        time.sleep(0.005)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    done = {p.parent.name: p.stat().st_ino for p in out.glob("runs/*/result.json")}
    assert 2 <= len(done) < 6 and not (out / "sweep.csv").exists()
    assert cli_main([*common, "--out", str(out), "--resume"]) == 0
    after = {p.parent.name: p.stat().st_ino for p in out.glob("runs/*/result.json")}
    assert len(after) == 6 and all(after[h] == ino for h, ino in done.items())  # not redone
    man = json.loads((out / "manifest.json").read_text())
    assert [e["status"] for e in man["runs"]] == ["ok"] * 6
    assert cli_main([*common, "--out", str(tmp_path / "clean")]) == 0
    assert (out / "sweep.csv").read_bytes() == (tmp_path / "clean" / "sweep.csv").read_bytes()


def test_cli_usage_errors_name_the_parameter(tmp_path, capsys):
    cfg = str(configs_dir() / "primitive_m1.yaml")
    assert cli_main(["sweep", cfg, "--grid", "module.mu=0.1,5", "--out", str(tmp_path)]) == 2
    assert "module.mu = 5.0" in capsys.readouterr().err
    assert cli_main(["sweep", cfg, "--address", "1.2.3.4:6379", "--out", str(tmp_path)]) == 2
    assert "--address needs --engine ray" in capsys.readouterr().err
    assert not (tmp_path / "manifest.json").exists()  # refused before anything ran


# --- engines --------------------------------------------------------------------------


def test_cpu_budget_honours_affinity_and_omp(monkeypatch):
    monkeypatch.delenv("OMP_NUM_THREADS", raising=False)
    n = len(os.sched_getaffinity(0))
    assert cpu_budget() == n
    monkeypatch.setenv("OMP_NUM_THREADS", "1")  # as Ray sets it in a 1-CPU task
    assert cpu_budget() == 1 and LocalEngine().workers == 1
    monkeypatch.setenv("CATOMENV_WORKERS", "3")
    assert LocalEngine().workers == 3
    monkeypatch.setenv("CATOMENV_WORKERS", "many")
    with pytest.raises(ConfigError, match="CATOMENV_WORKERS"):
        LocalEngine()


def test_ray_engine_without_ray_is_a_clear_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)
    monkeypatch.delitem(sys.modules, "catomenv.sweep.ray_engine", raising=False)
    with pytest.raises(EngineError, match=r"pip install 'catomenv\[ray\]'"):
        make_engine("ray")
    with pytest.raises(ConfigError, match="engine"):
        make_engine("dask")


def test_figure_sweeps_use_the_current_engine(base):
    from catomenv.figures._dem import run_many

    cfgs = [r.cfg for r in expand(base, {"module.mu": [0.1, 0.3]})]
    seen = []

    class Spy(LocalEngine):
        def imap(self, items, fn=run_point):
            seen.append(len(items))
            yield from super().imap(items, fn)

    assert current_engine() is None
    with Spy(1) as eng, use_engine(eng):
        assert current_engine() is eng
        res = run_many(cfgs)
    assert current_engine() is None and seen == [2]
    for cfg, (cols, info) in zip(cfgs, res):
        direct, _ = measure_curve(cfg)
        assert cols.keys() == direct.keys()
        for k in cols:
            np.testing.assert_array_equal(cols[k], direct[k])
        assert info["points"] == 2 * SMALL["program.n_points"]


def test_identity_names_the_code():
    me = identity()
    assert me["catomenv"] == __import__("catomenv").__version__
    assert me["source"] == source_hash() and len(me["source"]) == 12
    assert me["pid"] == os.getpid()


def test_reproduce_starts_its_engine_only_for_dem_sweeps(tmp_path, monkeypatch, capsys):
    # fig18 is analytic: --engine ray must not even import Ray
    monkeypatch.setitem(sys.modules, "ray", None)
    monkeypatch.delitem(sys.modules, "catomenv.sweep.ray_engine", raising=False)
    assert cli_main(["reproduce", "fig18", "--engine", "ray", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "fig18.csv").exists()
    # a DEM figure does start it, and says what is missing
    assert cli_main(["reproduce", "fig2", "--engine", "ray", "--out", str(tmp_path)]) == 2
    assert "catomenv[ray]" in capsys.readouterr().err
    assert cli_main(["reproduce", "fig2", "--address", "x:1", "--out", str(tmp_path)]) == 2
    assert "--address needs --engine ray" in capsys.readouterr().err
