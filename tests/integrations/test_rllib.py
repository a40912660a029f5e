"""catomenv.integrations.rllib: creators, seeds across runners, the multi-agent env, the SB3 ->
RLlib config mapping, and PPO trained for two iterations single-agent (through
agents/train.py, engine: rllib) and multi-agent with one shared policy. One local Ray
(num_cpus=2) for the module. Skipped, with the reason, where RLlib is not installed."""

import os

import numpy as np
import pytest

pytest.importorskip("ray.rllib", reason="RLlib is not installed (pip install 'catomenv[rllib]')")

import gymnasium as gym  # noqa: E402
from ray.rllib.env.env_context import EnvContext  # noqa: E402

import catomenv  # noqa: E402
from agents.train import load_config as load_train_config
from agents.train import train as train_py
from catomenv.config import configs_dir  # noqa: E402
from catomenv.envs.spec import N_GLOBAL_FEATURES, N_MODULE_FEATURES  # noqa: E402
from catomenv.errors import ConfigError  # noqa: E402
from catomenv.integrations import rllib as cr  # noqa: E402

PUMP = "catomenv/PumpActuator-v1"
KW = {"Nz": 4, "mu": 0.04, "random_start": True}


def _native(seed, n=8):
    v = gym.make_vec(PUMP, num_envs=n, vectorization_mode="vector_entry_point", **KW)
    return v.reset(seed=seed)[0]


def test_vector_creator_returns_the_native_env_seeded_without_overlap():
    base, k = 10, 8
    # plain seeding overlaps: runner 1 (seed base + 1) repeats runner 0's copies shifted by one
    assert np.array_equal(_native(base)[1:], _native(base + 1)[:-1])
    seen = []
    for w in range(3):  # RLlib resets runner w's vector env with seed base + w
        venv = cr.make_env({"env_id": PUMP, "env_kwargs": KW, "seed": base, "num_envs": k})
        assert isinstance(venv.unwrapped, catomenv.envs.vector.CatomVectorEnv)
        obs = venv.reset(seed=base + w)[0]
        np.testing.assert_array_equal(obs, _native(base + w * k))  # copies base + wk + i
        seen.append(obs)
    assert not np.array_equal(seen[0][1:], seen[1][:-1])


def test_vector_creator_gives_the_dem_native_vector_env():
    from catomenv.envs.dem_vector import DEMVectorEnv

    venv = cr.make_env({"env_id": "catomenv/PrimitiveMI-v1", "num_envs": 2, "seed": 0,
                        "env_kwargs": {"fidelity": "rigid-frames"}})  # fmt: skip
    assert isinstance(venv.unwrapped, DEMVectorEnv) and venv.num_envs == 2
    assert venv.unwrapped.workers == 0  # single-process: the runners are the processes
    venv.close()


def test_creators_limit_numba_threads_to_the_runner(monkeypatch):
    import numba

    before = numba.get_num_threads()
    assert numba.config.NUMBA_NUM_THREADS > 1 or pytest.skip("one Numba thread only")
    try:
        cr.make_env({"env_id": PUMP, "env_kwargs": KW, "numba_threads": 1, "num_envs": 2})
        assert numba.get_num_threads() == 1
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
        monkeypatch.setenv("OMP_NUM_THREADS", "1")  # what Ray sets in a 1-CPU env runner
        cr.CatomMultiAgentEnv({"scene": "pump", "env_kwargs": KW})
        assert numba.get_num_threads() == 1
    finally:
        numba.set_num_threads(before)


def test_single_env_creator_shifts_seeds_by_runner():
    ctx = EnvContext({"env_id": PUMP, "env_kwargs": KW, "num_envs_per_env_runner": 8},
                     worker_index=2)  # fmt: skip
    env = cr.make_env(ctx)
    ref = gym.make(PUMP, **KW)
    # copy i of runner 2 is reset with seed + 2 + i: shifted to seed + 2 * 8 + i
    np.testing.assert_array_equal(env.reset(seed=7)[0], ref.reset(seed=7 + 2 * 7)[0])
    with pytest.raises(ConfigError, match="unknown key"):
        cr.make_env({"env_id": PUMP, "envkwargs": {}})


