"""Gymnasium envs made by gym.make: checkers, determinism, reward sanity, render, errors."""

import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import catomenv
from catomenv import analytic as A
from catomenv.baselines import FixedSchedule, RandomPolicy
from catomenv.errors import ConfigError

SMALL = {
    "catomenv/SquareActuator-v0": {"Nz": 4, "Nx": 1},
    "catomenv/PumpActuator-v0": {"Nz": 4},
    "catomenv/PrimitiveMI-v0": {},
}
IDS = sorted(SMALL)


def test_registered_on_import_and_import_is_light():
    assert set(SMALL) <= set(gym.registry)
    code = "import sys, catomenv; print('numba' in sys.modules, 'torch' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]


@pytest.mark.parametrize("env_id", IDS)
@pytest.mark.parametrize("task", ["push", "lift"])
def test_checkers(env_id, task):
    env = gym.make(env_id, task=task, **SMALL[env_id])
    assert isinstance(env.action_space, gym.spaces.Box)
    assert env.action_space.dtype == np.float32 and env.observation_space.dtype == np.float32
    gym_check_env(env.unwrapped, skip_render_check=True)
    with warnings.catch_warnings():  # "env is wrapped" notice: the wrappers of gym.make
        warnings.simplefilter("ignore")
        gym_check_env(env, skip_render_check=True)
    sb3_check_env(env, warn=False)
    env.close()


@pytest.mark.parametrize("env_id", IDS)
def test_seeded_equivalence(env_id):
    kw = dict(SMALL[env_id], random_start=True)
    rng = np.random.default_rng(1)
    e1, e2 = gym.make(env_id, **kw), gym.make(env_id, **kw)
    o1, _ = e1.reset(seed=7)
    o2, _ = e2.reset(seed=7)
    assert np.array_equal(o1, o2)
    for _ in range(60):
        a = rng.uniform(-1.5, 1.5, e1.action_space.shape).astype(np.float32)
        s1, s2 = e1.step(a), e2.step(a)
        assert np.array_equal(s1[0], s2[0]) and s1[1:4] == s2[1:4]
        assert type(s1[1]) is float and type(s1[2]) is bool and type(s1[3]) is bool
        if s1[2] or s1[3]:
            e1.reset(seed=3)
            e2.reset(seed=3)
    # different seeds give different start phases
    starts = {gym.make(env_id, **kw).reset(seed=s)[1]["elongation"] for s in range(8)}
    assert len(starts) > 1


def _episode_return(env, policy, seed):
    obs, _ = env.reset(seed=seed)
    ret = 0.0
    while True:
        a, _ = policy.predict(obs, deterministic=True)
        obs, r, term, trunc, _ = env.step(a)
        ret += r
        if term or trunc:
            return ret


@pytest.mark.parametrize("env_id", IDS)
@pytest.mark.parametrize("w_energy", [0.0, 0.3])
def test_fixed_schedule_beats_random(env_id, w_energy):
    env = gym.make(env_id, w_energy=w_energy, random_start=True, **SMALL[env_id])
    fixed = np.mean([_episode_return(env, FixedSchedule(), s) for s in range(3)])
    rand = np.mean([_episode_return(env, RandomPolicy(s), s) for s in range(3)])
    assert fixed > rand + 1.0


def test_fixed_schedule_reward_is_paper_force_per_module():
    env = gym.make("catomenv/SquareActuator-v0", Nz=6, Nx=2, mu=0.2)
    b = env.unwrapped.backend
    env.reset(seed=0)
    a = np.ones(env.action_space.shape, np.float32)
    k = 0
    while True:
        _, r, term, trunc, info = env.step(a)
        k += 1
        ref = A.square_force(info["elongation"], b.r, b.tau, 6, 2, 0.2)
        assert info["force"] == pytest.approx(ref, rel=1e-12, abs=1e-300)
        assert r == pytest.approx(ref / (b.n_active * b.tau / b.r), rel=1e-12, abs=1e-300)
        assert r == info["reward_force"] + info["reward_energy"]
        if term or trunc:
            break
    assert term and not trunc and k == int(np.ceil(b.stroke / (2 * b.r / 32)))
    env = gym.make("catomenv/PumpActuator-v0", Nz=5, mu=0.04, n_cycles=1)
    b = env.unwrapped.backend
    env.reset(seed=0)
    for _ in range(32):
        _, r, term, _, info = env.step(np.ones(10, np.float32))
        ref = A.pump_force(info["elongation"], b.r, b.tau, 5, 0.04)
        assert info["force"] == pytest.approx(ref, rel=1e-12)
    assert term


