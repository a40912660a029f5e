"""QuasiStaticDriver.move_sampled (the dynamic time mode's chunks) gives the state and the
force samples of move(v s dt, n_steps=s) + wall_force per chunk bit for bit: the wall is
not stopped between chunks, and no step can see that stop."""

import copy

import gymnasium as gym
import numpy as np
import pytest

import catomenv  # noqa: F401


def chunked_moves(d, v, n, every):
    """The dynamic chunks as ElasticBackend.dynamic_steps ran them before move_sampled."""
    total, k, done = 0.0, 0, 0
    while done < n:
        s = min(every, n - done)
        if v != 0.0:
            d.move(v * s * d.sim.dt, n_steps=s)
        else:
            d.sim.step(s)
            d.steps += s
            d.check_deactivation()
        done += s
        total += d.wall_force()
        k += 1
    return total, k


@pytest.mark.parametrize("v,n,every", [(1e-4, 1000, 100), (-3e-4, 950, 100), (0.0, 300, 100),
                                       (2e-3, 1234, 77)])  # fmt: skip
def test_move_sampled_is_move_per_chunk(v, n, every):
    env = gym.make("catomenv/PumpActuator-v1", Nz=4, fidelity="elastic")
    env.reset(seed=0)
    d0 = env.unwrapped.backend.driver
    a, b = copy.deepcopy(d0), copy.deepcopy(d0)
    want = chunked_moves(a, v, n, every)
    got = b.move_sampled(v, n, every)
    assert got == want and got[1] == -(-n // every)
    assert (a.dH, a.steps, a.sim.n_steps) == (b.dH, b.steps, b.sim.n_steps)
    for name in ("pos", "vel", "angvel", "quat", "torque"):
        assert getattr(a.sim.bodies, name).tobytes() == getattr(b.sim.bodies, name).tobytes()
    assert np.all(b.sim.bodies.vel[b._wall] == 0.0)  # the wall is at rest afterwards
