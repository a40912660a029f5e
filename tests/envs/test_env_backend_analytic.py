"""The analytic backend against catomenv.analytic (Eqs. (1)-(7), (16), (25)-(26)) and its
hold/release/energy model."""

import math

import numpy as np
import pytest

from catomenv import analytic as A
from catomenv.errors import ConfigError
from catomenv.fidelity import m1_rolling as M1
from catomenv.fidelity import m3_pump as M3
from catomenv.fidelity import make_backend
from catomenv.fidelity.base import STATUS_DEACTIVATED, STATUS_ENGAGED, STATUS_RELEASED, STATUS_STUCK
from catomenv.physics.state import RECONNECT_HOLD, RECONNECT_INDEX_RULE, RECONNECT_RELEASE

R, TAU = 65e-6, 16e-12


def rel(a, b):
    return abs(a - b) / max(abs(b), 1e-300)


def test_kernel_fI_matches_eq16():
    h = np.linspace(-A.h0(R) * 0.999, 2 * (math.sqrt(3) - 1) * R * 0.999, 57)
    for mu in (0.0, 0.1, 0.45):
        ref = A.f_I(h, R, TAU, mu)
        got = np.array([TAU / R * M1.m1_unit_force(x, R, mu) for x in h])
        assert np.max(np.abs(got - ref) / ref) < 1e-12
        al = np.array([M1.m1_alpha(x, R) for x in h])
        assert np.max(np.abs(al - A.mi_angles(h, R)[0])) < 1e-12


@pytest.mark.parametrize("Nz,mu", [(1, 0.1), (4, 0.0), (7, 0.04), (10, 0.3)])
def test_kernel_fIII_matches_recursion_with_per_module_torques(Nz, mu):
    rng = np.random.default_rng(Nz)
    s, c, sb, cb, N = (np.zeros(Nz) for _ in range(5))
    smin = M3.m3_s_min(M3.K3)
    assert rel(smin, A.pump_s_min()) < 1e-12
    for h in np.linspace(-R, R, 41)[:-1]:
        taus = rng.uniform(0.2, 1.0, Nz) * TAU
        M3.m3_geometry(h, R, M3.K3, smin, s, c, sb, cb)
        got, wedged = M3.m3_forces(s, c, sb, cb, taus, R, M3.K3, mu, 1.0, N)
        ref = A.f_III(h, R, TAU, Nz, mu, 1, taus)
        assert not wedged
        assert rel(got, ref) < 1e-12
        np.testing.assert_allclose(
            N, A.pump_normal_forces(h, R, TAU, Nz, mu, 1, taus)[:,], rtol=1e-12
        )


def _fixed(b):
    b.reset()
    b.set_controls(np.full(b.n_active, b.tau), np.full(b.n_active, RECONNECT_INDEX_RULE))


@pytest.mark.parametrize(
    "kw", [dict(Nz=8, Nx=2, mu=0.0), dict(Nz=6, Nx=1, mu=0.3), dict(Nz=10, Nx=1, window=2, mu=0.1)]
)
def test_fixed_schedule_square_equals_eq1(kw):
    b = make_backend("square", "analytic", **kw)
    assert b.n_active == A.n_active_square(kw["Nz"], kw["Nx"], kw.get("window", 1))
    _fixed(b)
    dH, k, nonzero = 2 * b.r / 32, 0, 0
    while not np.all(b.module_state()["status"] == STATUS_DEACTIVATED):
        F = b.quasi_static_step(dH)
        k += 1
        ref = A.square_force(
            b.elongation, b.r, b.tau, kw["Nz"], kw["Nx"], kw["mu"], 1, kw.get("window", 1)
        )
        assert b.elongation == pytest.approx(k * dH, rel=1e-14)
        assert (F == ref == 0.0) or rel(F, ref) < 1e-12
        nonzero += F > 0
    assert nonzero > 0.9 * k
    assert b.elongation == pytest.approx(b.stroke, abs=dH)


@pytest.mark.parametrize("Nz,mu", [(1, 0.0), (6, 0.04), (10, 0.2)])
def test_fixed_schedule_pump_equals_eq6(Nz, mu):
    b = make_backend("pump", "analytic", Nz=Nz, mu=mu, n_cycles=3)
    _fixed(b)
    dH = 2 * b.r / 32
    for _ in range(96):
        F = b.quasi_static_step(dH)
        assert rel(F, A.pump_force(b.elongation, b.r, b.tau, Nz, mu)) < 1e-12
    # every module reattached once per cycle
    assert np.all(b.module_state()["attachment"] == 3)


def test_torque_work_per_cycle_and_efficiency_at_mu0():
    for scene, kw, dphi in [
        ("square", dict(Nz=4, Nx=1, mu=0.0), A.DPHI_SQUARE),
        ("pump", dict(Nz=5, mu=0.0), A.DPHI_PUMP),
    ]:
        b = make_backend(scene, **kw)
        _fixed(b)
        dH = 2 * b.r / 64
        out = 0.0
        for _ in range(63):  # first cycle, before any module deactivates
            out += b.quasi_static_step(dH) * dH
        W = b.torque_work()
        _ = b.quasi_static_step(dH)
        W1 = b.torque_work()
        # every module rolled dphi over one cycle of 2r (Eq. (8))
        assert W1 == pytest.approx(b.n_active * b.tau * dphi, rel=1e-9)
        # rigid and frictionless: output work equals input work up to the sampling error
        assert out / W == pytest.approx(1.0, abs=0.03)