def test_multi_agent_env_fixed_order_per_agent_spaces_and_seed_shift():
    from ray.rllib.utils.pre_checks.env import check_multiagent_environments

    ctx = EnvContext({"scene": "pump", "env_kwargs": KW, "num_envs_per_env_runner": 3},
                     worker_index=2)  # fmt: skip
    env = cr.CatomMultiAgentEnv(ctx)
    par = catomenv.parallel_env("pump", **KW)
    assert env.possible_agents == par.possible_agents == [f"catom_{i}" for i in range(4)]
    assert set(env.observation_spaces) == set(env.action_spaces) == set(env.possible_agents)
    assert env.observation_spaces["catom_3"].shape == (N_MODULE_FEATURES + N_GLOBAL_FEATURES + 1,)
    assert env.action_spaces["catom_0"].shape == (2,)
    check_multiagent_environments(env)
    obs, _ = env.reset(seed=5)
    ref, _ = par.reset(seed=5 + 2 * (3 - 1))
    assert list(obs) == env.possible_agents
    for a in env.possible_agents:
        np.testing.assert_array_equal(obs[a], ref[a])
    act = {a: np.zeros(2, np.float32) for a in env.possible_agents}
    _, rew, term, trunc, _ = env.step(act)
    assert len(set(rew.values())) == 1 and "__all__" in term and "__all__" in trunc


def test_sb3_config_maps_onto_rllib():
    cfg = cr.algo_config("ppo", env_id=PUMP, env_kwargs=KW, n_envs=4, seed=3,
                         algo_kwargs={"n_steps": 128, "batch_size": 64, "n_epochs": 3,
                                      "learning_rate": 1e-3, "gamma": 0.9, "ent_coef": 0.01},
                         policy_kwargs={"net_arch": [32, 16]})  # fmt: skip
    assert cfg.train_batch_size_per_learner == 128 * 4
    assert (cfg.minibatch_size, cfg.num_epochs, cfg.lr, cfg.gamma, cfg.entropy_coeff) == (
        64, 3, 1e-3, 0.9, 0.01)  # fmt: skip
    assert cfg.num_envs_per_env_runner == 4 and cfg.gym_env_vectorize_mode == "vector_entry_point"
    assert cfg.sample_timeout_s is None and cfg.rollout_fragment_length == "auto"
    assert cfg.seed == 3 and cfg.env_config["seed"] == 3 and cfg.env == cr.SINGLE_AGENT_ENV
    assert cfg.model_config["fcnet_hiddens"] == [32, 16]
    sac = cr.algo_config("sac", env_id=PUMP, algo_kwargs={"learning_rate": 2e-4,
                                                          "learning_starts": 500})  # fmt: skip
    assert (sac.actor_lr, sac.critic_lr, sac.num_steps_sampled_before_learning_starts) == (
        2e-4, 2e-4, 500)  # fmt: skip
    with pytest.raises(ConfigError, match=r"algo_kwargs \['use_sde'\]"):
        cr.algo_config("ppo", env_id=PUMP, algo_kwargs={"use_sde": True})
    with pytest.raises(ConfigError, match="ppo only"):
        cr.algo_config("sac", multi_agent=True, scene="pump")
    with pytest.raises(ConfigError, match="unknown key"):
        cr.algo_config("ppo", env_id=PUMP, rllib={"num_runners": 2})


@pytest.mark.parametrize("name", ["train_ppo_pump", "train_sac_pump",
                                  "train_ppo_square_multiagent"])  # fmt: skip
def test_shipped_training_configs_build_an_rllib_config(name):
    cfg = load_train_config(str(configs_dir() / f"{name}.yaml"))
    ac = cr.algo_config(cfg["algo"], env_id=cfg.get("env_id"), scene=cfg.get("scene"),
                        env_kwargs=cfg["env_kwargs"], multi_agent=cfg["multiagent"],
                        n_envs=cfg["n_envs"], seed=cfg["seed"], algo_kwargs=cfg["algo_kwargs"],
                        policy_kwargs=cfg["policy_kwargs"])  # fmt: skip
    assert ac.seed == cfg["seed"] and ac.num_envs_per_env_runner == cfg["n_envs"]
    assert ac.is_multi_agent == cfg["multiagent"]


