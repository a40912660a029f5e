"""The fast paths of the analytic env step give the same numbers as the plain ones.

* the chunked parallel env step (many copies) equals the serial one bit for bit;
* the one-pass M-I push increment equals the rules applied in separate passes;
* the memo of m1_alpha / m1_unit_force returns exactly the functions' values;
* the exponent-bit finiteness check of the vector env equals ``np.isfinite``.
"""

import numpy as np
import pytest

from catomenv import analytic as an
from catomenv.envs.batched import AnalyticEnvBatch, actions_finite
from catomenv.envs.spec import EnvOptions
from catomenv.fidelity import m1_rolling as M1
from catomenv.fidelity.analytic_backend import AnalyticBackend


def _batch(scene, kw, n_envs, n_chunks=None, **opts):
    b = AnalyticBackend(scene, n_envs=n_envs, n_chunks=n_chunks, **kw)
    return AnalyticEnvBatch(b, EnvOptions(**opts).resolve(b))


def _actions(rng, N, n, p_index):
    a = rng.uniform(-1.2, 1.2, (N, 2 * n)).astype(np.float32)
    a[:, 1::2] = np.where(rng.random((N, n)) < p_index, 1.0, a[:, 1::2])
    return a


@pytest.mark.parametrize("scene,kw", [("square", {"Nz": 6, "Nx": 2}), ("pump", {"Nz": 5})])
@pytest.mark.parametrize("task", ["push", "lift"])
def test_parallel_chunks_equal_serial_bit_for_bit(scene, kw, task):
    N = 300
    unit = 0.4 * 16e-12 / 65e-6
    pay = unit * (24 if scene == "square" else 5)
    opts = dict(task=task, w_energy=0.1, max_steps=200, payload=pay)
    ser, par = _batch(scene, kw, N, 1, **opts), _batch(scene, kw, N, 3, **opts)
    assert ser._kernel.__name__ == "step_serial" and par._kernel.__name__ == "step_parallel"
    rng = np.random.default_rng(3)
    b = ser.backend
    H0 = np.minimum(rng.integers(0, 32, N) * b.cycle / 32, 0.999 * b.stroke)
    for x in (ser, par):
        x.reset(np.ones(N, bool), H0)
    np.testing.assert_array_equal(ser.obs, par.obs)
    for _ in range(60):
        a = _actions(rng, N, b.n_active, 0.7)
        for x in (ser, par):
            x.step(a)
        np.testing.assert_array_equal(ser.obs, par.obs)
        for name in ser.res._fields:
            np.testing.assert_array_equal(getattr(ser.res, name), getattr(par.res, name), name)
        for name in ser.backend.state._fields:
            np.testing.assert_array_equal(getattr(ser.backend.state, name),
                                          getattr(par.backend.state, name), name)  # fmt: skip
        done = ser.res.term | ser.res.trunc
        if done.any():
            for x in (ser, par):
                x.reset(done, np.zeros(N))


def test_index_rule_at_full_torque_is_eq1_with_the_memo():
    # all modules +tau, index rule: the kernel's total force is Eq. (1) (memo on)
    bt = _batch("square", {"Nz": 8, "Nx": 2, "mu": 0.2}, 4, max_steps=400, stall_limit=400)
    b = bt.backend
    dH = b.cycle / 32
    bt.reset(np.ones(4, bool), np.zeros(4))
    act = np.zeros((4, 2 * b.n_active), np.float32)  # the paper's rule
    for k in range(1, 40):
        bt.step(act)
        ref = an.square_force(k * dH, b.r, b.tau, 8, 2, 0.2, 1, 1)
        np.testing.assert_allclose(bt.res.force, ref, rtol=1e-12)
    assert np.isfinite(b.scratch.memo[0, 0]).sum() > 0  # the memo was used


def test_memo_hits_return_the_functions_values():
    b = AnalyticBackend("primitive", mu=0.2)
    p = b.params
    memo = M1.new_memo()
    assert np.isnan(memo[0]).all() and np.isnan(memo[2]).all()
    for x in np.linspace(-0.9 * p.r, 0.9 * p.r, 7):
        for q, f in ((M1.MEMO_ALPHA, lambda h: M1.m1_alpha(h, p.r)),
                     (M1.MEMO_UNIT_FORCE, lambda h: M1.m1_unit_force(h, p.r, p.mu))):  # fmt: skip
            v1 = M1.memo_eval(q, x, p, memo)  # miss
            v2 = M1.memo_eval(q, x, p, memo)  # hit
            assert v1 == v2 == f(x)
    assert np.isfinite(memo[0]).sum() == np.isfinite(memo[2]).sum() > 1


def _separate_passes(p, sc, H_old, H_new, a, status, alpha, fmod, torque, mode):
    """The M-I push increment as separate passes over the modules (the reference)."""
    a_rule = M1.index_rule_attachment(H_old, p)
    for i in range(a.shape[0]):
        M1.reconnect_module(i, H_old, a_rule, a, status, alpha, mode[i], p, sc.memo)
    W = sum(M1.move_module(i, H_new, a, status, alpha, torque[i], mode[i], p, sc.memo)
            for i in range(a.shape[0]))  # fmt: skip
    F = sum(M1.force_module(i, H_new, a, status, fmod, torque[i], p, sc.memo)
            for i in range(a.shape[0]))  # fmt: skip
    return F, W


@pytest.mark.parametrize("kw", [{"Nz": 6, "Nx": 1}, {"Nz": 9, "Nx": 1, "window": 2}])
def test_one_pass_push_equals_the_separate_passes(kw):
    b = AnalyticBackend("square", **kw)
    ref = AnalyticBackend("square", **kw)
    p, n = b.params, b.n_active
    rng = np.random.default_rng(5)
    dH = b.cycle / 32
    for _ in range(6):  # episodes from random starts
        H0 = float(rng.integers(0, 32)) * dH
        b.reset(elongation=H0)
        ref.reset(elongation=H0)
        st = ref.state
        for _ in range(60):
            u = _actions(rng, 1, n, 0.6)[0].astype(np.float64)
            torque = np.clip(u[0::2], -1, 1) * b.tau
            mode = np.where(u[1::2] < -1 / 3, 2, np.where(u[1::2] < 1 / 3, 1, 0)).astype(np.int8)
            b.set_controls(torque, mode)
            w0 = b.torque_work()
            F = b.quasi_static_step(dH)
            H_new = b.elongation
            Fr, Wr = _separate_passes(p, M1.M1Scratch(M1.new_memo()), float(st.H[0]), H_new,
                                      st.att[0], st.status[0], st.alpha[0], st.fmod[0],
                                      torque, mode)  # fmt: skip
            st.H[0] = H_new
            assert F == Fr and b.torque_work() - w0 == pytest.approx(Wr, rel=1e-12, abs=1e-300)
            for name in ("att", "status", "alpha", "fmod", "H"):
                np.testing.assert_array_equal(getattr(b.state, name)[0], getattr(st, name)[0])
            if H_new >= 0.99 * b.stroke:
                break


def test_actions_finite_matches_isfinite():
    rng = np.random.default_rng(0)
    a = rng.uniform(-1, 1, (64, 10)).astype(np.float32)
    assert actions_finite(a) and actions_finite(a.astype(np.float64))
    for bad in (np.nan, np.inf, -np.inf):
        for dt in (np.float32, np.float64):
            b = a.astype(dt)
            b[rng.integers(64), rng.integers(10)] = bad
            assert not actions_finite(b)
            assert actions_finite(b) == bool(np.isfinite(b).all())
    big = np.full((3, 3), np.finfo(np.float32).max, np.float32)
    assert actions_finite(big)
