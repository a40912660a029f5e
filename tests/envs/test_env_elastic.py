"""The registered envs on ``fidelity="elastic"`` (the DEM behind the ActuatorBackend).

Small scenes (M-I primitive, pump Nz = 2..3, square 4 x 1), few quasi-static steps.
Tolerances: DEM vs rigid formulas (analytic fidelity) within 2 % on the M-I primitive
(the elastic correction there is ~0.1 %, Sec. 4.2), 5 % on the pump's per-module forces.
"""

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env

import catomenv  # noqa: F401  (registers the ids)
from catomenv import analytic as A
from catomenv.baselines import RECONNECT_U
from catomenv.envs.spec import N_MODULE_FEATURES, RELEASED, u_of_torque
from catomenv.errors import ConfigError
from catomenv.fidelity.base import (
    STATUS_DEACTIVATED,
    STATUS_ENGAGED,
    STATUS_RELEASED,
    STATUS_STUCK,
)

PRIM = "catomenv/PrimitiveMI-v1"
PUMP = "catomenv/PumpActuator-v1"
SQUARE = "catomenv/SquareActuator-v1"


def _make(env_id, **kw):
    return gym.make(env_id, fidelity="elastic", **kw)


def _action(n, torque, rec):
    """Flat action: torque tau_i / tau and reconnection "index" | "hold" | "release"."""
    a = np.empty(2 * n, dtype=np.float32)
    a[0::2] = u_of_torque(torque)
    a[1::2] = RECONNECT_U[rec]
    return a


@pytest.mark.parametrize("fidelity", ["elastic", "rigid-frames"])
@pytest.mark.parametrize("env_id, kw", [(PRIM, {}), (PUMP, {"Nz": 2})])
def test_gymnasium_and_sb3_check_env(env_id, kw, fidelity):
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = gym.make(env_id, fidelity=fidelity, **kw)
    gym_check_env(env.unwrapped, skip_render_check=True)
    sb3_check_env(gym.make(env_id, fidelity=fidelity, **kw).unwrapped, warn=False)
    assert env.unwrapped.backend.fidelity == fidelity
    assert type(env.unwrapped._step).__name__ == "InterfaceStep"


def test_fixed_schedule_reward_matches_analytic_on_mi_primitive():
    env, ref = _make(PRIM), gym.make(PRIM, fidelity="analytic")
    env.reset(seed=0)
    ref.reset(seed=0)
    a = _action(1, 1.0, "index")
    for _ in range(6):
        _, r, *_ = env.step(a)
        _, ra, *_ = ref.step(a)
        # reward = F / (n tau / r) ~ 0.91 here; DEM vs rigid Eq. (16): measured 2e-5 with
        # the smooth final approach (the default), 0.1-0.2 % with the constant-speed one
        assert r == pytest.approx(ra, rel=1e-3)
        assert 0.85 < ra < 1.0


def test_torque_action_reaches_the_kernel():
    env = _make(PRIM)
    env.reset(seed=0)
    be = env.unwrapped.backend
    sc = be.scene
    f = {}
    for u in (1.0, 0.5, 0.0):
        env.reset(seed=0)
        for _ in range(2):
            _, _, _, _, info = env.step(_action(1, u, "index"))
        kernel = be.driver.sim.bodies.torque[sc.active_ids]
        np.testing.assert_allclose(kernel, u * be.tau * sc.torque_axis, rtol=0, atol=1e-30)
        f[u] = info["force"]
    unit = be.tau / be.r
    assert f[1.0] > 0.8 * unit
    # f_I of Eq. (16) is linear in tau: half torque, half force; zero torque, no force
    assert f[0.5] == pytest.approx(0.5 * f[1.0], rel=0.02)
    assert abs(f[0.0]) < 1e-3 * unit


