"""The RL benchmark harness (agents/benchmark.py, agents/policies.py, agents/evaluate.py
--model): policies through the encoding-independent codec, look-ahead copies, the report
schema. Small analytic scenes, a few seconds each."""

import json
import os

import gymnasium as gym
import numpy as np
import pytest
import yaml

import catomenv  # noqa: F401
from agents import benchmark as B
from agents import policies as P
from catomenv import analytic
from catomenv.envs import spec
from catomenv.errors import ConfigError

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

PUMP = B.resolve_env_id("catomenv/PumpActuator")  # the latest version


def _episode(env, pol):
    return B.run_episode(env, pol, 0, keep_actions=True)


def test_fixed_policy_reproduces_the_paper_rule_and_eq6():
    """Fixed through the codec = the env's own paper-rule action; on the push task without
    energy cost its return is the sum of Eq. (6) forces per module over the increments."""
    env = gym.make(PUMP, Nz=4, mu=0.04, w_energy=0.0)
    u = env.unwrapped
    ep = _episode(env, P.Fixed())
    paper = spec.paper_rule_action(4) if hasattr(spec, "paper_rule_action") else np.ones(8)
    for a in ep["actions"]:
        np.testing.assert_array_equal(a, paper)
    b = u.backend
    H = u.opts.dH * np.arange(1, ep["steps"] + 1)
    F = np.array([analytic.pump_force(h, b.r, b.tau, 4, 0.04) for h in H])
    expect = float(np.sum(F / (4 * b.tau / b.r)))
    assert ep["steps"] == 64 and ep["return"] == pytest.approx(expect, rel=1e-9)
    assert ep["stroke_fraction"] == pytest.approx(1.0)


def test_codec_zero_torque_draws_no_energy_and_release_releases():
    env = gym.make(PUMP, Nz=3, w_energy=0.5)
    obs, _ = env.reset(seed=0)
    c = P.Codec(env)
    _, _, _, _, info = env.step(c.encode(1.0, P.INDEX))
    assert info["torque_work"] > 0
    _, _, _, _, info = env.step(c.encode(0.0, P.INDEX))
    assert info["torque_work"] == 0.0
    obs, *_ = env.step(c.encode(1.0, P.RELEASE))
    rel = env.unwrapped.observation_structure["released"]
    assert np.all(obs[rel] == 1.0)


@pytest.mark.parametrize(
    "kw", [dict(w_energy=0.8), dict(task="lift", w_energy=0.3, payload=0.35 * 2 * 16e-12 / 65e-6)]
)
def test_lookahead_snapshot_restore_is_bit_identical_to_a_deep_copy(kw, monkeypatch):
    """In-place snapshot/restore (analytic) and a deep copy per candidate (the DEM path)
    choose the same actions and give the same return, bit for bit (first 12 steps)."""
    env = gym.make(PUMP, Nz=2, max_steps=12, **kw)
    a = _episode(env, P.Greedy())
    monkeypatch.setattr(P.Lookahead, "begin", lambda self: setattr(self, "inplace", False))
    b = _episode(env, P.Greedy())
    assert a["return"] == b["return"] and a["steps"] == b["steps"]
    for x, y in zip(a["actions"], b["actions"]):
        np.testing.assert_array_equal(x, y)


def test_greedy_beats_fixed_with_an_energy_cost_and_ties_it_on_the_control_task():
    env = gym.make(PUMP, Nz=4, mu=0.04, w_energy=0.8)
    f, g = _episode(env, P.Fixed())["return"], _episode(env, P.Greedy())["return"]
    assert g > f
    env = gym.make(PUMP, Nz=4, mu=0.04, w_energy=0.0)
    assert _episode(env, P.Greedy())["return"] == pytest.approx(_episode(env, P.Fixed())["return"])


def test_min_torque_lifts_the_whole_stroke_with_less_torque():
    kw = dict(Nz=4, task="lift", w_energy=0.3, payload=0.35 * 4 * 16e-12 / 65e-6)
    env = gym.make(PUMP, **kw)
    f, m = _episode(env, P.Fixed()), _episode(env, P.MinTorque())
    assert m["stroke_fraction"] == pytest.approx(1.0) and f["stroke_fraction"] == pytest.approx(1.0)
    assert m["return"] > f["return"]
    tq = np.array([a[0::2] for a in m["actions"]])
    fixed_u = P.Codec(env).fixed()[0]
    assert np.all(tq <= fixed_u) and np.any(tq < fixed_u)