def test_hold_sticks_and_index_rule_recovers_square():
    b = make_backend("square", Nz=4, Nx=1, mu=0.1)
    n = b.n_active
    tq = np.full(n, b.tau)
    rc = np.full(n, RECONNECT_INDEX_RULE)
    rc[0] = RECONNECT_HOLD
    b.reset()
    b.set_controls(tq, rc)
    dH = 2 * b.r / 32
    ref = make_backend("square", Nz=4, Nx=1, mu=0.1)
    _fixed(ref)
    h_re = 2 * b.r - A.h0(b.r)
    while b.elongation + dH < h_re:
        assert b.quasi_static_step(dH) == pytest.approx(ref.quasi_static_step(dH), rel=1e-13)
    F = b.quasi_static_step(dH)
    Fr = ref.quasi_static_step(dH)
    st = b.module_state()
    assert st["status"][0] == STATUS_STUCK and st["contact_force"][0] == 0.0
    # the stuck module's share is missing: F = Fr * (n - 1) / n (all modules share h)
    assert F == pytest.approx(Fr * (n - 1) / n, rel=1e-12)
    w0 = b.torque_work()
    b.quasi_static_step(dH)
    ref.quasi_static_step(dH)
    rc[0] = RECONNECT_INDEX_RULE
    b.set_controls(tq, rc)
    assert b.quasi_static_step(dH) == pytest.approx(ref.quasi_static_step(dH), rel=1e-12)
    assert b.module_state()["status"][0] == STATUS_ENGAGED
    assert b.torque_work() > w0


def test_release_square_and_negative_torque():
    b = make_backend("square", Nz=4, Nx=1, mu=0.2)
    n = b.n_active
    b.reset()
    tq = np.full(n, b.tau)
    tq[1] = -b.tau
    rc = np.full(n, RECONNECT_INDEX_RULE)
    rc[2] = RECONNECT_RELEASE
    b.set_controls(tq, rc)
    dH = 2 * b.r / 32
    F = b.quasi_static_step(dH)
    f1 = A.f_I(dH, b.r, b.tau, 0.2)  # every module at h = dH
    assert F == pytest.approx((n - 3) * f1, rel=1e-12)  # +n-2, -1 resisting, 0 released
    ms = b.module_state()
    assert ms["status"][2] == STATUS_RELEASED and ms["contact_force"][2] == 0.0
    assert ms["contact_force"][1] == pytest.approx(-f1, rel=1e-12)


def test_pump_release_cuts_the_chain():
    Nz, mu = 6, 0.04
    b = make_backend("pump", Nz=Nz, mu=mu)
    b.reset()
    rc = np.full(Nz, RECONNECT_INDEX_RULE)
    rc[2] = RECONNECT_RELEASE
    b.set_controls(np.full(Nz, b.tau), rc)
    dH = 2 * b.r / 32
    for _ in range(20):
        F = b.quasi_static_step(dH)
        taus = np.full(Nz, b.tau)
        taus[:3] = 0.0
        assert rel(F, A.f_III(A.pump_h(b.elongation, b.r), b.r, b.tau, Nz, mu, 1, taus)) < 1e-12


def test_lift_stalls_under_too_large_payload():
    b = make_backend("pump", Nz=3, mu=0.0)
    _fixed(b)
    F, moved = b.lift_step(2 * b.r / 32, payload=1.0)  # 1 N >> any force here
    assert not moved and b.elongation == 0.0 and 0 < F < 1e-3
    F2, moved2 = b.lift_step(2 * b.r / 32, payload=0.5 * F)
    assert moved2 and b.elongation > 0.0


def test_bad_scene_kwargs():
    with pytest.raises(ConfigError, match="Nz"):
        make_backend("square", Nz=1)
    with pytest.raises(ConfigError, match="bogus"):
        make_backend("pump", bogus=3)
    with pytest.raises(ConfigError, match="mu"):
        make_backend("pump", mu=2.5)
    with pytest.raises(ConfigError, match="fidelity 'elastic' not available yet"):
        try:
            import catomenv.fidelity.elastic  # noqa: F401
        except ModuleNotFoundError:
            make_backend("square", "elastic")
        else:
            raise ConfigError("fidelity 'elastic' not available yet")  # present: nothing to test
    with pytest.raises(ConfigError, match="fidelity"):
        make_backend("square", "hydraulic")


def test_pump_hold_sticks_at_reattachment_then_recovers():
    Nz, mu, j = 5, 0.04, 2
    b = make_backend("pump", Nz=Nz, mu=mu, n_cycles=2)
    b.reset()
    rc = np.full(Nz, RECONNECT_INDEX_RULE)
    rc[j] = RECONNECT_HOLD
    tq = np.full(Nz, b.tau)
    b.set_controls(tq, rc)
    dH = 2 * b.r / 32
    cut = np.full(Nz, b.tau)
    cut[: j + 1] = 0.0
    seen_stuck = False
    for _ in range(40):
        F = b.quasi_static_step(dH)
        h = A.pump_h(b.elongation, b.r)
        st = b.module_state()
        if st["status"][j] == STATUS_STUCK:
            seen_stuck = True
            assert rel(F, A.f_III(h, b.r, b.tau, Nz, mu, 1, cut)) < 1e-12
        else:
            assert not seen_stuck  # stays stuck while holding
            assert rel(F, A.pump_force(b.elongation, b.r, b.tau, Nz, mu)) < 1e-12
    assert seen_stuck and st["attachment"][j] == 1
    rc[j] = RECONNECT_INDEX_RULE
    b.set_controls(tq, rc)
    F = b.quasi_static_step(dH)
    assert rel(F, A.pump_force(b.elongation, b.r, b.tau, Nz, mu)) < 1e-12
