"""Per-body stress tensors as Yade's ``bodyStressTensors`` (Shop::getStressLWForEachBody)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .layout import F_LIVE, ID_I, ID_J, M_FLAGS, ST_FN, ST_FS, ST_N, ST_UN


@njit(cache=True, error_model="numpy")
def body_stress(radius, C):
    """sigma_b = (1/V_b) sum_c f_c (x) l_c, Pa, V_b = 4/3 pi r_b^3.

    f_c is the contact force on body b and l_c the branch vector from its centre to the
    contact point, (R1 - un/2) n for body 1 and -(R2 - un/2) n for body 2. Compression is
    negative (Yade's sign). Moments do not contribute (as in Yade). A body of radius 0 (a
    module taken out of the mechanics, :meth:`catomenv.measure.quasistatic.QuasiStaticDriver.
    check_deactivation`) carries no force and gets sigma = 0.
    """
    n = radius.shape[0]
    s = np.zeros((n, 3, 3))
    f = np.empty(3)
    nv = np.empty(3)
    st = C.state
    for k in range(C.n):
        if C.meta[k, M_FLAGS] & F_LIVE == 0:
            continue
        i = C.ids[k, ID_I]
        j = C.ids[k, ID_J]
        un = st[k, ST_UN]
        for p in range(3):
            nv[p] = st[k, ST_N + p]  # normal of the last force evaluation
            f[p] = st[k, ST_FN] * nv[p] + st[k, ST_FS + p]  # force on body 2
        a1 = radius[i] - 0.5 * un
        a2 = radius[j] - 0.5 * un
        for p in range(3):
            for q in range(3):
                # body 1: (-f) (x) (a1 n); body 2: f (x) (-a2 n)
                s[i, p, q] -= a1 * f[p] * nv[q]
                s[j, p, q] -= a2 * f[p] * nv[q]
    for b in range(n):
        v = 4.0 / 3.0 * math.pi * radius[b] ** 3
        if v == 0.0:
            continue
        for p in range(3):
            for q in range(3):
                s[b, p, q] /= v
    return s