def test_release_pulse_releases_once_per_completed_cycle():
    env = gym.make(PUMP, Nz=3, n_cycles=3)
    ep = _episode(env, P.ReleasePulse())
    c = P.Codec(env)
    rel = [k for k, a in enumerate(ep["actions"]) if np.array_equal(a, c.encode(1.0, P.RELEASE))]
    spc = env.unwrapped.opts.steps_per_cycle
    assert rel == [spc, 2 * spc]


def _tiny_config(tmp_path):
    cfg = {
        "title": "tiny",
        "seeds": 2,
        "models_dir": str(tmp_path / "models"),
        "results_dir": str(tmp_path / "res"),
        "out_md": str(tmp_path / "bench.md"),
        "out_json": str(tmp_path / "bench.json"),
        "train_defaults": {
            "ppo": {
                "total_timesteps": 128,
                "n_envs": 1,
                "eval_every": 64,
                "checkpoint_every": 64,
                "algo_kwargs": {"n_steps": 64, "batch_size": 64, "n_epochs": 1},
            }
        },
        "tasks": [
            {
                "name": "tiny-pump",
                "env_id": "catomenv/PumpActuator",
                "env_kwargs": {"Nz": 2, "w_energy": 0.8},
                "why": "test",
                "policies": ["fixed", "random", "greedy", "ppo"],
            }
        ],
    }
    path = tmp_path / "bench.yaml"
    path.write_text(yaml.safe_dump(cfg))
    return str(path)


def test_benchmark_writes_the_report_schema_and_evaluate_reloads_the_model(tmp_path, capsys):
    path = _tiny_config(tmp_path)
    assert B.main([path, "--train", "--no-progress"]) == 0
    doc = json.loads((tmp_path / "bench.json").read_text())
    assert doc["schema_version"] == B.SCHEMA_VERSION and len(doc["tasks"]) == 1
    t = doc["tasks"][0]
    assert t["name"] == "tiny-pump" and t["fidelity"] == "analytic" and t["n_active"] == 2
    pol = t["policies"]
    assert set(pol) == {"fixed", "random", "greedy", "ppo"}
    for name, rec in pol.items():
        assert {"kind", "mean", "std", "n", "episodes", "ratio_to_fixed"} <= set(rec), name
        assert rec["n"] == len(rec["episodes"])
    assert pol["fixed"]["n"] == 1 and pol["random"]["n"] == 2 and pol["ppo"]["n"] == 2
    assert pol["fixed"]["ratio_to_fixed"] == 1.0
    assert pol["ppo"]["train_env_steps"] == [128, 128]
    assert len(pol["ppo"]["curves"][0]) >= 2  # the untrained point and at least one more
    md = (tmp_path / "bench.md").read_text()
    assert "| tiny-pump | analytic |" in md and "tiny-pump_curve.png" in md
    assert (tmp_path / "res" / "tiny-pump_curve.png").exists()
    model = pol["ppo"]["episodes"][0]["model"]
    from agents.evaluate import evaluate_model

    r = evaluate_model(model, path)
    assert r["task"] == "tiny-pump" and r["model"] == r["recorded"]
    assert r["fixed"] == pytest.approx(pol["fixed"]["mean"])
    # re-running without --train loads the saved models: same numbers
    assert B.main([path, "--no-progress", "--policies", "ppo"]) == 0
    doc2 = json.loads((tmp_path / "bench.json").read_text())
    assert doc2["tasks"][0]["policies"]["ppo"]["mean"] == pol["ppo"]["mean"]


def test_benchmark_config_errors_name_the_problem(tmp_path):
    path = _tiny_config(tmp_path)
    cfg = yaml.safe_load(open(path))
    cfg["tasks"][0]["policies"].append("telepathy")
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(cfg))
    with pytest.raises(ConfigError, match="telepathy"):
        B.load_config(str(bad))
    assert B.main([path, "--tasks", "nope", "--no-progress"]) == 2