def test_train_py_trains_single_agent_ppo_on_rllib(ray_local, tmp_path):
    cfg = load_train_config(str(configs_dir() / "train_ppo_pump.yaml"))
    cfg.update(engine="rllib", out=str(tmp_path), total_timesteps=2 * 8 * 32, n_envs=8,
               env_kwargs={**cfg["env_kwargs"], "Nz": 4, "n_cycles": 1})  # fmt: skip
    cfg["algo_kwargs"].update(n_steps=32, batch_size=128, n_epochs=2)
    rows, path = train_py(cfg, progress=False)
    assert [r["iteration"] for r in rows] == [1, 2]
    assert rows[-1]["env_steps"] >= cfg["total_timesteps"]
    assert np.isfinite(rows[-1]["episode_return_mean"])  # episodes of 32 steps have ended
    assert rows[-1]["return_per_agent"] == rows[-1]["episode_return_mean"]
    assert os.path.isdir(path) and os.listdir(path)
    assert (tmp_path / "progress.csv").read_text().startswith("iteration,env_steps")
    assert (tmp_path / "config.yaml").exists()
    _check_checkpoint_policy(path, str(tmp_path))


def _check_checkpoint_policy(path, parent):
    """The checkpoint as an SB3-style policy: RLlib's deterministic action (the Gaussian's
    mean, the first half of the module's distribution inputs, mapped onto [-1, 1]), the
    same from the parent directory, batched rows, agents.evaluate's loops, bad input."""
    import torch
    from ray.rllib.core.columns import Columns

    from agents import evaluate as E

    pol = cr.CheckpointPolicy(path)
    assert pol.policy_id == "default_policy" and pol.normalize_actions
    env = gym.make(PUMP, **{**KW, "n_cycles": 1})
    obs, _ = env.reset(seed=3)
    a, _ = pol.predict(obs)
    assert a.shape == env.action_space.shape and a.dtype == env.action_space.dtype
    with torch.no_grad():
        logits = pol.module.forward_inference(
            {Columns.OBS: torch.from_numpy(obs[None].astype(np.float32))}
        )[Columns.ACTION_DIST_INPUTS][0].numpy()
    mean = logits[: env.action_space.shape[0]]
    assert np.allclose(a, np.clip(mean, -1.0, 1.0), rtol=0, atol=1e-6)
    assert np.array_equal(cr.CheckpointPolicy(parent).predict(obs)[0], a)
    rows = np.stack([obs, obs * 0.5])
    ab, _ = pol.predict(rows)
    assert ab.shape == (2,) + a.shape  # batched rows: the same up to BLAS rounding
    assert np.allclose(ab[0], a, rtol=0, atol=1e-6)
    res = E.evaluate(PUMP, {**KW, "n_cycles": 1}, {"rllib": f"rllib:{path}"}, [0, 1])
    assert np.isfinite(res["rllib"]["return"][0]) and res["rllib"]["steps"][0] > 0
    with pytest.raises(ConfigError, match="observation of shape"):
        pol.predict(np.zeros(7, np.float32))
    with pytest.raises(ConfigError, match="policy_id"):
        cr.CheckpointPolicy(path, policy_id="shared")
    with pytest.raises(ConfigError, match="no RLlib checkpoint"):
        cr.CheckpointPolicy(os.path.join(parent, "nowhere"))
    with pytest.raises(ConfigError, match="--task"):
        E.evaluate_model(path)
    env.close()


def test_multi_agent_ppo_with_one_shared_policy_trains_two_iterations(ray_local):
    import torch

    ac = cr.ppo_config(scene="pump", env_kwargs={"Nz": 3, "mu": 0.04, "n_cycles": 1},
                       multi_agent=True, n_envs=2, seed=0,
                       algo_kwargs={"n_steps": 64, "batch_size": 64, "n_epochs": 2})  # fmt: skip
    algo = ac.build_algo()
    try:
        module = algo.get_module("shared")
        assert set(algo.env_runner.module.keys()) == {"shared"}  # one policy for all
        w0 = [p.detach().clone() for p in module.parameters()]
        results = [algo.train() for _ in range(2)]
        w1 = list(algo.get_module("shared").parameters())
        assert any(not torch.equal(a, b) for a, b in zip(w0, w1))  # the policy was updated
        er = results[-1]["env_runners"]
        assert er["num_env_steps_sampled_lifetime"] >= 2 * 128
        # the multi-agent return is the shared reward summed over the 3 agents
        per_agent = er["agent_episode_returns_mean"]
        assert sorted(per_agent) == ["catom_0", "catom_1", "catom_2"]
        assert np.isclose(er["episode_return_mean"], sum(per_agent.values()), rtol=1e-6)
        assert np.allclose(list(per_agent.values()), er["episode_return_mean"] / 3, rtol=1e-6)
    finally:
        algo.stop()


