"""The one env step: named observation columns, env options, reset options, kernel sources."""

import dataclasses
import re
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import catomenv  # noqa: F401  (registers the ids)
from catomenv import _numba
from catomenv.defaults import ENV
from catomenv.envs import spec
from catomenv.envs.core import COMMON_DOC
from catomenv.errors import ConfigError

PUMP, SQUARE = "catomenv/PumpActuator-v1", "catomenv/SquareActuator-v1"


@pytest.mark.parametrize("env_id,kw", [(SQUARE, {"Nz": 4, "Nx": 1}), (PUMP, {"Nz": 3})])
def test_observation_structure_names_every_column(env_id, kw):
    env = gym.make(env_id, **kw)
    u = env.unwrapped
    s = u.observation_structure
    assert list(s) == list(spec.MODULE_FEATURES + spec.GLOBAL_FEATURES)
    idx = np.concatenate(list(s.values()))
    assert sorted(idx) == list(range(env.observation_space.shape[0]))  # a partition
    env.reset(seed=0)
    rc = np.tile(np.float32([1.0, 1.0]), u.n_active)
    rc[3] = -1.0  # module 1 released
    for _ in range(5):
        obs, _, _, _, info = env.step(rc)
    b = u.backend
    ms = b.module_state()
    np.testing.assert_allclose(obs[s["contact_force"]], ms["contact_force"] / b.force_scale,
                               rtol=1e-6)  # fmt: skip
    np.testing.assert_array_equal(obs[s["released"]], (ms["status"] == 2).astype(np.float32))
    assert obs[s["released"]][1] == 1.0 and obs[s["engaged"]][1] == 0.0
    assert obs[s["elongation"]][0] == np.float32(info["elongation"] / b.stroke)
    assert obs[s["time"]][0] == np.float32(5 / u.opts.max_steps)
    for name in spec.MODULE_FEATURES + spec.GLOBAL_FEATURES:  # every column is documented
        assert f"| {name} " in COMMON_DOC


def test_env_options_are_a_frozen_validated_dataclass_with_the_table_defaults():
    o, scene_kw = spec.EnvOptions.from_kwargs({"task": "lift", "Nz": 3, "w_energy": 0.5})
    assert (o.task, o.w_energy, scene_kw) == ("lift", 0.5, {"Nz": 3})
    for f in dataclasses.fields(o):
        if f.name in ENV and f.name not in ("task", "w_energy"):
            assert getattr(o, f.name) == ENV[f.name].default
    with pytest.raises(dataclasses.FrozenInstanceError):
        o.task = "push"
    with pytest.raises(ConfigError, match="stall_limit"):
        spec.EnvOptions(stall_limit=0)
    env = gym.make(PUMP, Nz=3)
    r = env.unwrapped.opts
    b = env.unwrapped.backend
    assert r.dH == b.cycle / 32 and r.payload == 0.0 and r.capacity is None
    # push: the stroke's 64 steps and stall_limit; lift: twice the steps
    assert r.max_steps == 64 + 8 and r.n_stroke == 64 and r.steps_per_cycle == 32
    assert env.spec.max_episode_steps == r.max_steps
    lift = gym.make(PUMP, Nz=3, task="lift").unwrapped
    assert lift.opts.max_steps == 2 * 64 + 8
    assert lift.opts.payload == 0.8 * lift.lift_capacity > 0
    with pytest.raises(ConfigError, match="unknown key.*'fast'"):
        gym.make(PUMP, Nz=3, fast=False)  # private now (_via_interface, tests only)


@pytest.mark.parametrize("via_interface", [False, True])
def test_reset_options_start_at_the_given_elongation_and_unknown_keys_are_refused(via_interface):
    env = gym.make(SQUARE, Nz=4, Nx=1, _via_interface=via_interface)
    b = env.unwrapped.backend
    H0 = 5 * b.cycle / 32
    obs, info = env.reset(seed=0, options={"elongation": H0})
    assert info["elongation"] == H0 and b.elongation == H0
    ref = gym.make(SQUARE, Nz=4, Nx=1)
    ref.reset(seed=0)
    for _ in range(5):
        o_ref, *_ = ref.step(np.ones(16, np.float32))
    # the index-rule configuration at H0 (forces not yet measured: contact_force 0)
    s = env.unwrapped.observation_structure
    for k in ("phase", "attachment", "engaged", "elongation", "cycle_phase"):
        np.testing.assert_array_equal(obs[s[k]], o_ref[s[k]], err_msg=k)
    with pytest.raises(ConfigError, match=r"unknown key\(s\) \['start'\] in reset options"):
        env.reset(options={"start": 0.0})
    with pytest.raises(ConfigError, match="elongation"):
        env.reset(options={"elongation": b.stroke})
    assert env.reset(options={})[1]["elongation"] == 0.0


def test_vector_env_reset_options_apply_to_every_copy():
    venv = gym.make_vec(PUMP, num_envs=3, vectorization_mode="vector_entry_point", Nz=3)
    b = venv.unwrapped.backend
    venv.reset(seed=0, options={"elongation": 0.25 * b.cycle})
    np.testing.assert_array_equal(b.state.H, 0.25 * b.cycle)


def test_every_kernel_source_exists():
    # the stale-cache check hashes these files: a renamed kernel module must be listed
    root = Path(_numba.__file__).parent
    listed = {root / p for p in _numba.KERNEL_SOURCES}
    assert all(p.is_file() for p in listed)
    njit_files = {p for p in root.rglob("*.py") if "physics" not in p.parts
                  and re.search(r"^@njit", p.read_text(), re.M)}  # fmt: skip
    assert njit_files <= listed, sorted(str(p) for p in njit_files - listed)