SHIPPED = os.path.join(ROOT, "configs", "rl_benchmark.yaml")
MODELS = os.path.join(ROOT, "agents", "models", "rl-benchmark")


def test_shipped_config_validates():
    cfg = B.load_config(SHIPPED)
    names = [t["name"] for t in cfg["tasks"]]
    assert len(names) >= 7 and "pump6-push-control" in names
    for t in cfg["tasks"]:
        assert t["why"].strip() and t["room"].strip(), t["name"]
        fid = t["env_kwargs"].get("fidelity", "analytic")
        assert t["recheck"] == (fid != "analytic"), t["name"]  # every DEM row is re-checked
    # the two control tasks where the fixed rule is optimal (pump and square)
    control = [t["env_id"] for t in cfg["tasks"] if t["room"].strip().startswith("no")]
    assert any("Pump" in e for e in control) and any("Square" in e for e in control)


@pytest.mark.parametrize(
    "task", ["pump10-energy", "pump10-lift-energy", "square8x2-lift-energy",
             "pump10-mu0.4-lift-above-capacity", "pump6-push-control",
             "square8x2-push-control", "pump6-energy-multiagent",
             "square4x1-energy-multiagent"],
)
def test_shipped_models_reproduce_the_recorded_returns(task):
    """Anyone can re-evaluate the table: a shipped model (seed 0; the parameter-shared one
    for the multi-agent tasks) gives the return the benchmark recorded for it, on the
    current env."""
    model = os.path.join(MODELS, task, "ppo_s0.zip")
    assert os.path.exists(model), f"{model} is not shipped"
    from agents.evaluate import evaluate_model

    cwd = os.getcwd()
    os.chdir(ROOT)  # the recorded model paths are relative to the repo
    try:
        r = evaluate_model(os.path.relpath(model, ROOT), SHIPPED)
    finally:
        os.chdir(cwd)
    assert r["recorded"] is not None and r["model"] == pytest.approx(r["recorded"], rel=1e-9)


def test_recheck_resting_on_unconverged_points_is_not_called_a_gain():
    _survives, unverified = B._survives, B.unverified
    ok = {"return": 30.0, "statuses": {"converged": 60, "refined": 4}}
    bad = {"return": 40.0, "statuses": {"budget": 51, "converged": 13}}
    assert not unverified(ok) and unverified(bad) and not unverified({"return": 1.0})
    res = {"policies": {"fixed": {"mean": 20.0}, "ppo": {"mean": 35.0}, "pulse": {"mean": 36.0}},
           "recheck": {"conv": {"fixed": ok, "ppo": bad,
                                "pulse": {"return": 38.0, "statuses": {"converged": 64}}}}}
    cell = _survives(res)
    assert "ppo 40 ?" in cell and "pulse 38 +" in cell
    res["recheck"]["conv"]["fixed"] = {"return": 45.0, "statuses": {"converged": 64}}
    cell = _survives(res)
    assert "ppo 40 -" in cell and "pulse 38 -" in cell


def test_elastic_positive_work_schedule_switches_torque_off_late_in_the_roll():
    """configs/schedules/elastic_positive_work.yaml (square4x1-elastic-energy's hand-coded
    row): +tau and the index rule below phase 0.6, no torque (index rule) from 0.6 on,
    whatever the module's status."""
    pol = P.make_scripted("elastic_positive_work")
    env = gym.make(B.resolve_env_id("catomenv/SquareActuator"), Nz=4, Nx=1, w_energy=0.8)
    obs, _ = env.reset(seed=0)
    n = env.unwrapped.n_active
    obs = np.zeros_like(obs)
    m = obs[: n * spec.N_MODULE_FEATURES].reshape(n, spec.N_MODULE_FEATURES)
    phases = np.linspace(-0.5, 0.9, n)
    m[:, spec.PHASE] = phases
    m[::2, spec.ENGAGED] = 1.0
    m[1::2, spec.STUCK] = 1.0
    a = pol.act(obs)
    late = phases >= 0.6
    assert late.any() and (~late).any()
    np.testing.assert_allclose(spec.torque_fraction(a[0::2]), np.where(late, 0.0, 1.0))
    np.testing.assert_array_equal(a[1::2], spec.RECONNECT_TO_U[P.INDEX])
    _, _, _, _, info = env.step(a)
    assert np.isfinite(info["torque_work"])