def test_release_gives_zero_force_and_no_torque_work():
    env = _make(SQUARE, Nz=4, Nx=1)
    env.reset(seed=0)
    be = env.unwrapped.backend
    n = be.n_active
    _, r1, _, _, i1 = env.step(_action(n, 1.0, "index"))
    assert r1 > 0.5 and np.all(be.module_state()["status"] == STATUS_ENGAGED)
    w0 = be.torque_work()
    obs, r, _, _, info = env.step(_action(n, 1.0, "release"))  # release, full torque
    st = be.module_state()
    assert np.all(st["status"] == STATUS_RELEASED)
    assert np.all(st["contact_force"] == 0.0)
    assert abs(info["force"]) < 1e-6 * n * be.tau / be.r
    assert be.torque_work() == w0 and info["torque_work"] == 0.0
    # released modules get zero torque in the kernel (nothing to react it)
    assert np.all(be.driver.sim.bodies.torque[be.scene.active_ids] == 0.0)
    M = N_MODULE_FEATURES
    assert np.all(obs.reshape(-1)[: M * n].reshape(n, M)[:, RELEASED] == 1.0)


def test_index_rule_and_hold_on_the_mi_primitive_follow_the_analytic_model():
    """Attachment (index of the weak partner) and status vs the analytic backend."""
    env, ref = _make(PRIM), gym.make(PRIM, fidelity="analytic")
    for u_rec in ("index", "hold"):
        env.reset(seed=0)
        ref.reset(seed=0)
        be, ba = env.unwrapped.backend, ref.unwrapped.backend
        seen = set()
        for _ in range(20):  # reattachment at dH = 2r - h0 = 0.97 r (step 16)
            _, _, _, _, info = env.step(_action(1, 1.0, u_rec))
            _, _, _, _, ia = ref.step(_action(1, 1.0, u_rec))
            st, sa = be.module_state(), ba.module_state()
            assert st["attachment"][0] == sa["attachment"][0]
            assert info["module_status"][0] == ia["module_status"][0]
            seen.add(int(info["module_status"][0]))
        if u_rec == "index":
            assert st["attachment"][0] == 1 and seen == {STATUS_ENGAGED}
            assert info["force"] > 0.8 * be.tau / be.r
        else:  # blocked by B_1, no force on C
            assert st["attachment"][0] == 0 and STATUS_STUCK in seen
            assert abs(info["force"]) < 1e-3 * be.tau / be.r


def test_pump_module_forces_match_analytic():
    env, ref = _make(PUMP, Nz=3), gym.make(PUMP, fidelity="analytic", Nz=3)
    env.reset(seed=0)
    ref.reset(seed=0)
    a = _action(3, 1.0, "index")
    for _ in range(3):
        env.step(a)
        ref.step(a)
    f = env.unwrapped.backend.module_state()["contact_force"]
    fa = ref.unwrapped.backend.module_state()["contact_force"]
    # N_i of Eq. (25), increasing up the column; the top one is the wall force
    assert np.all(np.diff(fa) > 0)
    np.testing.assert_allclose(f, fa, rtol=2e-3)  # measured 1e-4 (smooth), 1.7 % (linear)


def test_seeded_determinism_with_random_actions_and_start():
    envs = [_make(PUMP, Nz=2, random_start=True) for _ in range(2)]
    acts = np.random.default_rng(3).uniform(-1, 1, size=(4, 4)).astype(np.float32)
    outs = []
    for env in envs:
        o, info = env.reset(seed=11)
        seq = [o]
        for a in acts:
            o, r, *_ = env.step(a)
            seq.append(o)
            seq.append(np.array([r]))
        outs.append((info["elongation"], np.concatenate(seq)))
    assert outs[0][0] == outs[1][0]
    np.testing.assert_array_equal(outs[0][1], outs[1][1])
    # a reset restores the same initial state bit for bit
    o1, _ = envs[0].reset(seed=11)
    np.testing.assert_array_equal(o1, outs[0][1][: o1.size])


