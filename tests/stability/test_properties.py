"""Property-based tests (hypothesis): random small DEM scenes and random action sequences.

Properties: never NaN; the DEM energy ledger K + U + dissipations - works stays constant
to a small fraction of the energy that flowed through it; the env's torque work is
non-negative, non-decreasing and bounded by the rolling the stroke allows; same inputs,
same numbers (bit for bit). Examples are derandomized so that CI sees the same cases.
"""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from catomenv.envs.primitive import PrimitiveMIEnv
from catomenv.envs.pump import PumpActuatorEnv
from catomenv.envs.square import SquareActuatorEnv
from catomenv.physics import (
    NO_BOND,
    STRONG,
    WEAK,
    Bodies,
    DEMParams,
    MaterialTable,
    Simulation,
)

R = 65e-6  # m
M = 0.69e-9  # kg
TAU = 16e-12  # N m

SETTINGS = settings(
    max_examples=20,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)


# --------------------------------------------------------------------------- DEM scenes
@st.composite
def small_scenes(draw):
    n = draw(st.integers(2, 6))
    seed = draw(st.integers(0, 2**31 - 1))
    rng = np.random.default_rng(seed)
    # bodies on a jittered cubic grid, touching or a little apart (no real overlap)
    grid = np.stack(np.meshgrid(*[np.arange(2)] * 3, indexing="ij"), -1).reshape(-1, 3)[:n]
    gap = draw(st.floats(0.0, 0.02))
    pos = grid * 2.0 * R * (1.0 + gap) + rng.uniform(0.0, 5e-4 * R, size=(n, 3))
    young = 10.0 ** rng.uniform(6.0, 10.0, n) if draw(st.booleans()) else np.full(n, 1e8)
    b = Bodies.spheres(pos, R, M, 1e8, ks_ratio=0.3)
    b.young[:] = young
    b.friction[:] = draw(st.sampled_from([0.0, 0.3, 1.0]))
    b.role[:] = rng.integers(0, 2, n)
    b.material[:] = rng.integers(0, 3, n)
    b.index[:] = rng.integers(0, 3, n)
    dyn = rng.random(n) < 0.8
    dyn[0] = True
    b.dynamic[:] = dyn
    b.vel[:] = rng.normal(scale=1e-3, size=(n, 3)) * dyn[:, None]
    b.angvel[:] = rng.normal(scale=30.0, size=(n, 3)) * dyn[:, None]
    b.torque[:] = rng.uniform(-2 * TAU, 2 * TAU, size=(n, 3))
    kinds = [NO_BOND, WEAK, STRONG]
    pairs = {(a, c): int(kinds[rng.integers(0, 3)]) for a in range(3) for c in range(a, 3)}
    mt = MaterialTable.from_pairs(3, pairs)
    params = DEMParams(
        damping=draw(st.sampled_from([0.0, 0.1, 0.3])),
        dt_safety=draw(st.sampled_from([0.2, 0.5, 0.9])),
    )
    return b, mt, params


def _run(b, mt, params, steps=400):
    sim = Simulation(b, mt, params)
    sim.step(steps)
    return sim


LEDGER_FLOWS = (
    "kinetic",
    "elastic",
    "friction_dissipation",
    "damping_dissipation",
    "fracture_dissipation",
    "torque_work",
    "external_work",
    "kinematic_work",
    "constraint_work",
)


@SETTINGS
@given(small_scenes())
def test_random_scenes_never_nan_and_the_ledger_closes(scene):
    b, mt, params = scene
    sim = Simulation(b, mt, params)
    sim.step(1)
    e0 = sim.energy()
    sim.step(400)
    bb = sim.bodies
    for a in (bb.pos, bb.vel, bb.angvel, bb.quat, sim.body_forces, sim.body_torques):
        assert np.all(np.isfinite(a))
    assert np.allclose(np.linalg.norm(bb.quat, axis=1), 1.0, atol=1e-12)
    e = sim.energy()
    assert all(math.isfinite(v) for v in e.values())
    assert e["kinetic"] >= -1e-30 and e["elastic"] >= 0.0
    assert e["friction_dissipation"] >= 0.0 and e["damping_dissipation"] >= -1e-30
    # the ledger's error is a small fraction of the energy that went through it. Its
    # source: a contact that opens (or closes) between two steps releases kn u_n^2 / 2
    # while the trapezoidal work sees kn u_n (u_n - u_{n+1}) / 2, an error of at most
    # kn (v_n dt)^2 / 2 per event, i.e. a fraction (w dt)^2 / 2 of that contact's energy
    # when pre-overlapped bodies pop apart at w dt ~ 0.1 (observed worst: 1.4e-3)
    scale = e0["kinetic"] + e0["elastic"] + sum(abs(e[k]) for k in LEDGER_FLOWS)
    assert abs(e["balance_error"]) <= 1e-2 * scale, (e["balance_error"], scale)


@settings(max_examples=15, deadline=None, derandomize=True)
@given(small_scenes())
def test_random_scenes_are_deterministic(scene):
    b, mt, params = scene
    s1 = _run(b.copy(), mt, params, 200)
    s2 = _run(b.copy(), mt, params, 200)
    assert np.array_equal(s1.bodies.pos, s2.bodies.pos)
    assert np.array_equal(s1.bodies.angvel, s2.bodies.angvel)
    assert s1.energy() == s2.energy()
    c1, c2 = s1.contacts(), s2.contacts()
    assert all(np.array_equal(c1[k], c2[k]) for k in c1)


