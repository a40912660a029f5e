"""Per-catom policies (agents/percatom.py) and the transfer program (agents/transfer.py)."""

import json

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("stable_baselines3")

from agents import percatom, transfer  # noqa: E402
from catomenv.envs.neighbourhood import N_LOCAL_NB  # noqa: E402
from catomenv.errors import ConfigError  # noqa: E402

TASK = {"name": "t", "scene": "pump", "size_key": "Nz",
        "env_kwargs": {"mu": 0.04, "task": "push", "w_energy": 0.8}}  # fmt: skip
TRAIN = {"agent_steps": 512, "rows": 8, "n_steps": 32, "batch_size": 64, "n_epochs": 1,
         "learning_rate": 3e-4, "gamma": 0.98}  # fmt: skip


def test_neighbourhood_encoder_masks_absent_neighbours():
    torch.manual_seed(0)
    enc = percatom.NeighbourhoodEncoder()
    x = torch.rand(4, N_LOCAL_NB) * 2 - 1
    k = percatom.N_BLOCK
    x[:, 2 * k] = 0.0  # no neighbour below: its block must not matter
    y = enc(x)
    x2 = x.clone()
    x2[:, k : 2 * k] = torch.rand(4, k)
    assert torch.equal(enc(x2), y)
    x3 = x.clone()
    x3[:, 2 * k] = 1.0  # now present: it matters
    assert not torch.allclose(enc(x3), y)
    with pytest.raises(ValueError, match="observation='local'"):
        enc(torch.zeros(2, 19))


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    d = tmp_path_factory.mktemp("transfer")
    paths = {}
    for arch in ("neighbourhood", "mlp"):
        run = {"name": arch, "arch": arch, "sizes": [4, 6], "observation": "local"}
        p = str(d / f"{arch}.zip")
        meta = transfer.train_run(TASK, run, 0, TRAIN, p, progress=lambda s: None)
        assert meta["sizes"] == [4, 6] and meta["observation"] == "local"
        paths[arch] = p
    return paths


def test_one_model_runs_at_every_size(trained):
    for size in (4, 12, 60):
        ev = transfer.evaluate_model(trained["neighbourhood"], {"Nz": size}, 1)
        assert ev["n_active"] == size
        assert np.isfinite(ev["policy"]["return"]["mean"])
        assert ev["rule"]["return"]["n"] == 1


def test_evaluate_cli_writes_policy_and_rule(trained, tmp_path):
    out = tmp_path / "ev.json"
    transfer.main(["evaluate", "--model", trained["mlp"], "--set", "Nz=10", "--set",
                   "failed_modules=0.2", "--episodes", "2", "--json", str(out)])  # fmt: skip
    doc = json.loads(out.read_text())
    assert doc["env_kwargs"]["Nz"] == 10 and doc["env_kwargs"]["failed_modules"] == 0.2
    for who in ("policy", "rule"):
        assert set(doc[who]["return"]) == {"mean", "std", "n"}
        assert doc[who]["return"]["n"] == 2
        assert all(e["working"] == 8 for e in doc[who]["episodes"])


def test_wrong_observation_layout_refused(trained):
    with pytest.raises(ConfigError, match="observation='local'"):
        transfer.evaluate_model(trained["mlp"], {"observation": "global"}, 1)
    from gymnasium import spaces

    with pytest.raises(ConfigError, match="observation"):
        percatom.NeighbourhoodExtractor(spaces.Box(-1, 1, (19,), np.float32))


def test_sb3_save_load_same_actions(trained):
    from stable_baselines3 import PPO

    m = PPO.load(trained["neighbourhood"], device="cpu")
    m2 = PPO.load(trained["neighbourhood"], device="cpu")
    x = np.random.default_rng(0).uniform(-1, 1, (5, N_LOCAL_NB)).astype(np.float32)
    a1, _ = m.predict(x, deterministic=True)
    a2, _ = m2.predict(x, deterministic=True)
    assert np.array_equal(a1, a2) and a1.shape == (5, 2)


def test_evaluate_refuses_bad_set_and_missing_model(tmp_path):
    with pytest.raises(ConfigError, match="KEY=VALUE"):
        transfer.parse_sets(["Nz"])
    with pytest.raises(ConfigError, match="sidecar|no such file"):
        transfer.evaluate_model(str(tmp_path / "none.zip"), {}, 1)


def test_retention():
    assert transfer.retention(3.0, 1.0, 5.0) == 0.5
    assert transfer.retention(3.0, 1.0, None) is None