def test_dynamic_time_mode():
    n_int, v = 300, 1e-4
    env = _make(PRIM, time_mode="dynamic", control_interval=n_int, wall_velocity=v)
    obs, _ = env.reset(seed=0)
    be = env.unwrapped.backend
    dt = be.driver.sim.dt
    forces, elong = [], []
    for k in range(1, 6):
        obs, r, term, trunc, info = env.step(_action(1, 1.0, "index"))
        assert np.all(np.isfinite(obs)) and env.observation_space.contains(obs)
        assert np.isfinite(r) and not term
        # the wall moved at v for control_interval DEM steps
        assert info["elongation"] == pytest.approx(k * n_int * dt * v, rel=1e-9)
        forces.append(info["force"])
        elong.append(info["elongation"])
    assert be.driver.steps == 5 * n_int
    # slow enough for the module to follow the wall: it keeps pushing, oscillating below the
    # quasi-static force of Eq. (16) at the same elongation (measured: mean 17 % below, the
    # samples 0.61-0.92 of it; over 12 steps up to 1.014)
    ratio = np.array(forces) / A.f_I(np.array(elong), be.r, be.tau, be.mu)
    assert 0.7 < ratio.mean() < 1.0 and ratio.max() < 1.05
    with pytest.raises(ConfigError, match="time_mode"):
        gym.make(PRIM, fidelity="analytic", time_mode="dynamic")


def test_lift_moves_only_when_the_force_carries_the_payload():
    unit = 16e-12 / 65e-6
    env = _make(PRIM, task="lift", payload=0.5 * unit, stall_limit=2)
    env.reset(seed=0)
    _, r, _, _, info = env.step(_action(1, 1.0, "index"))
    assert info["moved"] and r == pytest.approx(0.5)
    assert info["elongation"] == pytest.approx(2 * 65e-6 / 32)
    heavy = _make(PRIM, task="lift", payload=2.0 * unit, stall_limit=2)  # > f_I ~ 0.91
    heavy.reset(seed=0)
    for _ in range(2):
        _, r, term, _, info = heavy.step(_action(1, 1.0, "index"))
        assert not info["moved"] and r == 0.0 and info["elongation"] == 0.0
        assert 0.8 * unit < info["force"] < 1.0 * unit
    assert term  # stall_limit stalled steps


def test_fixed_schedule_episode_ends_with_deactivation_where_the_analytic_one_does():
    """n_reattach = 1: one reattachment, deactivation at 2r + 2(sqrt 3 - 1) r (Eq. (5))."""
    lengths = {}
    for fid in ("elastic", "analytic"):
        env = gym.make(PRIM, fidelity=fid)
        env.reset(seed=0)
        steps, term, trunc = 0, False, False
        while not (term or trunc) and steps < 200:
            _, _, term, trunc, info = env.step(_action(1, 1.0, "index"))
            steps += 1
        assert term and not trunc
        assert env.unwrapped.backend.module_state()["status"][0] == STATUS_DEACTIVATED
        lengths[fid] = (steps, info["elongation"])
    # ceil(stroke / dH), stroke = 2r + 2(sqrt 3 - 1) r, dH = 2r/32
    assert lengths["elastic"][0] == lengths["analytic"][0] == math.ceil(16 * 2 * math.sqrt(3))
    assert lengths["elastic"][1] == pytest.approx(lengths["analytic"][1], rel=1e-12)


def test_pump_hold_gets_stuck_at_the_wrap_like_the_analytic_model():
    """M-III with 'hold': at the wrap of alpha (top module first, h = r) the modules are
    blocked by the next wall modules, the chain is cut and the wall force vanishes."""
    env, ref = _make(PUMP, Nz=2), gym.make(PUMP, fidelity="analytic", Nz=2)
    env.reset(seed=0)
    ref.reset(seed=0)
    a = _action(2, 1.0, "hold")
    seen = set()
    for _ in range(18):
        _, r, _, _, info = env.step(a)
        _, ra, _, _, ia = ref.step(a)
        st = info["module_status"]
        np.testing.assert_array_equal(st, ia["module_status"])
        seen.update(st.tolist())
        # DEM vs rigid: within 8 % (largest near the end of a cycle, 5-7 % at h ~ r)
        assert r == pytest.approx(ra, rel=0.08, abs=1e-9)
    assert seen == {STATUS_ENGAGED, STATUS_STUCK}
    assert np.all(st == STATUS_STUCK) and r == 0.0 and info["force"] == 0.0
