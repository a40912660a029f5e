"""Contact detection in O(N): a uniform cell grid feeding a Verlet list with a skin.

The Verlet list holds every pair closer than ``r_i + r_j + skin``; it is the contact
array itself (one row per candidate pair, sorted by (i, j)). A rebuild merges the new
candidates with the old rows so that the state of live interactions (shear force, bond,
initial rotations, broken flag) survives; live rows that fell out of range are kept,
never dropped. Rebuilds are triggered by the integrator when some body moved more than
skin/2 since the last build (see :func:`catomenv.physics.integrate.integrate`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .contact import pair_stiffness
from .layout import (
    CF_ADHN,
    CF_ADHS,
    CF_IKN,
    CF_IKR,
    CF_IKS,
    CF_IKTW,
    CF_IRS,
    CF_KN,
    CF_KR,
    CF_KS,
    CF_KTW,
    CF_MU,
    CF_Q0,
    CI_ACT,
    CI_FLAGS,
    CI_I,
    CI_J,
    CI_KIND,
    CI_PAIRKIND,
    F_LIVE,
    NCF,
    NCI,
)
from .state import ACTIVE, NO_BOND

_ACTIVE = int(ACTIVE)
_NO_BOND = int(NO_BOND)


@njit(cache=True, error_model="numpy")
def grid_cells(pos, cell_size, n_max_cells):
    """Cell index of each body on a dense grid of cubic cells (size >= cell_size, m).

    The cell size is enlarged until the grid has at most n_max_cells cells, so memory
    stays O(N). Returns (cell_of_body, dims (3,), cell size).
    """
    n = pos.shape[0]
    lo = np.empty(3)
    hi = np.empty(3)
    for c in range(3):
        lo[c] = pos[0, c]
        hi[c] = pos[0, c]
    for b in range(n):
        for c in range(3):
            lo[c] = min(lo[c], pos[b, c])
            hi[c] = max(hi[c], pos[b, c])
    h = cell_size
    dims = np.empty(3, dtype=np.int64)
    while True:
        total = 1.0
        for c in range(3):
            dims[c] = int(math.floor((hi[c] - lo[c]) / h)) + 1
            total *= dims[c]
        if total <= n_max_cells:
            break
        h *= max(1.01, (total / n_max_cells) ** (1.0 / 3.0))
    cell = np.empty(n, dtype=np.int64)
    for b in range(n):
        ix = min(int((pos[b, 0] - lo[0]) / h), dims[0] - 1)
        iy = min(int((pos[b, 1] - lo[1]) / h), dims[1] - 1)
        iz = min(int((pos[b, 2] - lo[2]) / h), dims[2] - 1)
        cell[b] = (ix * dims[1] + iy) * dims[2] + iz
    return cell, dims, h


@njit(cache=True, error_model="numpy")
def candidate_pairs(pos, radius, skin):
    """All pairs i < j with |x_j - x_i| < r_i + r_j + skin (m), sorted by (i, j).

    Counting sort of bodies into grid cells, then each body scans the 27 neighbouring
    cells: O(N) for a packing of bounded density. Returns (pi, pj, count).
    """
    n = pos.shape[0]
    rmax = 0.0
    for b in range(n):
        rmax = max(rmax, radius[b])
    cell, dims, h = grid_cells(pos, 2.0 * rmax + skin, 8 * n + 64)
    ncell = dims[0] * dims[1] * dims[2]
    start = np.zeros(ncell + 1, dtype=np.int64)
    for b in range(n):
        start[cell[b] + 1] += 1
    for c in range(ncell):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    order = np.empty(n, dtype=np.int64)
    for b in range(n):
        order[fill[cell[b]]] = b
        fill[cell[b]] += 1
    cap = max(16, 8 * n)
    pi = np.empty(cap, dtype=np.int64)
    pj = np.empty(cap, dtype=np.int64)
    cnt = 0
    buf = np.empty(n, dtype=np.int64)
    d01 = dims[1] * dims[2]
    for i in range(n):
        ci = cell[i]
        ix = ci // d01
        iy = (ci // dims[2]) % dims[1]
        iz = ci % dims[2]
        nb = 0
        for ax in range(max(ix - 1, 0), min(ix + 2, dims[0])):
            for ay in range(max(iy - 1, 0), min(iy + 2, dims[1])):
                for az in range(max(iz - 1, 0), min(iz + 2, dims[2])):
                    c = (ax * dims[1] + ay) * dims[2] + az
                    for s in range(start[c], start[c + 1]):
                        j = order[s]
                        if j <= i:
                            continue
                        dx = pos[j, 0] - pos[i, 0]
                        dy = pos[j, 1] - pos[i, 1]
                        dz = pos[j, 2] - pos[i, 2]
                        cut = radius[i] + radius[j] + skin
                        if dx * dx + dy * dy + dz * dz < cut * cut:
                            buf[nb] = j
                            nb += 1
        # insertion sort of the (few) partners of i
        for a in range(1, nb):
            v = buf[a]
            b = a - 1
            while b >= 0 and buf[b] > v:
                buf[b + 1] = buf[b]
                b -= 1
            buf[b + 1] = v
        if cnt + nb > cap:
            cap = max(2 * cap, cnt + nb)
            pi2 = np.empty(cap, dtype=np.int64)
            pj2 = np.empty(cap, dtype=np.int64)
            pi2[:cnt] = pi[:cnt]
            pj2[:cnt] = pj[:cnt]
            pi = pi2
            pj = pj2
        for a in range(nb):
            pi[cnt] = i
            pj[cnt] = buf[a]
            cnt += 1
    return pi, pj, cnt


@njit(cache=True, error_model="numpy")
def init_pair_row(
    k,
    i,
    j,
    CI,
    CF,
    role,
    material,
    radius,
    young,
    ks_ratio,
    friction,
    bond_tab,
    cn_tab,
    cs_tab,
    alpha_kr,
    alpha_ktw,
):
    """Fill a fresh row: ids, pair bond kind from the MaterialTable, stiffnesses
    (:func:`pair_stiffness`) and the adhesions Cn min(R1,R2)^2, Cs min(R1,R2)^2 (N)."""
    CI[k, CI_I] = i
    CI[k, CI_J] = j
    CI[k, CI_FLAGS] = 0
    CI[k, CI_KIND] = _NO_BOND
    ma = material[i]
    mb = material[j]
    CI[k, CI_PAIRKIND] = bond_tab[ma, mb]
    CI[k, CI_ACT] = 1 if (role[i] == _ACTIVE or role[j] == _ACTIVE) else 0
    for c in range(NCF):
        CF[k, c] = 0.0
    CF[k, CF_Q0] = 1.0
    kn, ks, kr, ktw, mu = pair_stiffness(
        radius[i],
        young[i],
        ks_ratio[i],
        friction[i],
        radius[j],
        young[j],
        ks_ratio[j],
        friction[j],
        alpha_kr,
        alpha_ktw,
    )
    CF[k, CF_KN] = kn
    CF[k, CF_KS] = ks
    CF[k, CF_KR] = kr
    CF[k, CF_KTW] = ktw
    CF[k, CF_MU] = mu
    CF[k, CF_IKN] = 1.0 / kn if kn > 0.0 else 0.0
    CF[k, CF_IKS] = 1.0 / ks if ks > 0.0 else 0.0
    CF[k, CF_IKR] = 1.0 / kr if kr > 0.0 else 0.0
    CF[k, CF_IKTW] = 1.0 / ktw if ktw > 0.0 else 0.0
    CF[k, CF_IRS] = 1.0 / (radius[i] + radius[j])
    rmin2 = min(radius[i], radius[j]) ** 2
    CF[k, CF_ADHN] = cn_tab[ma, mb] * rmin2
    CF[k, CF_ADHS] = cs_tab[ma, mb] * rmin2


@njit(cache=True, error_model="numpy")
def drop_kinematic_pairs(pi, pj, cnt, dynamic, role):
    """Remove (in place, order kept) the pairs whose two bodies are kinematic and FIXED;
    returns the new count (DEMParams.skip_kinematic_pairs). Pairs with an ACTIVE body are
    kept: they count for the highest-neighbour-index rule of Sec. 3.3."""
    m = 0
    for a in range(cnt):
        i = pi[a]
        j = pj[a]
        if not (dynamic[i] or dynamic[j]) and role[i] != _ACTIVE and role[j] != _ACTIVE:
            continue
        pi[m] = i
        pj[m] = j
        m += 1
    return m


@njit(cache=True, error_model="numpy")
def rebuild(
    pos,
    radius,
    skin,
    CI_old,
    CF_old,
    nc_old,
    role,
    material,
    young,
    ks_ratio,
    friction,
    bond_tab,
    cn_tab,
    cs_tab,
    alpha_kr,
    alpha_ktw,
    min_capacity,
    dynamic,
    skip_kinematic,
):
    """New contact arrays from the candidate pairs merged with the old rows.

    Both lists are sorted by (i, j); a pair present in both keeps its old row; old LIVE
    rows absent from the candidates are kept too. With ``skip_kinematic``, candidate pairs
    of two kinematic FIXED bodies get no row (:func:`drop_kinematic_pairs`). Returns (CI,
    CF, n_contacts, act, n_act) where ``act`` lists the rows with an active body (for the
    index rule).
    """
    n = pos.shape[0]
    pi, pj, cnt = candidate_pairs(pos, radius, skin)
    if skip_kinematic:
        cnt = drop_kinematic_pairs(pi, pj, cnt, dynamic, role)
    # count the merged size
    total = 0
    a = 0
    b = 0
    while a < cnt or b < nc_old:
        ka = pi[a] * n + pj[a] if a < cnt else 1 << 62
        kb = CI_old[b, CI_I] * n + CI_old[b, CI_J] if b < nc_old else 1 << 62
        if ka == kb:
            total += 1
            a += 1
            b += 1
        elif ka < kb:
            total += 1
            a += 1
        else:
            if CI_old[b, CI_FLAGS] & F_LIVE:
                total += 1
            b += 1
    cap = max(total, min_capacity, 1)
    CI = np.zeros((cap, NCI), dtype=np.int64)
    CF = np.zeros((cap, NCF), dtype=np.float64)
    k = 0
    a = 0
    b = 0
    while a < cnt or b < nc_old:
        ka = pi[a] * n + pj[a] if a < cnt else 1 << 62
        kb = CI_old[b, CI_I] * n + CI_old[b, CI_J] if b < nc_old else 1 << 62
        if ka == kb or (ka > kb and CI_old[b, CI_FLAGS] & F_LIVE):
            CI[k, :] = CI_old[b, :]
            CF[k, :] = CF_old[b, :]
            k += 1
            b += 1
            if ka == kb:
                a += 1
        elif ka < kb:
            init_pair_row(
                k,
                pi[a],
                pj[a],
                CI,
                CF,
                role,
                material,
                radius,
                young,
                ks_ratio,
                friction,
                bond_tab,
                cn_tab,
                cs_tab,
                alpha_kr,
                alpha_ktw,
            )
            k += 1
            a += 1
        else:
            b += 1
    n_act = 0
    for c in range(k):
        if CI[c, CI_ACT]:
            n_act += 1
    act = np.empty(max(n_act, 1), dtype=np.int64)
    n_act = 0
    for c in range(k):
        if CI[c, CI_ACT]:
            act[n_act] = c
            n_act += 1
    return CI, CF, k, act, n_act