def test_shear_energy_released_by_a_breaking_bond_is_booked():
    """A weak bond between two kinematic catoms sheared until it breaks (mu = 0): the
    stored shear energy Fs^2 / 2ks vanishes in one step and must appear as dissipation,
    so that work in = dissipation and the ledger closes to rounding."""
    b = Bodies.spheres(
        np.array([[0.0, 0.0, 0.0], [2.0 * R, 0.0, 0.0]]),
        R,
        M,
        1e8,
        friction=0.0,
        dynamic=[False, False],
    )
    mt = MaterialTable.from_pairs(1, {(0, 0): WEAK}, normal_strength=math.inf, shear_strength=1e5)
    sim = Simulation(b, mt, DEMParams())
    assert int(sim.contacts()["kind"][0]) == WEAK
    sim.set_velocity([0], [0.0, 0.0, 1e-2])
    while sim.n_broken == 0:
        sim.step(50)
        assert sim.n_steps < 20000
    sim.step(50)
    e = sim.energy()
    w_in = e["kinematic_work"]
    assert w_in > 0.0 and e["elastic"] == 0.0
    d = e["friction_dissipation"] + e["fracture_dissipation"]
    assert d == pytest.approx(w_in, rel=1e-6)
    assert abs(e["balance_error"]) <= 1e-6 * w_in


# ------------------------------------------------------------------ env action sequences
@st.composite
def env_cases(draw):
    scene = draw(st.sampled_from(["square", "pump", "primitive"]))
    if scene == "square":
        kw = {
            "Nz": draw(st.integers(2, 6)),
            "Nx": draw(st.integers(1, 2)),
            "window": draw(st.integers(1, 2)),
            "mu": draw(st.sampled_from([0.0, 0.1, 0.5, 1.0])),
        }
        cls = SquareActuatorEnv
    elif scene == "pump":
        kw = {"Nz": draw(st.integers(1, 6)), "mu": draw(st.sampled_from([0.0, 0.04, 0.3]))}
        cls = PumpActuatorEnv
    else:
        kw = {
            "n_reattach": draw(st.integers(0, 3)),
            "mu": draw(st.sampled_from([0.0, 0.2, 1.0])),
        }
        cls = PrimitiveMIEnv
    kw["task"] = draw(st.sampled_from(["push", "lift"]))
    kw["w_energy"] = draw(st.sampled_from([0.0, 0.5]))
    n_steps = draw(st.integers(5, 40))
    seed = draw(st.integers(0, 2**31 - 1))
    # actions mix the documented thresholds, out-of-range values and random ones
    special = st.sampled_from([-1.0, -1 / 3, 0.0, 1 / 3, 1.0, -3.0, 3.0])
    vals = draw(
        st.lists(
            st.one_of(special, st.floats(-3.0, 3.0, allow_nan=False)),
            min_size=8,
            max_size=8,
        )
    )
    return cls, kw, n_steps, seed, vals


def _episode(cls, kw, n_steps, seed, vals):
    env = cls(**kw)
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    shape = env.action_space.shape
    out = [obs]
    work = []
    for _ in range(n_steps):
        a = np.asarray(rng.choice(vals, size=shape), dtype=np.float32)
        obs, rew, term, trunc, info = env.step(a)
        out.append((obs, rew, term, trunc, tuple(sorted(info.items()))))
        work.append(info["torque_work"])
        if term or trunc:
            break
    return env, out, np.array(work)


@SETTINGS
@given(env_cases())
def test_random_action_sequences_never_nan_and_work_is_bounded(case):
    cls, kw, n_steps, seed, vals = case
    env, out, work = _episode(cls, kw, n_steps, seed, vals)
    assert env.observation_space.contains(out[0])
    for obs, rew, _, _, info in out[1:]:
        assert env.observation_space.contains(obs)
        assert np.all(np.isfinite(obs)) and math.isfinite(rew)
        d = dict(info)
        for k in ("reward_force", "reward_energy", "force", "torque_work", "elongation"):
            assert math.isfinite(d[k]), k
        # each module's force is capped at force_cap tau/r (default 20): |F| <= n cap tau/r
        assert abs(d["force"]) <= env.n_active * 20.0 * env.backend.tau / env.backend.r * (1 + 1e-9)
        # (the increment that reaches full extension may overshoot it by less than dH)
        assert 0.0 <= d["elongation"] < env.backend.stroke + env.opts.dH
    # torque work: >= 0 per step, and no module can roll more than the stroke allows
    b = env.backend
    assert np.all(work >= 0.0)
    bound = b.n_active * b.tau * b.dphi_cycle * (b.stroke / b.cycle + 2.0)
    assert work.sum() <= bound


@settings(max_examples=15, deadline=None, derandomize=True)
@given(env_cases())
def test_random_action_sequences_are_deterministic(case):
    _, out1, _ = _episode(*case)
    _, out2, _ = _episode(*case)
    assert len(out1) == len(out2)
    assert np.array_equal(out1[0], out2[0])
    for a, b in zip(out1[1:], out2[1:]):
        assert np.array_equal(a[0], b[0]) and a[1:4] == b[1:4]
        # info: the same keys, equal scalars and equal per-module arrays
        assert [k for k, _ in a[4]] == [k for k, _ in b[4]]
        for (k, x), (_, y) in zip(a[4], b[4]):
            assert np.array_equal(x, y) and np.asarray(x).dtype == np.asarray(y).dtype, k