def test_every_seed_of_a_dem_task_is_rechecked_and_evaluate_converged_agrees(tmp_path):
    """A DEM task trained with the implicit solver: the re-check re-runs every seed's
    trajectory (mean ± std over seeds, one record per seed) with the converged relaxation
    program, and also in the relaxation env; evaluate --converged gives that seed's value."""
    path = _tiny_config(tmp_path)
    cfg = yaml.safe_load(open(path))
    cfg["train_defaults"]["ppo"].update(total_timesteps=8, eval_every=0, checkpoint_every=8,
                                        algo_kwargs={"n_steps": 8, "batch_size": 8,
                                                     "n_epochs": 1})  # fmt: skip
    cfg["tasks"] = [{
        "name": "tiny-dem", "env_id": "catomenv/PumpActuator",
        "env_kwargs": {"Nz": 2, "mu": 0.04, "max_steps": 3, "fidelity": "rigid-frames",
                       "solver": "implicit"},
        "why": "test", "policies": ["fixed", "ppo"], "recheck": True,
        "recheck_fidelities": ["analytic"],
    }]  # fmt: skip
    with open(path, "w") as fh:
        yaml.safe_dump(cfg, fh)
    assert B.main([path, "--train", "--no-progress"]) == 0
    t = json.loads((tmp_path / "bench.json").read_text())["tasks"][0]
    rc = t["recheck"]
    assert set(rc) == {"rigid-frames converged", "rigid-frames relax", "rigid-frames slow",
                       "analytic"}  # fmt: skip
    conv = rc["rigid-frames converged"]["ppo"]
    assert conv["n"] == 2 and len(conv["per_seed"]) == 2
    assert conv["return"] == pytest.approx(np.mean(conv["returns"]))
    assert sum(conv["statuses"].values()) == sum(r["steps"] for r in conv["per_seed"])
    # the relaxation env's row is that env's own run of the same actions
    env = gym.make(PUMP, Nz=2, mu=0.04, max_steps=3, fidelity="rigid-frames")
    assert rc["rigid-frames relax"]["fixed"]["return"] == _episode(env, P.Fixed())["return"]
    from agents.evaluate import evaluate_model

    model = t["policies"]["ppo"]["episodes"][1]["model"]
    r = evaluate_model(model, path, converged=True)
    assert r["converged"]["model"]["return"] == conv["returns"][1]
    assert r["converged"]["fixed"]["return"] == rc["rigid-frames converged"]["fixed"]["return"]
    md = (tmp_path / "bench.md").read_text()
    assert "(2 seeds)" in md and "/2 above fixed" in md


