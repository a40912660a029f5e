"""The Ray engine on a local Ray (num_cpus=2, one session for the module): bit-identical to
the local engine, resume across engines, a killed actor retried, a foreign catomenv refused,
the figure sweeps. Skipped, with the reason, where Ray is not installed."""

import json
import os
import signal

import pytest

pytest.importorskip("ray", reason="Ray is not installed (pip install 'catomenv[ray]')")

from catomenv.config import configs_dir, load_config  # noqa: E402
from catomenv.errors import EngineError  # noqa: E402
from catomenv.sweep import LocalEngine, config_hash, expand, run_point, run_sweep  # noqa: E402
from catomenv.sweep.ray_engine import RayEngine  # noqa: E402

GRID = {"module.mu": [0.1, 0.2, 0.3], "module.E": [5e7, 1e8]}


@pytest.fixture(scope="module")
def base():
    return load_config(configs_dir() / "primitive_m1.yaml").with_overrides(
        {"program.n_points": 4, "program.dH_end_r": 0.6}
    )


@pytest.fixture(scope="module")
def local_sweep(base, tmp_path_factory):
    out = tmp_path_factory.mktemp("local")
    with LocalEngine(2) as eng:
        run_sweep(base, GRID, out, engine=eng, progress=False)
    return out


@pytest.fixture(scope="module")
def engine(ray_local):
    with RayEngine(max_restarts=2) as eng:
        yield eng


def test_a_worker_with_another_catomenv_is_refused(ray_local, monkeypatch):
    # first in the module: its actors are gone before the shared engine takes the CPUs
    import catomenv.sweep.ray_engine as re

    real = re.identity
    monkeypatch.setattr(re, "identity", lambda: {**real(), "source": "feedfacecafe"})
    with pytest.raises(EngineError, match="2 of 2 Ray workers run another catomenv.*feedfacecafe"):
        with RayEngine() as eng:
            eng.prepare([load_config(configs_dir() / "primitive_m1.yaml")])


def test_more_workers_than_cluster_cpus_is_refused(ray_local):
    from catomenv.errors import ConfigError

    with pytest.raises(ConfigError, match="workers = 3 is out of range"):
        RayEngine(workers=3)


def test_ray_and_local_sweeps_are_bit_identical(base, local_sweep, engine, tmp_path):
    assert engine.workers == 2  # one warm actor per CPU of the local Ray
    engine.prepare([base])
    ray = pytest.importorskip("ray")
    assert ray.get([a.numba_threads.remote() for a in engine._actors]) == [1, 1]
    s = run_sweep(base, GRID, tmp_path, engine=engine, progress=False)
    assert (s["ok"], s["failed"]) == (6, 0)
    assert (tmp_path / "sweep.csv").read_bytes() == (local_sweep / "sweep.csv").read_bytes()
    for r in expand(base, GRID):
        assert (tmp_path / "runs" / r.hash / "force.csv").read_bytes() == (
            local_sweep / "runs" / r.hash / "force.csv"
        ).read_bytes()
    recs = [json.loads(p.read_text()) for p in tmp_path.glob("runs/*/result.json")]
    workers = {r["worker"]["pid"] for r in recs}
    actors = {w["pid"] for w in engine.identities()}
    assert workers <= actors and os.getpid() not in workers
    man = json.loads((tmp_path / "manifest.json").read_text())
    assert man["engine"] == {"engine": "ray", "workers": 2, "address": "local"}


def test_resume_on_ray_runs_only_what_a_local_sweep_left(base, local_sweep, engine, tmp_path):
    part = {"module.mu": [0.1, 0.2], "module.E": [5e7, 1e8]}
    run_sweep(base, part, tmp_path, engine=LocalEngine(1), progress=False)
    s = run_sweep(base, GRID, tmp_path, engine=engine, resume=True, progress=False)
    assert (s["skipped"], s["ok"]) == (4, 6)
    recs = {p.parent.name: json.loads(p.read_text()) for p in tmp_path.glob("runs/*/result.json")}
    actors = {w["pid"] for w in engine.identities()}
    on_ray = {h for h, r in recs.items() if r["worker"]["pid"] in actors}
    assert on_ray == {r.hash for r in expand(base, {"module.mu": [0.3], "module.E": [5e7, 1e8]})}
    assert (tmp_path / "sweep.csv").read_bytes() == (local_sweep / "sweep.csv").read_bytes()


def test_a_killed_actor_is_restarted_and_its_run_retried(base, local_sweep, engine, tmp_path):
    marker_dir = str(tmp_path)

    def kill_once(cfg):  # pickled by value into the actors
        marker = os.path.join(marker_dir, "killed-" + config_hash(cfg))
        if cfg.module.mu == 0.2 and not os.path.exists(marker):
            open(marker, "w").close()
            os.kill(os.getpid(), signal.SIGKILL)
        return run_point(cfg)

    before = {w["pid"] for w in engine.identities()}
    s = run_sweep(base, GRID, tmp_path / "out", engine=engine, progress=False, fn=kill_once)
    assert (s["ok"], s["failed"]) == (6, 0)
    assert len([f for f in os.listdir(tmp_path) if f.startswith("killed-")]) == 2
    after = {w["pid"] for w in engine.identities()}
    assert len(after) == 2 and after != before  # restarted actors, same count
    assert (tmp_path / "out" / "sweep.csv").read_bytes() == (
        local_sweep / "sweep.csv"
    ).read_bytes()


def test_figure_sweeps_run_on_ray_with_the_same_numbers(base, engine):
    from catomenv.figures._dem import run_many
    from catomenv.sweep import use_engine
    from catomenv.sweep.worker import same_columns

    cfgs = [r.cfg for r in expand(base, {"module.mu": [0.1, 0.3]})]
    local = run_many(cfgs, workers=1)
    with use_engine(engine):
        remote = run_many(cfgs)
    assert "lifting_status" in local[0][0]  # a text column rides along with the numbers
    for (a, _), (b, _) in zip(local, remote):
        assert same_columns(a, b)
