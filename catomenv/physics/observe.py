"""Observables read between steps: wall reactions, Yade's unbalanced-force ratio, proximity.

Small non-allocating kernels (:data:`catomenv.physics._jit.EXACT`: no reference counting,
exact IEEE arithmetic) that replace numpy expressions building temporaries. On a 7-body
scene a numpy version costs 3-17 us per call, as much as 10-70 DEM steps; these cost
well under a microsecond, which matters to the quasi-static drivers that read the wall
force every 100 steps (:mod:`catomenv.measure.quasistatic`). Sums run in index order, so
results are deterministic; they differ from numpy's pairwise sums at rounding level only.
"""

from __future__ import annotations

import math

from numba import njit

from ._jit import EXACT
from .layout import F_LIVE, ID_CLS, M_FLAGS, M_KIND, PT_MU, ST_FN, ST_FS, ST_N
from .state import STRONG, WEAK

_WEAK, _STRONG = int(WEAK), int(STRONG)


@njit(**EXACT)
def group_reaction_z(fc, group, dynamic, g):
    """Vertical component (N) of the summed contact force on the kinematic bodies of group g
    (the force the scene exerts on a wall made of them)."""
    s = 0.0
    for b in range(fc.shape[0]):
        if group[b] == g and not dynamic[b]:
            s += fc[b, 2]
    return s


@njit(**EXACT)
def unbalanced_ratio(fc, force, dynamic, C):
    """Yade's unbalancedForce (-): mean over dynamic bodies of |F_contact + F_ext| divided
    by the mean over live contacts of |Fn n + Fs|; 0 when both vanish, inf when only the
    residual does not (Yade's ``Shop::unbalancedForce``)."""
    num = 0.0
    nd = 0
    for b in range(fc.shape[0]):
        if dynamic[b]:
            x = fc[b, 0] + force[b, 0]
            y = fc[b, 1] + force[b, 1]
            z = fc[b, 2] + force[b, 2]
            num += math.sqrt(x * x + y * y + z * z)
            nd += 1
    den = 0.0
    nl = 0
    for k in range(C.n):
        if C.meta[k, M_FLAGS] & F_LIVE:
            st = C.state
            fn = st[k, ST_FN]
            x = fn * st[k, ST_N] + st[k, ST_FS]
            y = fn * st[k, ST_N + 1] + st[k, ST_FS + 1]
            z = fn * st[k, ST_N + 2] + st[k, ST_FS + 2]
            den += math.sqrt(x * x + y * y + z * z)
            nl += 1
    mnum = num / nd if nd > 0 else 0.0
    mden = den / nl if nl > 0 else 0.0
    if mden == 0.0:
        return 0.0 if mnum == 0.0 else math.inf
    return mnum / mden


@njit(**EXACT)
def any_within(pos, a_ids, b_ids, skip, d):
    """True if some pair (a_ids[k], b_ids[k]) with skip[k] False has centres closer than
    d (m)."""
    d2 = d * d
    for k in range(a_ids.shape[0]):
        if skip[k]:
            continue
        i = a_ids[k]
        j = b_ids[k]
        x = pos[i, 0] - pos[j, 0]
        y = pos[i, 1] - pos[j, 1]
        z = pos[i, 2] - pos[j, 2]
        if x * x + y * y + z * z < d2:
            return True
    return False


@njit(**EXACT)
def bond_may_break(C, values, weak, strong, rtol):
    """True if some live bond may be loaded beyond its strength (N): WEAK bonds ``weak``,
    STRONG ones ``strong`` (inf: never), in tension (-Fn > S) or shear (|Fs| > S + mu Fn,
    mu of the pair class) -- the criteria of :meth:`Simulation.break_overloaded_bonds`,
    the shear one with |Fs| enlarged by the relative ``rtol`` (its sum of squares may round
    differently from NumPy's): False means no bond breaks there."""
    for k in range(C.n):
        if (C.meta[k, M_FLAGS] & F_LIVE) == 0:
            continue
        kind = C.meta[k, M_KIND]
        if kind == _WEAK:
            S = weak
        elif kind == _STRONG:
            S = strong
        else:
            continue
        if not S < math.inf:
            continue
        st = C.state
        fn = st[k, ST_FN]
        if -fn > S:
            return True
        x, y, z = st[k, ST_FS], st[k, ST_FS + 1], st[k, ST_FS + 2]
        limit = S + fn * values[C.ids[k, ID_CLS], PT_MU]
        if math.sqrt(x * x + y * y + z * z) * (1.0 + rtol) >= limit:
            return True
    return False