def _nb_module(observation="local"):
    from gymnasium import spaces

    from agents import percatom
    from catomenv.envs.neighbourhood import obs_size

    spec = percatom.rllib_module_spec(observation)
    spec.observation_space = spaces.Box(-1, 1, (obs_size(observation),), np.float32)
    spec.action_space = spaces.Box(-1, 1, (2,), np.float32)
    return spec.build()


@pytest.mark.parametrize("observation", ["local", "local_progress"])
def test_neighbourhood_rl_module_builds_and_runs_every_forward_path(observation):
    import torch
    from ray.rllib.core.columns import Columns

    from agents import percatom
    from catomenv.envs.neighbourhood import N_BLOCK, obs_size

    torch.manual_seed(0)
    m = _nb_module(observation)
    assert type(m) is percatom.NeighbourhoodPPOModule and m.nb.observation == observation
    x = torch.rand(6, obs_size(observation)) * 2 - 1
    x[:, 2 * N_BLOCK] = 0.0  # no neighbour below
    batch = {Columns.OBS: x}
    outs = [m.forward_inference(batch), m.forward_exploration(batch), m.forward_train(batch)]
    for o in outs:  # (mean, log std) of the 2 actions, the same in every path
        assert o[Columns.ACTION_DIST_INPUTS].shape == (6, 4)
        assert torch.equal(o[Columns.ACTION_DIST_INPUTS], outs[0][Columns.ACTION_DIST_INPUTS])
    v = m.compute_values(batch)
    assert v.shape == (6,)
    assert torch.equal(m.compute_values(batch, outs[2][Columns.EMBEDDINGS]), v)
    # the policy is the neighbourhood encoder's: an absent neighbour's block is masked ...
    x2 = x.clone()
    x2[:, N_BLOCK : 2 * N_BLOCK] = torch.rand(6, N_BLOCK)
    assert torch.equal(m.forward_inference({Columns.OBS: x2})[Columns.ACTION_DIST_INPUTS],
                       outs[0][Columns.ACTION_DIST_INPUTS])  # fmt: skip
    # ... and its parameters are all the module has (no unused default encoder)
    names = {k.split(".")[0] for k, _ in m.named_parameters()}
    assert names == {"nb", "pi_head", "vf_head"}
    dist = m.get_train_action_dist_cls().from_logits(outs[2][Columns.ACTION_DIST_INPUTS])
    assert dist.sample().shape == (6, 2)


def test_neighbourhood_rl_module_refuses_the_wrong_layout():
    from gymnasium import spaces

    from agents import percatom

    spec = percatom.rllib_module_spec("local")
    spec.observation_space = spaces.Box(-1, 1, (19,), np.float32)  # observation="global"
    spec.action_space = spaces.Box(-1, 1, (2,), np.float32)
    with pytest.raises(ConfigError, match="observation='global'"):
        spec.build()
    with pytest.raises(ConfigError, match="observation"):
        percatom.rllib_module_spec("global")
    with pytest.raises(ConfigError, match="rl_module_spec"):
        cr.ppo_config(scene="pump", env_kwargs={"Nz": 3}, multi_agent=True,
                      policy_kwargs={"net_arch": [8]},
                      rl_module_spec=percatom.rllib_module_spec())  # fmt: skip


def test_multi_agent_ppo_trains_the_neighbourhood_module(ray_local):
    import torch

    from agents import percatom

    ac = cr.ppo_config(scene="pump", env_kwargs={"Nz": 3, "mu": 0.04, "n_cycles": 1,
                                                 "observation": "local"},
                       multi_agent=True, n_envs=2, seed=0,
                       algo_kwargs={"n_steps": 32, "batch_size": 64, "n_epochs": 1},
                       rl_module_spec=percatom.rllib_module_spec("local"))  # fmt: skip
    algo = ac.build_algo()
    try:
        module = algo.get_module("shared")
        assert type(module) is percatom.NeighbourhoodPPOModule
        assert set(algo.env_runner.module.keys()) == {"shared"}
        w0 = {k: p.detach().clone() for k, p in module.named_parameters()}
        res = algo.train()
        w1 = dict(algo.get_module("shared").named_parameters())
        # the encoder itself learned (not only the heads)
        assert any(not torch.equal(w0[k], w1[k]) for k in w0 if k.startswith("nb."))
        assert res["env_runners"]["num_env_steps_sampled_lifetime"] >= 2 * 32
    finally:
        algo.stop()