@pytest.mark.parametrize("env_id", IDS)
@pytest.mark.parametrize("task", ["push", "lift"])
def test_generic_interface_path_equals_fused_kernel(env_id, task):
    """The ActuatorBackend path (what the elastic fidelity uses) gives the same numbers."""
    kw = dict(SMALL[env_id], task=task, w_energy=0.2)
    if task == "lift":
        kw["payload"] = 0.3 * 8 * 16e-12 / 65e-6
    fast, slow = gym.make(env_id, **kw), gym.make(env_id, fast=False, **kw)
    assert fast.unwrapped._fast and not slow.unwrapped._fast
    rng = np.random.default_rng(2)
    o1, _ = fast.reset(seed=0)
    o2, _ = slow.reset(seed=0)
    np.testing.assert_array_equal(o1, o2)
    for _ in range(80):
        a = np.clip(rng.normal(0.6, 0.6, fast.action_space.shape), -1, 1).astype(np.float32)
        s1, s2 = fast.step(a), slow.step(a)
        np.testing.assert_allclose(s1[0], s2[0], atol=1e-6)
        assert s1[1] == pytest.approx(s2[1], rel=1e-12, abs=1e-12)
        assert s1[2:4] == s2[2:4]
        for k in ("force", "torque_work", "moved", "elongation"):
            assert s1[4][k] == pytest.approx(s2[4][k], rel=1e-12, abs=1e-30)
        if s1[2] or s1[3]:
            fast.reset(seed=1)
            slow.reset(seed=1)


def test_lift_task_stalls_and_terminates():
    env = gym.make("catomenv/PumpActuator-v0", Nz=3, task="lift", payload=1.0, stall_limit=4)
    obs, _ = env.reset(seed=0)
    for _ in range(4):
        obs, r, term, trunc, info = env.step(np.ones(6, np.float32))
        assert not info["moved"] and info["elongation"] == 0.0 and r == 0.0
    assert term and not trunc


def test_dict_action_view_and_clipping():
    mk = lambda **k: gym.make("catomenv/SquareActuator-v0", Nz=4, Nx=1, **k)
    e_box, e_dict, e_big = mk(), mk(action_format="dict"), mk()
    assert isinstance(e_dict.action_space, gym.spaces.Dict)
    for e in (e_box, e_dict, e_big):
        e.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(30):
        tq = rng.uniform(-1, 1, 8).astype(np.float32)
        rc = rng.integers(0, 3, 8)
        flat = np.empty(16, np.float32)
        flat[0::2] = tq
        flat[1::2] = np.array([1.0, 0.0, -1.0])[rc]
        big = flat.copy()
        out = rng.random(8) < 0.5  # some torques beyond +-1 -> clipped to +-1
        big[0::2] = np.where(out, np.sign(tq) * rng.uniform(1.0, 5.0, 8), tq)
        flat[0::2] = np.where(out, np.sign(tq), tq)
        s1 = e_box.step(flat)
        s2 = e_dict.step({"torque": flat[0::2], "reconnect": rc})
        s3 = e_big.step(big)
        assert np.array_equal(s1[0], s2[0]) and s1[1] == s2[1]
        assert np.array_equal(s1[0], s3[0]) and s1[1] == s3[1]
        if s1[2] or s1[3]:
            break


@pytest.mark.parametrize("env_id", IDS)
def test_render_rgb_array(env_id):
    env = gym.make(env_id, render_mode="rgb_array", **SMALL[env_id])
    env.reset(seed=0)
    f0 = env.render()
    env.step(np.ones(env.action_space.shape, np.float32))
    f1 = env.render()
    for f in (f0, f1):
        assert f.dtype == np.uint8 and f.ndim == 3 and f.shape[2] == 3
    assert not np.array_equal(f0, f1)  # the force bar appears once the modules push


def test_config_errors():
    with pytest.raises(ConfigError, match="unknown key.*bogus"):
        gym.make("catomenv/SquareActuator-v0", bogus=1)
    with pytest.raises(ConfigError, match=r"Nx = 0 is out of range; allowed \[1, 64\]"):
        gym.make("catomenv/SquareActuator-v0", Nx=0)
    with pytest.raises(ConfigError, match="dH"):
        gym.make("catomenv/PumpActuator-v0", dH=-1e-6)
    with pytest.raises(ConfigError, match="task"):
        gym.make("catomenv/PumpActuator-v0", task="fly")
    with pytest.raises(ConfigError, match="w_energy"):
        gym.make("catomenv/PumpActuator-v0", w_energy=-1)
    with pytest.raises(ConfigError, match="time_mode='dynamic' needs a DEM fidelity"):
        gym.make("catomenv/PumpActuator-v0", time_mode="dynamic")
    env = gym.make("catomenv/PumpActuator-v0", Nz=3)
    env.reset(seed=0)
    for bad in (np.nan, np.inf):
        a = np.ones(6, np.float32)
        a[3] = bad
        with pytest.raises(ConfigError, match="NaN or inf"):
            env.step(a)
    with pytest.raises(ConfigError, match="shape"):
        env.step(np.ones(5, np.float32))


def test_parallel_env_exposed_and_reconnect_codes_match_physics():
    from catomenv.envs import core
    from catomenv.physics import state

    assert callable(catomenv.parallel_env)
    assert (core.RECONNECT_INDEX_RULE, core.RECONNECT_HOLD, core.RECONNECT_RELEASE) == (
        state.RECONNECT_INDEX_RULE,
        state.RECONNECT_HOLD,
        state.RECONNECT_RELEASE,
    )
