"""The contact law's fast path against its fix-up: ``contact_forces`` (ordinary rows in
line, rare events through ``contact_row``) must give, bit for bit, what ``contact_row``
gives when it evaluates every row (the exact law, every case in place), on scenes where
bonds break, contacts slide, separate and re-form, strong bonds rotate and the cohesion
rule re-bonds modules."""

import numpy as np
from numba import njit

from catomenv.bench.dem import mi_scene, packing
from catomenv.physics import STRONG, WEAK, DEMParams, MaterialTable, Simulation
from catomenv.physics.contact import contact_forces, contact_row
from catomenv.physics.layout import F_BROKEN, F_LIVE, ID_I, ID_J, M_FLAGS, M_KIND


@njit
def every_row_exact(n, ids, meta, state, values, pos, vel, angvel, quat, radius, fc, tc, dt):
    """The reference: contact_row on every row, loads added in row order."""
    fc[:] = 0.0
    tc[:] = 0.0
    fric = 0.0
    frac = 0.0
    nbreak = 0
    for k in range(n):
        f1x, f1y, f1z, t1x, t1y, t1z, t2x, t2y, t2z, fric, frac, nbreak = contact_row(
            k, ids, meta, state, values, pos, vel, angvel, quat, radius, dt, fric, frac, nbreak
        )
        i = ids[k, ID_I]
        j = ids[k, ID_J]
        fc[i, 0] += f1x
        fc[i, 1] += f1y
        fc[i, 2] += f1z
        fc[j, 0] -= f1x
        fc[j, 1] -= f1y
        fc[j, 2] -= f1z
        tc[i, 0] += t1x
        tc[i, 1] += t1y
        tc[i, 2] += t1z
        tc[j, 0] += t2x
        tc[j, 1] += t2y
        tc[j, 2] += t2z
    return fric, frac, nbreak


def _breaking_packing():
    b, mt = packing(5, 4, 4, torque_every=2)
    b.torque[:, 2] *= 2e3
    b.force[:, 0] = np.where(b.dynamic, 1e-6 * np.sin(np.arange(b.n)), 0.0)
    weak = MaterialTable.from_pairs(1, {(0, 0): STRONG}, normal_strength=1e4, shear_strength=1e4)
    return b, weak, {"dt_safety": 0.3, "damping": 0.05}


def _colliding_weak():
    b, _ = packing(4, 4, 3)
    b.vel[:] = np.random.default_rng(1).normal(size=b.vel.shape) * 0.3 * b.dynamic[:, None]
    mt = MaterialTable.from_pairs(1, {(0, 0): WEAK}, normal_strength=1e5, shear_strength=1e5)
    return b, mt, {"dt_safety": 0.5, "damping": 0.0}


def _rolling_mi():
    b, mt = mi_scene(alpha_deg=-20.0)
    b.torque *= 30.0  # rolls over B_0: the index rule re-bonds, the strong rows rotate
    return b, mt, {}


def _compare(scene, nsteps, nchecks, window=20):
    """Every ``nsteps`` steps, ``window`` consecutive steps are compared."""
    b, mt, kw = scene()
    sim = Simulation(b, mt, DEMParams(**kw))
    seen = {"rebonded": 0, "broken": 0, "erased": 0}
    for c in range(nchecks * window):
        sim.step(nsteps if c % window == 0 else 1)
        B, C, P, S, R, p = sim.groups
        args = (B.pos, B.vel, B.angvel, B.quat, B.radius)
        meta0 = C.meta.copy()
        fast = [C.meta.copy(), C.state.copy(), np.empty_like(B.contact_force),
                np.empty_like(B.contact_torque)]  # fmt: skip
        ref = [a.copy() for a in fast]
        out_fast = contact_forces(C.n, C.ids, fast[0], fast[1], P.values, *args, fast[2],
                                  fast[3], p.dt)  # fmt: skip
        out_ref = every_row_exact(C.n, C.ids, ref[0], ref[1], P.values, *args, ref[2], ref[3],
                                  p.dt)  # fmt: skip
        assert out_fast == out_ref
        for a, r in zip(fast, ref):
            assert np.array_equal(a, r)
        live0 = meta0[: C.n, M_FLAGS] & F_LIVE
        live1 = fast[0][: C.n, M_FLAGS] & F_LIVE
        seen["erased"] += int(np.count_nonzero(live0 & ~live1))
        broken0 = meta0[: C.n, M_FLAGS] & F_BROKEN
        broken1 = fast[0][: C.n, M_FLAGS] & F_BROKEN
        seen["broken"] += int(np.count_nonzero(broken1 & ~broken0))
        bonded0 = meta0[: C.n, M_KIND] != 0
        seen["rebonded"] += int(np.count_nonzero(~bonded0 & (fast[0][: C.n, M_KIND] != 0)))
    return seen


def test_fast_path_equals_the_exact_law_on_every_row_bit_for_bit():
    seen = _compare(_breaking_packing, 50, 8)
    # the compared steps saw bonds break, contacts separate and fixed pairs re-bond
    assert min(seen.values()) > 0, seen
    seen = _compare(_colliding_weak, 50, 10)
    assert seen["erased"] > 0, seen
    _compare(_rolling_mi, 500, 4)
    _compare(lambda: packing(4, 4, 3) + ({"dt_safety": 0.3, "damping": 0.3},), 300, 3)
