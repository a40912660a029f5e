"""The fast paths of the analytic backend give the same numbers as the plain ones.

* the chunked parallel env step (many copies) equals the serial one bit for bit;
* the memo of m1_alpha / m1_unit_force returns exactly the functions' values;
* the exponent-bit finiteness check of the vector env equals ``np.isfinite``.
"""

import numpy as np
import pytest

from catomenv import analytic as an
from catomenv.fidelity import analytic_backend as ab


def _pair(scene, kw, n_envs=300, nch=3):
    ser = ab.AnalyticBackend(scene, n_envs=n_envs, **kw)
    par = ab.AnalyticBackend(scene, n_envs=n_envs, **kw)
    # force the paths: serial kernel vs nch chunks (prange; serial too on one thread)
    ser._nch = 1
    par._nch = nch
    par._scratch2 = tuple(
        np.ascontiguousarray(np.broadcast_to(x, (nch,) + x.shape)).copy() for x in par._scratch1
    )
    return ser, par


@pytest.mark.parametrize("scene,kw", [("square", {"Nz": 6, "Nx": 2}), ("pump", {"Nz": 5})])
@pytest.mark.parametrize("task", ["push", "lift"])
def test_parallel_chunks_equal_serial_bit_for_bit(scene, kw, task):
    ser, par = _pair(scene, kw)
    N = ser.n_envs
    rng = np.random.default_rng(3)
    H0 = np.minimum(rng.integers(0, 32, N) * ser.cycle / 32, 0.999 * ser.stroke)
    for b in (ser, par):
        b.configure_task(task, ser.cycle / 32, 0.4 * b.n_active * b.tau / b.r, 0.1, 200, 8)
        b.reset_copies(np.ones(N, bool), H0)
    np.testing.assert_array_equal(ser.obs, par.obs)
    for _ in range(60):
        a = rng.uniform(-1.2, 1.2, (N, 2 * ser.n_active)).astype(np.float32)
        a[:, 1::2] = np.where(rng.random((N, ser.n_active)) < 0.7, 1.0, a[:, 1::2])
        for b in (ser, par):
            b.env_step(a)
        for name in ("obs", "rew", "force", "work", "H", "term", "trunc", "moved", "status"):
            np.testing.assert_array_equal(getattr(ser, name), getattr(par, name), err_msg=name)
        done = ser.term | ser.trunc
        if done.any():
            for b in (ser, par):
                b.reset_copies(done, np.zeros(N))


def test_index_rule_at_full_torque_is_eq1_with_the_memo():
    # all modules +tau, index rule: the kernel's total force is Eq. (1) (memo on)
    b = ab.AnalyticBackend("square", n_envs=4, Nz=8, Nx=2, mu=0.2)
    dH = b.cycle / 32
    b.configure_task("push", dH, 0.0, 0.0, 400, 400)
    b.reset_copies(np.ones(4, bool), np.zeros(4))
    act = np.ones((4, 2 * b.n_active), np.float32)
    for k in range(1, 40):
        b.env_step(act)
        ref = an.square_force(k * dH, b.r, b.tau, 8, 2, 0.2, 1, 1)
        np.testing.assert_allclose(b.force, ref, rtol=1e-12)
    assert np.isfinite(b._memo[0]).sum() > 0  # the memo was used


def test_memo_hits_return_the_functions_values():
    r, mu = 65e-6, 0.2
    memo = ab.new_memo()
    assert np.isnan(memo[0]).all() and np.isnan(memo[2]).all()
    h = np.linspace(-0.9 * r, 0.9 * r, 7)
    a = np.zeros(7, np.int64)
    st = np.zeros(7, np.int8)
    tq = np.full(7, 16e-12)
    f = np.zeros(7)
    tot1 = ab.m1_forces(0.0, a, st, tq, r, 16e-12, mu, 20.0, f, memo)  # all h = 0
    g0 = ab.m1_unit_force(0.0, r, mu)
    assert tot1 == pytest.approx(7 * 16e-12 / r * g0, rel=1e-15)
    for x in h:
        f1 = np.zeros(1)
        args = (np.zeros(1, np.int64), np.zeros(1, np.int8), tq[:1], r, 16e-12, mu, 20.0)
        v1 = ab.m1_forces(x, *args, f1, memo)  # miss
        v2 = ab.m1_forces(x, *args, f1, memo)  # hit
        assert v1 == v2 == 16e-12 / r * ab.m1_unit_force(x, r, mu)


def test_actions_finite_matches_isfinite():
    rng = np.random.default_rng(0)
    a = rng.uniform(-1, 1, (64, 10)).astype(np.float32)
    assert ab.actions_finite(a) and ab.actions_finite(a.astype(np.float64))
    for bad in (np.nan, np.inf, -np.inf):
        for dt in (np.float32, np.float64):
            b = a.astype(dt)
            b[rng.integers(64), rng.integers(10)] = bad
            assert not ab.actions_finite(b)
            assert ab.actions_finite(b) == bool(np.isfinite(b).all())
    big = np.full((3, 3), np.finfo(np.float32).max, np.float32)
    assert ab.actions_finite(big)


@pytest.mark.parametrize("kw", [{"Nz": 6, "Nx": 2}, {"Nz": 9, "Nx": 1, "window": 2}])
def test_fused_push_path_equals_the_separate_passes(kw):
    fused = ab.AnalyticBackend("square", n_envs=16, **kw)
    ref = ab.AnalyticBackend("square", n_envs=16, **kw)
    rng = np.random.default_rng(5)
    H0 = np.minimum(rng.integers(0, 32, 16) * fused.cycle / 32, 0.999 * fused.stroke)
    for b in (fused, ref):
        b.configure_task("push", b.cycle / 32, 0.0, 0.1, 200, 8)
        b.reset_copies(np.ones(16, bool), H0)
    ref.task = ab.TASK_PUSH_REFERENCE
    assert fused.task == ab.TASK_PUSH
    for _ in range(80):
        a = rng.uniform(-1.2, 1.2, (16, 2 * fused.n_active)).astype(np.float32)
        a[:, 1::2] = np.where(rng.random((16, fused.n_active)) < 0.6, 1.0, a[:, 1::2])
        fused.env_step(a)
        ref.env_step(a)
        for name in ("obs", "rew", "force", "work", "H", "term", "status", "alpha", "att"):
            np.testing.assert_array_equal(getattr(fused, name), getattr(ref, name), err_msg=name)
        done = ref.term | ref.trunc
        if done.any():
            for b in (fused, ref):
                b.reset_copies(done, np.zeros(16))
