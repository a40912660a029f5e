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
from catomenv.envs.spec import RECONNECT_TO_U, u_of_torque
from catomenv.errors import ConfigError
from catomenv.fidelity.base import STATUS_ENGAGED, STATUS_RELEASED

SMALL = {
    "catomenv/SquareActuator-v1": {"Nz": 4, "Nx": 1},
    "catomenv/PumpActuator-v1": {"Nz": 4},
    "catomenv/PrimitiveMI-v1": {},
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


def _episode(env, policy, seed):
    """(return, infos) of one episode."""
    obs, _ = env.reset(seed=seed)
    ret, infos = 0.0, []
    while True:
        a, _ = policy.predict(obs, deterministic=True)
        obs, r, term, trunc, info = env.step(a)
        ret += r
        infos.append(info)
        if term or trunc:
            return ret, infos


def _paper_force(env, H):
    """The rigid model's wall force (N) under the fixed schedule at elongations H (m):
    Eq. (1) (square), Eq. (6) (pump), Eq. (16) with the index rule (primitive)."""
    u = env.unwrapped
    b, sp = u.backend, u.backend.scene_params
    if u.scene == "square":
        return A.square_force(H, b.r, b.tau, sp["Nz"], sp["Nx"], b.mu, 1, sp["window"])
    if u.scene == "pump":
        return A.pump_force(H, b.r, b.tau, sp["Nz"], b.mu)
    a = np.minimum(np.floor((H + A.h0(b.r)) / (2 * b.r)), sp["n_reattach"])
    h = H - 2 * b.r * a
    dead = (a == sp["n_reattach"]) & (h >= 2 * (np.sqrt(3) - 1) * b.r)
    return np.where(dead, 0.0, A.f_I(np.where(dead, 0.0, h), b.r, b.tau, b.mu))


@pytest.mark.parametrize("env_id", IDS)
@pytest.mark.parametrize("w_energy", [0.0, 0.3])
def test_fixed_schedule_return_is_the_paper_force_and_random_gets_a_tenth(env_id, w_energy):
    env = gym.make(env_id, w_energy=w_energy, random_start=True, **SMALL[env_id])
    u = env.unwrapped
    unit = u.n_active * u.backend.tau / u.backend.r
    fixed = []
    for s in range(3):
        ret, infos = _episode(env, FixedSchedule(), s)
        H = np.array([i["elongation"] for i in infos])
        W = np.array([i["torque_work"] for i in infos])
        rf = sum(i["reward_force"] for i in infos)
        re = sum(i["reward_energy"] for i in infos)
        # the force term is the paper's force per module, step by step (Eqs. (1), (6), (16))
        assert rf == pytest.approx(np.sum(_paper_force(env, H)) / unit, rel=1e-12)
        assert re == pytest.approx(-w_energy * W.sum() / (unit * u.opts.dH), rel=1e-12, abs=0)
        assert ret == pytest.approx(rf + re, rel=1e-12)
        fixed.append(ret)
    rand = np.mean([_episode(env, RandomPolicy(s), s)[0] for s in range(3)])
    # a uniform random policy holds or releases 2/3 of the time and its torque averages
    # tau / 4 (spec.ACTION_DOC): measured 13-25 % of the fixed schedule's return
    assert rand < 0.35 * np.mean(fixed)


def test_fixed_schedule_reward_is_paper_force_per_module():
    env = gym.make("catomenv/SquareActuator-v1", Nz=6, Nx=2, mu=0.2)
    b = env.unwrapped.backend
    env.reset(seed=0)
    a = np.zeros(env.action_space.shape, np.float32)  # the paper's rule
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
    env = gym.make("catomenv/PumpActuator-v1", Nz=5, mu=0.04, n_cycles=1)
    b = env.unwrapped.backend
    env.reset(seed=0)
    for _ in range(32):
        _, r, term, _, info = env.step(np.zeros(10, np.float32))
        ref = A.pump_force(info["elongation"], b.r, b.tau, 5, 0.04)
        assert info["force"] == pytest.approx(ref, rel=1e-12)
    assert term


@pytest.mark.parametrize("env_id", IDS)
@pytest.mark.parametrize("task", ["push", "lift"])
def test_generic_interface_path_equals_fused_kernel(env_id, task):
    """The ActuatorBackend path (what the DEM fidelities use) gives the same numbers: both end
    in the one Numba env step (catomenv.envs.step). Bit for bit but for the torque work,
    which the interface reads as a difference of cumulative works (1 ulp)."""
    kw = dict(SMALL[env_id], task=task, w_energy=0.2)
    if task == "lift":
        kw["payload"] = 0.3 * 8 * 16e-12 / 65e-6
    fast, slow = gym.make(env_id, **kw), gym.make(env_id, _via_interface=True, **kw)
    assert type(fast.unwrapped._step).__name__ == "AnalyticEnvBatch"
    assert type(slow.unwrapped._step).__name__ == "InterfaceStep"
    rng = np.random.default_rng(2)
    o1, _ = fast.reset(seed=0)
    o2, _ = slow.reset(seed=0)
    np.testing.assert_array_equal(o1, o2)
    for _ in range(80):
        a = np.clip(rng.normal(0.6, 0.6, fast.action_space.shape), -1, 1).astype(np.float32)
        s1, s2 = fast.step(a), slow.step(a)
        np.testing.assert_array_equal(s1[0], s2[0])
        assert s1[1] == pytest.approx(s2[1], rel=1e-12, abs=1e-12) and s1[2:4] == s2[2:4]
        for k in ("reward_force", "force", "force_per_module", "moved", "elongation"):
            assert s1[4][k] == s2[4][k], k
        for k in ("torque_work", "reward_energy"):
            assert s1[4][k] == pytest.approx(s2[4][k], rel=1e-12, abs=1e-300), k
        if s1[2] or s1[3]:
            fast.reset(seed=1)
            slow.reset(seed=1)


def test_lift_task_stalls_and_terminates():
    env = gym.make("catomenv/PumpActuator-v1", Nz=3, task="lift", payload=1.0, stall_limit=4)
    obs, _ = env.reset(seed=0)
    for _ in range(4):
        obs, r, term, trunc, info = env.step(np.zeros(6, np.float32))
        assert not info["moved"] and info["elongation"] == 0.0 and r == 0.0
    assert term and not trunc


def test_dict_action_view_and_clipping():
    mk = lambda **k: gym.make("catomenv/SquareActuator-v1", Nz=4, Nx=1, **k)
    e_box, e_dict, e_big = mk(), mk(action_format="dict"), mk()
    assert isinstance(e_dict.action_space, gym.spaces.Dict)
    for e in (e_box, e_dict, e_big):
        e.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(30):
        tq = rng.uniform(-1, 1, 8).astype(np.float32)  # tau_i / tau of the dict view
        rc = rng.integers(0, 3, 8)
        out = rng.random(8) < 0.5  # some torques at +-1: the box u beyond [-1, 1] clips
        tq = np.where(out, np.sign(tq), tq).astype(np.float32)
        flat = np.empty(16, np.float32)
        flat[0::2] = u_of_torque(tq)
        flat[1::2] = np.array(RECONNECT_TO_U)[rc]
        big = flat.copy()
        big[0::2] = np.where(out & (tq > 0), rng.uniform(0.0, 5.0, 8),
                             np.where(out, -rng.uniform(1.0, 5.0, 8), flat[0::2]))  # fmt: skip
        s1 = e_box.step(flat)
        s2 = e_dict.step({"torque": tq, "reconnect": rc})
        s3 = e_big.step(big)
        assert np.array_equal(s1[0], s2[0]) and s1[1] == s2[1]
        assert np.array_equal(s1[0], s3[0]) and s1[1] == s3[1]
        if s1[2] or s1[3]:
            break


@pytest.mark.parametrize("env_id", IDS)
def test_render_rgb_array_draws_elongation_force_and_states(env_id):
    from catomenv.envs import render as R

    env = gym.make(env_id, render_mode="rgb_array", **SMALL[env_id])
    u = env.unwrapped
    n, b = u.n_active, u.backend
    env.reset(seed=0)

    def drawn(frame):
        """(elongation-bar pixels, force-bar pixels, pixels of each state colour)."""
        colour = lambda c: int(np.all(frame == c, axis=-1).sum())
        bar = frame[0], frame[R.BAR // 2]
        states = {st: colour(R.COLOURS[st]) for st in (STATUS_ENGAGED, STATUS_RELEASED)}
        return (int(np.all(bar[0] == (120, 120, 120), axis=-1).sum()),
                int(np.all(bar[1] == (40, 170, 60), axis=-1).sum()), states)  # fmt: skip

    f0 = env.render()
    assert f0.dtype == np.uint8 and f0.shape == (R.HEIGHT, R.WIDTH, 3)
    e0, g0, c0 = drawn(f0)
    assert (e0, g0) == (0, 0) and c0[STATUS_ENGAGED] > 0 and c0[STATUS_RELEASED] == 0
    for _ in range(6):
        _, _, _, _, info = env.step(np.zeros(2 * n, np.float32))
    e1, g1, c1 = drawn(env.render())
    # the bars are the elongation / stroke and the wall_force observation tanh(F / unit)
    assert e1 == int(info["elongation"] / b.stroke * R.WIDTH) > 0
    assert g1 == int(np.tanh(info["force"] / (n * b.tau / b.r)) * (R.WIDTH // 2)) > 0
    release = np.tile(np.float32([0.0, -1.0]), n)
    _, _, _, _, info = env.step(release)
    e2, g2, c2 = drawn(env.render())
    # every module now drawn in the released colour (the same discs, moved to phase 0 on M-I)
    assert c2[STATUS_ENGAGED] == 0
    assert c2[STATUS_RELEASED] == pytest.approx(c1[STATUS_ENGAGED], rel=0.02)
    assert g2 == 0 and info["force"] == 0.0


def test_config_errors():
    with pytest.raises(ConfigError, match="unknown key.*bogus"):
        gym.make("catomenv/SquareActuator-v1", bogus=1)
    with pytest.raises(ConfigError, match=r"Nx = 0 is out of range; allowed \[1, 64\]"):
        gym.make("catomenv/SquareActuator-v1", Nx=0)
    with pytest.raises(ConfigError, match="dH"):
        gym.make("catomenv/PumpActuator-v1", dH=-1e-6)
    with pytest.raises(ConfigError, match="task"):
        gym.make("catomenv/PumpActuator-v1", task="fly")
    with pytest.raises(ConfigError, match="w_energy"):
        gym.make("catomenv/PumpActuator-v1", w_energy=-1)
    with pytest.raises(ConfigError, match="time_mode='dynamic' needs a DEM fidelity"):
        gym.make("catomenv/PumpActuator-v1", time_mode="dynamic")
    env = gym.make("catomenv/PumpActuator-v1", Nz=3)
    env.reset(seed=0)
    for bad in (np.nan, np.inf):
        a = np.ones(6, np.float32)
        a[3] = bad
        with pytest.raises(ConfigError, match="NaN or inf"):
            env.step(a)
    with pytest.raises(ConfigError, match="shape"):
        env.step(np.ones(5, np.float32))


def test_parallel_env_exposed_and_reconnect_codes_match_physics():
    from catomenv.fidelity import base
    from catomenv.physics import state

    assert callable(catomenv.parallel_env)
    assert (base.RECONNECT_INDEX_RULE, base.RECONNECT_HOLD, base.RECONNECT_RELEASE) == (
        state.RECONNECT_INDEX_RULE,
        state.RECONNECT_HOLD,
        state.RECONNECT_RELEASE,
    )