@pytest.mark.parametrize("sampling", ["random", "mixed"])
def test_size_sampling_trains_one_model_on_every_size(sampling, tmp_path):
    run = {"name": sampling, "arch": "neighbourhood", "sizes": [4, 6], "sampling": sampling,
           "observation": "local_progress"}  # fmt: skip
    seen = []
    p = str(tmp_path / "m.zip")
    meta = transfer.train_run(TASK, run, 0, TRAIN, p, progress=seen.append)
    assert meta["sampling"] == sampling and meta["observation"] == "local_progress"
    assert meta["agent_steps"] >= TRAIN["agent_steps"]
    assert sampling in seen[-1]
    ev = transfer.evaluate_model(p, {"Nz": 12}, 1)
    assert ev["n_active"] == 12 and np.isfinite(ev["policy"]["return"]["mean"])
    # a local_progress model in a "local" env: refused, naming the mode it needs
    with pytest.raises(ConfigError, match="observation='local_progress'"):
        transfer.evaluate_model(p, {"observation": "local"}, 1)


def test_concat_rows_equal_the_separate_vec_envs():
    from catomenv.integrations.sb3 import ConcatRowsVecEnv, make_native_multiagent_vec_env

    def parts():
        return [make_native_multiagent_vec_env("pump", c, Nz=nz, observation="local")
                for c, nz in ((2, 4), (1, 6))]  # fmt: skip

    sep, cat = parts(), ConcatRowsVecEnv(parts())
    assert cat.num_envs == 2 * 4 + 6
    for k, v in enumerate(sep):
        v.seed(7 + 1000 * k)
    cat.seed(7)
    want, got = np.concatenate([v.reset() for v in sep]), cat.reset()
    assert np.array_equal(got, want)
    rng = np.random.default_rng(0)
    for _ in range(3):
        a = rng.uniform(-1, 1, (cat.num_envs, 2)).astype(np.float32)
        outs = [v.step(x) for v, x in zip(sep, np.split(a, [8]))]
        o, r, d, infos = cat.step(a)
        assert np.array_equal(o, np.concatenate([x[0] for x in outs]))
        assert np.array_equal(r, np.concatenate([x[1] for x in outs]))
        assert len(infos) == cat.num_envs
    with pytest.raises(ConfigError, match="at least one"):
        ConcatRowsVecEnv([])


def test_config_refuses_unknown_sampling(tmp_path):
    from pathlib import Path

    import yaml

    path = Path(__file__).resolve().parents[2] / "configs" / "transfer.yaml"
    transfer.load_config(str(path))  # the shipped config loads
    cfg = yaml.safe_load(path.read_text())
    cfg["tasks"][0]["runs"][0]["sampling"] = "shuffled"
    p = tmp_path / "c.yaml"
    p.write_text(yaml.safe_dump(cfg))
    with pytest.raises(ConfigError, match="sampling"):
        transfer.load_config(str(p))


def test_neighbourhood_encoder_progress_layout():
    from catomenv.envs.neighbourhood import N_LOCAL_PROGRESS

    torch.manual_seed(0)
    enc = percatom.NeighbourhoodEncoder(observation="local_progress")
    x = torch.rand(3, N_LOCAL_PROGRESS) * 2 - 1
    x2 = x.clone()
    x2[:, -1] += 0.5  # the elongation is read
    assert not torch.allclose(enc(x), enc(x2))
    with pytest.raises(ValueError, match="local_progress"):
        enc(torch.zeros(2, N_LOCAL_NB))
    with pytest.raises(ConfigError, match="observation"):
        percatom.NeighbourhoodEncoder(observation="global")
    # the "local" kwargs stay those of the shipped models
    assert "observation" not in percatom.policy_kwargs("neighbourhood")["features_extractor_kwargs"]


def test_failed_fraction_drawn_per_rollout(tmp_path):
    run = {"name": "f", "arch": "mlp", "sizes": [6], "sampling": "random",
           "failed_modules": [0.0, 0.3]}  # fmt: skip
    seen = []
    meta = transfer.train_run(TASK, run, 0, TRAIN, str(tmp_path / "f.zip"),
                              progress=seen.append)  # fmt: skip
    assert meta["failed_modules_drawn"] == [0.0, 0.3]
    assert "failed_modules" not in meta["env_kwargs"]  # evaluation sets its own
    assert "failed fractions [0.0, 0.3]" in seen[-1]
    ev = transfer.evaluate_model(str(tmp_path / "f.zip"), {"failed_modules": 0.3}, 1)
    assert ev["policy"]["episodes"][0]["working"] == 4  # round(0.3 * 6) = 2 failed
    with pytest.raises(ConfigError, match="sampling: random"):
        transfer.train_run(TASK, {**run, "sampling": "curriculum"}, 0, TRAIN,
                           str(tmp_path / "g.zip"))  # fmt: skip


