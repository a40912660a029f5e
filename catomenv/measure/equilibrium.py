"""Is the measured wall force the only equilibrium of the final contact set? (uniqueness)

With friction a static state need not be unique: where a body touches more supports than
its equilibrium needs (the straight pump column, whose modules also touch the opposite
wall; a module pinched in its window), self-equilibrated contact forces can be added, and
inside the friction cones they change the force on the wall without any motion. Which of
those equilibria the DEM ends in is then set by the loading path, not by the mechanism.

:func:`equilibrium_range` writes the equilibrium of the final state as a rigid-body
problem, with the frames held (kinematic or fixed: only the dynamic *active* modules are
free bodies, each with its torque) and the contact set and geometry of the DEM state:

* a weak bond carries any force (3 unknowns), a strong bond any force and moment (6);
* a frictional contact at the Coulomb limit (mobilisation >= 1 - ``SLIDING_TOL``) slides:
  its force keeps the measured direction ``n + Fs/Fn`` and only its size varies (>= 0);
* a sticking contact carries ``Fn n + Ft`` with ``|Ft| <= mu Fn`` (3 unknowns).

``A x = b`` collects the six equations of each free body (blocked DOFs dropped). The wall
force ``W = w . x`` is unique iff ``w`` is orthogonal to the null space of ``A``. If it
is not, the DEM's own contact forces ``x*`` are moved along the null direction that
changes W fastest, as far as every contact stays admissible (a ratio test); the range of
W met on the way is a lower bound of the range of equilibria (``lo_N, hi_N``, N; inf if
that direction is unbounded, as for a prestress that friction carries at any size).

Units SI. The frames' elasticity is not in this problem: without friction it makes the
self-stress unique (the elastic energy has one minimum), so a group of modules whose
contacts are all frictionless is not counted; with friction an elastic squeeze that
selects one equilibrium is seen as a range here, and the measurement's refinement then
tells whether the program reaches a limit (:mod:`catomenv.measure.adaptive`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..defaults import DIAGNOSTICS
from ..physics.state import (
    ACTIVE,
    BLOCK_RX,
    BLOCK_RY,
    BLOCK_RZ,
    BLOCK_X,
    BLOCK_Y,
    BLOCK_Z,
    NO_BOND,
    STRONG,
    WEAK,
)

#: a frictional contact with |Fs|/(mu Fn) >= 1 - SLIDING_TOL is treated as sliding;
#: relative singular-value threshold of the null space of the (scaled) equilibrium matrix;
#: |N^T w| / |w| below UNIQUE_RTOL: the wall force does not depend on the null space
#: (:data:`catomenv.defaults.DIAGNOSTICS`)
SLIDING_TOL = DIAGNOSTICS["sliding_tol"].default
RANK_RTOL = DIAGNOSTICS["rank_rtol"].default
UNIQUE_RTOL = DIAGNOSTICS["unique_rtol"].default

_BLOCK_BITS = (BLOCK_X, BLOCK_Y, BLOCK_Z, BLOCK_RX, BLOCK_RY, BLOCK_RZ)


@dataclass
class EquilibriumRange:
    """Range of wall forces (N) in equilibrium with the final contact set.

    ``unique``: W does not depend on the self-equilibrated contact forces; ``lo_N``/``hi_N``
    the range met along the steepest admissible null direction (both = ``W_N`` if
    unique, +-inf if unbounded); ``n_free`` the number of independent self-equilibrated
    force systems that change W (0 if unique); ``n_bodies``/``n_unknowns``/``rank`` the
    size of the problem.
    """

    W_N: float
    lo_N: float
    hi_N: float
    unique: bool
    n_free: int
    n_bodies: int
    n_unknowns: int
    rank: int

    @property
    def width_N(self) -> float:
        """hi - lo, N (0 if unique)."""
        return self.hi_N - self.lo_N


def _cross_matrix(a: np.ndarray) -> np.ndarray:
    """(k, 3, 3): [a]_x with [a]_x v = a x v."""
    z = np.zeros(a.shape[0])
    return np.stack(
        [
            np.stack([z, -a[:, 2], a[:, 1]], axis=1),
            np.stack([a[:, 2], z, -a[:, 0]], axis=1),
            np.stack([-a[:, 1], a[:, 0], z], axis=1),
        ],
        axis=1,
    )


def _tangent_basis(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors orthogonal to each row of n (k, 3) and to each other."""
    a = np.where(np.abs(n[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    t1 = np.cross(n, a)
    t1 /= np.linalg.norm(t1, axis=1)[:, None]
    return t1, np.cross(n, t1)


def equilibrium_range(sim, wall_mask: np.ndarray, mobilisation: np.ndarray | None = None,
                      c: dict | None = None, slid: np.ndarray | None = None
                      ) -> EquilibriumRange:  # fmt: skip
    """The range of equilibrium wall forces of the state of ``sim`` (see the module doc).

    ``wall_mask`` (n_bodies,) bool: bodies whose vertical contact force is the measured
    wall force (the upper wall's group). ``mobilisation``: |Fs|/(mu Fn) per live contact
    of ``c = sim.contacts()`` (NaN where undefined; computed if None). ``slid`` (optional,
    per contact): the contact slid against its friction over the final approach; it then
    counts as sliding even a little below the limit (its shortfall is the friction
    deficit of :mod:`catomenv.measure.diagnose`, not a free force).
    """
    b = sim.bodies
    c = sim.contacts() if c is None else c
    if mobilisation is None:
        from ..physics.mobilisation import friction_mobilisation

        mobilisation, _ = friction_mobilisation(c["fn"], c["fs"], c["kind"], c["i"], c["j"],
                                                b.friction, b.young, b.ks_ratio, b.radius,
                                                int(NO_BOND))  # fmt: skip
    free = b.dynamic & (b.role == ACTIVE) & (b.radius > 0)
    ci, cj = c["i"], c["j"]
    sel = free[ci] | free[cj]
    ids = np.flatnonzero(free)
    nb = ids.size
    if nb == 0 or not sel.any():
        return EquilibriumRange(0.0, 0.0, 0.0, True, 0, nb, 0, 0)
    row_of = np.full(b.n, -1, dtype=np.int64)
    row_of[ids] = np.arange(nb)
    ci, cj = ci[sel], cj[sel]
    kind, fn, fs, n = c["kind"][sel], c["fn"][sel], c["fs"][sel], c["normal"][sel]
    mob = np.asarray(mobilisation)[sel]
    mb = c["moment_bending"][sel] + c["moment_twist"][sel, None] * n
    R = b.radius
    xc = b.pos[ci] + (R[ci] - 0.5 * c["overlap"][sel])[:, None] * n
    r = float(np.median(R[ids]))
    mu = np.minimum(b.friction[ci], b.friction[cj])
    t1, t2 = _tangent_basis(n)
    at_limit = np.isfinite(mob) & (mob >= 1.0 - SLIDING_TOL)
    if slid is not None:
        at_limit |= np.asarray(slid)[sel]
    bonded = (kind == WEAK) | (kind == STRONG)
    sliding = ~bonded & ((mu == 0.0) | at_limit)
    # unknowns (columns), per contact: a bond's force (3) and a strong bond's moment / r
    # (3 more, N); a sliding contact's size along n + Fs/Fn (1, >= 0); a sticking one's
    # normal and two tangential components (3, in the cone)
    ncol = np.where(kind == STRONG, 6, np.where(sliding, 1, 3))
    owner = np.repeat(np.arange(ci.size), ncol)
    e = np.arange(owner.size) - np.repeat(np.cumsum(ncol) - ncol, ncol)
    nu = owner.size
    gen_f = np.zeros((nu, 3))
    gen_m = np.zeros((nu, 3))
    x0 = np.zeros(nu)
    kinds = np.zeros(nu, dtype=np.int64)  # 0 free, 1 >= 0, 2 cone normal, 3/4 cone tangents
    f_all = fn[:, None] * n + fs
    bo = bonded[owner] & (e < 3)
    gen_f[bo, e[bo]] = 1.0
    x0[bo] = f_all[owner[bo], e[bo]]
    sm = (kind[owner] == STRONG) & (e >= 3)
    gen_m[sm, e[sm] - 3] = 1.0
    x0[sm] = mb[owner[sm], e[sm] - 3] / r
    sl = sliding[owner]
    fnz = np.where(fn > 0, fn, 1.0)
    d = n + np.where((fn > 0)[:, None], fs / fnz[:, None], 0.0)
    gen_f[sl] = d[owner[sl]]
    x0[sl] = np.maximum(fn[owner[sl]], 0.0)
    kinds[sl] = 1
    st = ~bonded[owner] & ~sl
    basis = np.stack([n, t1, t2], axis=1)  # (k, 3, 3)
    gen_f[st] = basis[owner[st], e[st]]
    x0[st] = np.einsum("ij,ij->i", f_all[owner[st]], gen_f[st])
    kinds[st] = 2 + e[st]
    # equations: forces (N) and moments about the centre / r (N) of each free body,
    # blocked DOFs dropped; a column acts with + on body j and - on body i
    entries = []
    for sgn, body in ((1.0, cj), (-1.0, ci)):
        rb = row_of[body[owner]]
        ok = rb >= 0
        f = sgn * gen_f[ok]
        lever = (xc[owner[ok]] - b.pos[body[owner[ok]]]) / r
        mom = np.cross(lever, f) + sgn * gen_m[ok]
        entries.append((rb[ok], np.flatnonzero(ok), np.concatenate([f, mom], axis=1)))
    free_dof = np.ones((nb, 6), dtype=bool)
    blk = b.blocked[ids]
    for k_, bit in enumerate(_BLOCK_BITS):
        free_dof[:, k_] = (blk & bit) == 0
    # wall force functional: vertical force on the wall's bodies
    wsgn = np.where(wall_mask[cj[owner]], 1.0, 0.0) - np.where(wall_mask[ci[owner]], 1.0, 0.0)
    w = wsgn * gen_f[:, 2]
    W = float(w @ x0)
    if not np.any(w):
        return EquilibriumRange(W, W, W, True, 0, nb, nu, 0)
    # the free bodies couple only through contacts between two of them: one small problem
    # per connected group (a few modules), batched by shape; their ranges add up
    comp = _components(nb, row_of[ci], row_of[cj])
    ccol = comp[np.maximum(row_of[cj[owner]], row_of[ci[owner]])]
    wn = float(np.linalg.norm(w))
    lo = hi = W
    n_free = rank = 0
    # local numbering of the bodies and columns inside their component
    nbk = np.bincount(comp, minlength=nb)
    nck = np.bincount(ccol, minlength=nb)
    body_local = _local_rank(comp, nb)
    col_local = _local_rank(ccol, nb)
    has_w = np.zeros(nb, dtype=bool)
    has_w[ccol[w != 0]] = True
    keys = {}
    for k in np.flatnonzero(has_w):
        keys.setdefault((int(nbk[k]), int(nck[k])), []).append(int(k))
    slot = np.full(nb, -1, dtype=np.int64)
    for (nbj, ncj), members in keys.items():
        members = np.array(members)
        slot[members] = np.arange(members.size)
        Ag = np.zeros((members.size, nbj, 6, ncj))
        for rows_, cols_, vals in entries:
            kk = comp[rows_]
            m = np.isin(kk, members)
            np.add.at(Ag, (slot[kk[m]], body_local[rows_[m]], slice(None), col_local[cols_[m]]),
                      vals[m])  # fmt: skip
        # blocked DOFs carry any constraint force: their equations are dropped (zero rows)
        bodies_g = np.flatnonzero(np.isin(comp, members))
        Ag[slot[comp[bodies_g]], body_local[bodies_g]] *= free_dof[bodies_g][:, :, None]
        _, sv, vt = np.linalg.svd(Ag.reshape(members.size, nbj * 6, ncj), full_matrices=True)
        rk = np.sum(sv > RANK_RTOL * sv[:, :1], axis=1)
        rank += int(rk.sum())
        for q in np.flatnonzero(rk < ncj):
            cols = np.flatnonzero(ccol == members[q])
            cols = cols[np.argsort(col_local[cols])]
            if not np.any(mu[owner[cols]][kinds[cols] > 0] > 0):
                continue  # frictionless: elasticity makes the self-stress unique
            N = vt[q, rk[q]:].T
            g = N.T @ w[cols]
            gn = float(np.linalg.norm(g))
            if gn <= UNIQUE_RTOL * wn:
                continue
            n_free += int(np.sum(np.abs(g) > UNIQUE_RTOL * wn))
            v = np.zeros(nu)
            v[cols] = N @ (g / gn)  # dW/dt = gn along v
            v[np.abs(v) < RANK_RTOL * float(np.abs(v).max())] = 0.0  # round-off of the SVD
            hi += gn * _ratio(x0, v, kinds, owner, mu)
            lo -= gn * _ratio(x0, -v, kinds, owner, mu)
    return EquilibriumRange(W, lo, hi, n_free == 0, n_free, nb, nu, rank)


def _local_rank(label: np.ndarray, n: int) -> np.ndarray:
    """Position of each element among the elements with the same label (in order)."""
    order = np.argsort(label, kind="stable")
    start = np.concatenate([[0], np.cumsum(np.bincount(label, minlength=n))[:-1]])
    out = np.empty(label.size, dtype=np.int64)
    out[order] = np.arange(label.size) - start[label[order]]
    return out


def _components(n: int, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(n,) component label of each free body; a, b: free-body rows of each contact's two
    ends (-1 for a body that is not free); linked when both are free."""
    parent = np.arange(n)

    def find(x):
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    for x, y in zip(a.tolist(), b.tolist()):
        if x >= 0 and y >= 0:
            rx, ry = find(x), find(y)
            if rx != ry:
                parent[rx] = ry
    return np.array([find(x) for x in range(n)])


def _ratio(x0, v, kinds, owner, mu) -> float:
    """Largest t >= 0 with x0 + t v admissible (inf if none binds)."""
    t = math.inf
    dec = (kinds == 1) & (v < 0)
    if dec.any():
        t = min(t, float(np.min(-x0[dec] / v[dec])))
    cn = np.flatnonzero((kinds == 2) & (v != 0))
    cn = np.union1d(cn, np.flatnonzero((kinds == 3) & (v != 0)) - 1)
    cn = np.union1d(cn, np.flatnonzero((kinds == 4) & (v != 0)) - 2)
    if cn.size:
        t = min(t, _cone_ratios(x0[cn], v[cn], x0[np.stack([cn + 1, cn + 2], 1)],
                                v[np.stack([cn + 1, cn + 2], 1)], mu[owner[cn]]))  # fmt: skip
    return max(t, 0.0)


def _cone_ratios(fn, dfn, ft, dft, mu) -> float:
    """Smallest over the cones of the largest t >= 0 with |ft + t dft| <= mu (fn + t dfn)
    and fn + t dfn >= 0 (arrays: one row per sticking contact)."""
    t = math.inf
    dn = dfn < 0
    if dn.any():
        t = min(t, float(np.min(-fn[dn] / dfn[dn])))
    a = np.einsum("ij,ij->i", dft, dft) - (mu * dfn) ** 2
    bq = 2.0 * (np.einsum("ij,ij->i", ft, dft) - mu * mu * fn * dfn)
    cq = np.einsum("ij,ij->i", ft, ft) - (mu * fn) ** 2  # <= 0 inside the cone
    lin = np.abs(a) < 1e-300
    sel = lin & (bq > 0)
    if sel.any():
        t = min(t, float(np.min(-cq[sel] / bq[sel])))
    q = ~lin
    disc = bq * bq - 4 * a * cq
    q &= disc >= 0
    if q.any():
        sq = np.sqrt(disc[q])
        r1 = (-bq[q] - sq) / (2 * a[q])
        r2 = (-bq[q] + sq) / (2 * a[q])
        roots = np.concatenate([r1[r1 > 0], r2[r2 > 0]])
        if roots.size:
            t = min(t, float(roots.min()))
    return t
