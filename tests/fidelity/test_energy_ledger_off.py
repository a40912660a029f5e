"""The env DEM backends run without the energy ledger: same trajectory bits as with it.

The ledger (DEMParams.track_energy) is bookkeeping only; the env path reads no energy term
(torque work comes from the module angles). Off by default in the env backends because it
costs 1.03-1.20x per quasi-static env step. This test fails if turning it off changes a
single bit of what the agent sees, or if the env backends silently turn it back on.
"""

import gymnasium as gym
import numpy as np
import pytest

import catomenv  # noqa: F401
from catomenv.fidelity.elastic import ElasticBackend

CASES = [
    ("catomenv/PrimitiveMI-v1", "elastic", {}),
    ("catomenv/PrimitiveMI-v1", "rigid-frames", {}),
    ("catomenv/PumpActuator-v1", "rigid-frames", {"Nz": 4}),
]


def _episode(monkeypatch, env_id, fidelity, kw, track, n_steps=6):
    monkeypatch.setattr(ElasticBackend, "_track_energy", track)  # rigid-frames inherits it
    env = gym.make(env_id, fidelity=fidelity, **kw)
    obs, _ = env.reset(seed=3)
    assert env.unwrapped.backend.driver.sim.params.track_energy is track
    rng = np.random.default_rng(7)
    seen, rewards = [obs], []
    for _ in range(n_steps):
        a = (0.5 * rng.uniform(-1.0, 1.0, env.action_space.shape)).astype(np.float32)
        obs, r, term, trunc, info = env.step(a)
        seen.append(obs)
        rewards.append((r, info["force"], info["torque_work"]))
        if term or trunc:
            break
    env.close()
    return np.array(seen), np.array(rewards)


@pytest.mark.parametrize("env_id,fidelity,kw", CASES)
def test_ledger_off_is_bit_identical(monkeypatch, env_id, fidelity, kw):
    obs_on, rew_on = _episode(monkeypatch, env_id, fidelity, kw, True)
    obs_off, rew_off = _episode(monkeypatch, env_id, fidelity, kw, False)
    assert obs_on.shape == obs_off.shape and len(rew_on) >= 3
    assert np.array_equal(obs_on, obs_off)
    assert np.array_equal(rew_on, rew_off)


def test_env_backends_default_to_ledger_off():
    env = gym.make("catomenv/PrimitiveMI-v1", fidelity="elastic")
    env.reset(seed=0)
    assert env.unwrapped.backend.driver.sim.params.track_energy is False
    env.close()