def test_dem_check_rows_failed_indices_and_reuse(trained, tmp_path):
    """The DEM check runs a per-catom model at a DEM fidelity with failed modules given as
    indices, groups seeds, reuses a row only for the same key and solver."""
    import shutil

    d = tmp_path / "models" / "t"
    d.mkdir(parents=True)
    for s in (0, 1):
        for ext in (".zip", ".json"):
            shutil.copy(trained["neighbourhood"][:-4] + ext, d / f"nb_s{s}{ext}")
    task = {**TASK, "runs": [{"name": "nb", "arch": "neighbourhood", "sizes": [4, 6]}]}
    item = {"task": "t", "run": "nb", "seeds": [0, 1], "fidelities": ["elastic"],
            "sets": [{"Nz": 4, "failed_modules": [1]}]}  # fmt: skip
    cfg = {"tasks": [task], "models_dir": str(tmp_path / "models"), "dem": {"rows": [item]}}
    transfer.check_dem_row("row", item, cfg)
    rows = transfer.dem_check(cfg, {}, progress=lambda s: None)
    assert [r["seed"] for r in rows] == [0, 1] and {r["solver"] for r in rows} == {"relax"}
    for r in rows:
        assert r["size"] == "Nz=4, failed_modules=[1]"
        assert r["policy"]["steps"] > 0 and np.isfinite(r["policy"]["return"])
    # same model, same failed module: the two seeds' episodes are bit-identical
    assert rows[0]["policy"]["return"] == rows[1]["policy"]["return"]
    # module 1 failed: its wall force per working module differs from the intact column's
    intact = transfer.dem_check({**cfg, "dem": {"rows": [{**item, "seeds": [0],
                                                          "sets": [{"Nz": 4}]}]}},
                                {}, progress=lambda s: None)  # fmt: skip
    assert intact[0]["rule"]["return"] != rows[0]["rule"]["return"]
    g = transfer.dem_summary(rows)
    assert len(g) == 1 and g[0]["policy"]["n"] == 2 and g[0]["policy"]["std"] == 0.0
    assert g[0]["above_rule"] == 2 * (rows[0]["policy"]["return"] > rows[0]["rule"]["return"])
    # reuse: a marked row of the same key and solver comes back as it was
    marked = [{**r, "wall_s": -1.0} for r in rows]
    again = transfer.dem_check(cfg, {"dem": marked}, progress=lambda s: None)
    assert [r["wall_s"] for r in again] == [-1.0, -1.0]
    # ... not for another solver
    stale = [{**r, "solver": "implicit"} for r in marked]
    fresh = transfer.dem_check(cfg, {"dem": stale}, progress=lambda s: None)
    assert all(r["wall_s"] >= 0 and r["solver"] == "relax" for r in fresh)
    for bad, match in (({**item, "fidelities": ["fast"]}, "fidelity"),
                       ({**item, "run": "x"}, "run 'x'"),
                       ({**item, "seed": 0}, "seed or seeds"),
                       ({**item, "sets": []}, "at least one")):  # fmt: skip
        with pytest.raises(ConfigError, match=match):
            transfer.check_dem_row("row", bad, cfg)


def test_mixed_sampling_of_one_size_is_the_plain_run(tmp_path):
    """ConcatRowsVecEnv in training: ``mixed`` over a single size trains the same model as
    the plain run of that size (same rows, seeds and PPO updates), bit for bit."""
    run = {"name": "m", "arch": "neighbourhood", "sizes": [4], "observation": "local"}
    paths = {}
    for samp in ("mixed", None):
        p = str(tmp_path / f"{samp}.zip")
        transfer.train_run(TASK, {**run, "sampling": samp}, 0, TRAIN, p,
                           progress=lambda s: None)  # fmt: skip
        paths[samp] = p
    a = transfer.evaluate_model(paths["mixed"], {"Nz": 4}, 1)
    b = transfer.evaluate_model(paths[None], {"Nz": 4}, 1)
    assert a["policy"]["return"]["mean"] == b["policy"]["return"]["mean"]
    ma, mb = transfer.load_model(paths["mixed"]), transfer.load_model(paths[None])
    for (ka, va), (kb, vb) in zip(ma.policy.state_dict().items(), mb.policy.state_dict().items()):
        assert ka == kb and torch.equal(va, vb), ka
