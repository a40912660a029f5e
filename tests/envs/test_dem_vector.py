"""Native vector envs against Gymnasium's SyncVectorEnv of single envs (same kwargs, seeds
seed + i): observations, rewards, terminated/truncated bit for bit, the same info keys,
``_key`` masks and values, through autoresets (NEXT_STEP). DEM fidelities (DEMVectorEnv,
serial and threaded) and the analytic kernel (CatomVectorEnv)."""

import gymnasium as gym
import numpy as np
import pytest

import catomenv  # noqa: F401
from catomenv.envs.dem_vector import DEMVectorEnv
from catomenv.envs.vector import CatomVectorEnv
from catomenv.errors import ConfigError


def assert_infos_equal(native: dict, sync: dict) -> None:
    assert set(native) == set(sync)
    for k in sync:
        a, b = np.asarray(native[k]), np.asarray(sync[k])
        assert a.shape == b.shape, k
        if b.dtype == object:
            assert list(a) == list(b), k
        else:
            assert a.dtype.kind == b.dtype.kind, k
            np.testing.assert_array_equal(a, b, err_msg=k)


def run_both(env_id, kw, N, steps, seed, rng, native_kw=None, mode=None):
    """Step a native vector env and a sync one with the same random actions; compare."""
    nat = gym.make_vec(env_id, num_envs=N, vectorization_mode="vector_entry_point", **kw,
                       **(native_kw or {}))  # fmt: skip
    syn = gym.make_vec(env_id, num_envs=N, vectorization_mode="sync", **kw)
    on, inn = nat.reset(seed=seed)
    os_, ins = syn.reset(seed=seed)
    np.testing.assert_array_equal(on, os_)
    assert_infos_equal(inn, ins)
    n_done = 0
    for _ in range(steps):
        a = rng.uniform(-1, 1, nat.action_space.shape).astype(np.float32)
        if mode == "fixed":
            a[:] = 0.0  # the paper's rule
        out_n, out_s = nat.step(a), syn.step(a)
        for x, y in zip(out_n[:4], out_s[:4]):
            np.testing.assert_array_equal(x, y)
        assert_infos_equal(out_n[4], out_s[4])
        n_done += int((out_s[2] | out_s[3]).sum())
    nat.close()
    syn.close()
    return nat, n_done


@pytest.mark.parametrize(
    "fidelity,time_mode,threads",
    [("rigid-frames", "quasi_static", 2), ("elastic", "quasi_static", 1),
     ("rigid-frames", "dynamic", 1), ("elastic", "dynamic", 2)],
)  # fmt: skip
def test_dem_vector_env_equals_sync_vector_env(fidelity, time_mode, threads):
    kw = dict(Nz=2, fidelity=fidelity, time_mode=time_mode, max_steps=3, w_energy=0.1)
    if time_mode == "dynamic":
        kw["control_interval"] = 300
    rng = np.random.default_rng(1)
    nat, n_done = run_both("catomenv/PumpActuator-v1", kw, 3, 7, 5, rng, {"threads": threads},
                           "fixed" if time_mode == "quasi_static" else None)  # fmt: skip
    assert isinstance(nat.unwrapped, DEMVectorEnv)
    assert nat.unwrapped.threads == threads
    assert n_done >= 3  # every copy went through an autoreset


def test_dem_vector_env_square_random_start_and_reset_mask():
    kw = dict(Nz=4, Nx=1, fidelity="rigid-frames", random_start=True, max_steps=2)
    env_id = "catomenv/SquareActuator-v1"
    nat = gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point", **kw)
    syn = gym.make_vec(env_id, num_envs=2, vectorization_mode="sync", **kw)
    np.testing.assert_array_equal(nat.reset(seed=3)[0], syn.reset(seed=3)[0])
    a = np.ones(nat.action_space.shape, np.float32)
    for x, y in zip(nat.step(a)[:4], syn.step(a)[:4]):
        np.testing.assert_array_equal(x, y)
    mask = np.array([False, True])
    on, inn = nat.reset(options={"reset_mask": mask})
    os_, ins = syn.reset(options={"reset_mask": mask.copy()})
    np.testing.assert_array_equal(on, os_)
    assert_infos_equal(inn, ins)
    for x, y in zip(nat.step(a)[:4], syn.step(a)[:4]):
        np.testing.assert_array_equal(x, y)


@pytest.mark.parametrize("env_id,kw", [("catomenv/PumpActuator-v1", {"Nz": 4}),
                                       ("catomenv/SquareActuator-v1", {"Nz": 4, "Nx": 1})])
def test_analytic_vector_env_info_equals_sync_vector_env(env_id, kw):
    kw = dict(kw, max_steps=5, random_start=True, w_energy=0.2)
    nat, n_done = run_both(env_id, kw, 4, 23, 7, np.random.default_rng(2))
    assert isinstance(nat.unwrapped, CatomVectorEnv)
    assert n_done >= 8


def test_dem_vector_env_refuses_bad_arguments():
    with pytest.raises(ConfigError, match="threads"):
        DEMVectorEnv("pump", 2, threads=0, Nz=2, fidelity="rigid-frames")
    with pytest.raises(ConfigError, match="fidelity"):
        DEMVectorEnv("pump", 2, Nz=2, fidelity="analytic")
    v = DEMVectorEnv("pump", 2, Nz=2, fidelity="rigid-frames")
    v.reset(seed=0)
    with pytest.raises(ConfigError, match="shape"):
        v.step(np.zeros((3, 4), np.float32))
    a = np.zeros(v.action_space.shape, np.float32)
    a[1, 0] = np.nan
    with pytest.raises(ConfigError, match="NaN"):
        v.step(a)
    with pytest.raises(ConfigError, match="reset_mask"):
        v.reset(options={"reset_mask": np.zeros(2, bool)})