def test_finer_path_rows_models_from_and_init_from(tmp_path):
    """recheck_substeps adds the implicit solver's finer-path rows (n sub-increments, and
    optionally its halvings); a models_from task evaluates another task's models zero-shot
    (same files, its own env); init_from starts each seed's training from the source
    task's model of that seed, and counts only the steps trained here."""
    path = _tiny_config(tmp_path)
    cfg = yaml.safe_load(open(path))
    cfg["tasks"] = [
        {"name": "src", "env_id": "catomenv/PumpActuator",
         "env_kwargs": {"Nz": 2, "w_energy": 0.8, "max_steps": 4}, "why": "test",
         "policies": ["fixed", "ppo"]},
        {"name": "zero-shot", "env_id": "catomenv/PumpActuator",
         "env_kwargs": {"Nz": 2, "w_energy": 0.8, "max_steps": 4, "mu": 0.1},
         "why": "test", "policies": ["fixed", "ppo"], "models_from": "src"},
        {"name": "tuned", "env_id": "catomenv/PumpActuator",
         "env_kwargs": {"Nz": 2, "w_energy": 0.8, "max_steps": 4, "mu": 0.1},
         "why": "test", "policies": ["fixed", "ppo"],
         "train": {"ppo": {"total_timesteps": 64, "init_from": "src"}}},
    ]  # fmt: skip
    with open(path, "w") as fh:
        yaml.safe_dump(cfg, fh)
    assert B.main([path, "--train", "--no-progress"]) == 0
    doc = {t["name"]: t for t in json.loads((tmp_path / "bench.json").read_text())["tasks"]}
    src, zs, tuned = (doc[n]["policies"]["ppo"] for n in ("src", "zero-shot", "tuned"))
    assert [e["model"] for e in zs["episodes"]] == [e["model"] for e in src["episodes"]]
    assert tuned["train_env_steps"] == [64, 64]
    assert not os.path.exists(tmp_path / "models" / "zero-shot")  # nothing trained there
    # the tuned run's first curve point is the source model in the tuned task's env
    task = next(t for t in B.load_config(path)["tasks"] if t["name"] == "tuned")
    from stable_baselines3 import PPO

    for s in (0, 1):
        m = PPO.load(src["episodes"][s]["model"], device="cpu")
        ep = B.run_episode(B.make_env(task), B.trained_policy(task, m, "ppo"), 0)
        assert tuned["curves"][s][0] == [0, ep["return"]]
    # the finer-path rows of a DEM task and their labels
    dem = {"name": "d", "env_id": "catomenv/PumpActuator",
           "env_kwargs": {"fidelity": "rigid-frames", "solver": "implicit"},
           "recheck_substeps": B._substep_rows("t", [32, {"n": 1, "depth": 8}])}
    rows = {lab: kw for lab, kw, _ in B.recheck_settings(dem, ["analytic"])}
    assert rows["rigid-frames implicit n=32"]["implicit_substeps"] == 32
    assert "implicit_max_depth" not in rows["rigid-frames implicit n=32"]
    assert rows["rigid-frames implicit n=1 depth=8"]["implicit_max_depth"] == 8
    for bad in ([0], [{"n": 4, "halvings": 2}], [{"n": 4, "depth": 21}], "32"):
        with pytest.raises(ConfigError, match="recheck_substeps"):
            B._substep_rows("t", bad)
    # a models_from / init_from naming a task not listed before it is refused by name
    for key, where in (("models_from", None), ("init_from", "train")):
        bad_cfg = yaml.safe_load(open(path))
        t0 = bad_cfg["tasks"][0]
        if where:
            t0["train"] = {"ppo": {key: "tuned"}}
        else:
            t0[key] = "tuned"
        p2 = tmp_path / f"bad_{key}.yaml"
        p2.write_text(yaml.safe_dump(bad_cfg))
        with pytest.raises(ConfigError, match=key):
            B.load_config(str(p2))


def test_recheck_tables_keep_every_cell_under_its_policy():
    """The report's re-check tables (shipped results): one cell per header column in every
    row, "—" where a row lacks a policy (e.g. a fine-path re-check of the trained models
    only), so no value sits under another policy's name."""
    cfg = B.load_config(os.path.join(os.path.dirname(__file__), "..", "..", "configs",
                                     "rl_benchmark.yaml"))  # fmt: skip
    results = [x for t in cfg["tasks"] if (x := B._load_task_result(cfg, t["name"]))]
    assert results
    md = B.report_markdown(cfg, results, {"commit": "x", "created": "y", "command": "z"})
    blocks = md.split("Re-check (the same action trajectories, open loop):")[1:]
    assert blocks
    ragged = 0
    for r, block in zip([r for r in results if r.get("recheck")], blocks):
        rows = []
        for ln in block.strip().splitlines():  # the table: the first run of "|" lines
            if not ln.startswith("|"):
                break
            rows.append(ln)
        head = rows[0].strip("|").split("|")
        for ln in rows[2:]:
            assert len(ln.strip("|").split("|")) == len(head), (r["name"], ln)
        cols = [c.strip() for c in head[1:]]
        for label, row in r["recheck"].items():
            if set(row) != set(cols):
                ragged += 1
                line = next(ln for ln in rows[2:] if ln.startswith(f"| {label} |"))
                cells = [c.strip() for c in line.strip("|").split("|")[1:]]
                assert all(cells[i] == "—" for i, c in enumerate(cols) if c not in row)
    assert ragged > 0  # the shipped results have rows without some policy
