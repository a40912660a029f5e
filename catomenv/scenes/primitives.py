"""Actuation primitives as small scenes (Sec. 2.2, Fig. 2; Appendix A.1, Fig. 21).

``build_m1`` is Appendix A.1's mechanism M-I with k = 1, the element of the square
linear actuator:

* **B**: a fixed column of modules at ``x = 0`` (kinematic, at rest), levels
  ``z = 2r m``, ``m = -column_below .. column_above``; indexes ascend upwards, so the
  active module climbs it by the rule of Sec. 3.3.
* **A**: the active module, weakly attached to ``B_0`` at the angle alpha(h_start) of
  Eq. (17), ``A = 2r (cos alpha, 0, sin alpha)``; torque ``tau`` about ``-y`` (it rolls up
  the column). Its motion is planar (y translation and x, z rotations blocked), as in
  the planar derivation of the Appendix.
* **C**: one module of a second frame at horizontal distance ``2kr = 2r`` from B, at
  height ``2r + h`` (touching A); kinematic, moved only vertically by the loading
  program. The measured force is the vertical reaction on C (group ``UPPER_GROUP``),
  which is f_I of Eq. (16) in the rigid limit.

``h`` is the local displacement of Eq. (16) relative to the module A is attached to; as
A climbs (``column_above > 0``) it reattaches and ``h`` wraps into ``[-h0, 2r - h0)``
(Eq. (2)), see :func:`mi_local_h`.

``build_m2``, ``build_m4``, ``build_m5`` are the primitives M-II, M-IV, M-V of Sec. 2.2.
Fig. 2 is not available; they are our reading of the definitions (see the comment block
before :func:`build_m2` for each reading, its range and why M-V is mobile only
instantaneously). Their rigid frictionless reference is the planar linkage of
:mod:`catomenv.linkage` (:func:`primitive_reference`); M-III is the two-module pump.
"""

from __future__ import annotations

import math

import numpy as np

from .. import defaults as D
from ..analytic import K_PUMP, h0, mi_angles
from ..config import M4_H_START_R, M5_MAX_STROKE_R
from ..errors import CatomenvError, ConfigError
from ..linkage import Contact, Linkage, Orbit, instantaneous_force
from ..physics.state import ACTIVE, BLOCK_RX, BLOCK_RZ, BLOCK_Y, FIXED, STRONG, WEAK, MaterialTable
from ..validation import check_int, check_real
from .lattice import LOWER_GROUP, UPPER_GROUP, BodyList
from .scene import Scene

MAT_B, MAT_A, MAT_C = 0, 1, 2
#: M-IV materials: the two actives (weak with their own wall only) and the two walls
MAT_A1, MAT_A2, MAT_C4, MAT_D4 = 0, 1, 2, 3


def mi_local_h(h, r: float):
    """Local h (m) of Eq. (16) for a C position ``h`` measured from the first attachment.

    ``(h + h0) mod 2r - h0`` (the M-I part of Eq. (2)): every 2r the active module has
    climbed one module of B and its local displacement starts again at ``-h0``.
    """
    hh0 = h0(r)
    return np.mod(np.asarray(h, dtype=float) + hh0, 2.0 * r) - hh0


def build_m1(
    h_start: float = 0.0,
    *,
    r: float = D.R_MODULE,
    tau: float = D.TAU_MODULE,
    E: float = D.E_MODULE,
    mu: float = D.MU_MODULE,
    ks_ratio: float = D.KS_RATIO,
    mass: float = D.MASS_MODULE,
    column_below: int = 2,
    column_above: int = 2,
    name: str = "primitive_m1",
) -> Scene:
    """Build the M-I primitive of Appendix A.1 (k = 1) at local displacement h_start (m).

    h_start must lie inside one attachment, ``[-h0, 2r - h0)`` (Eq. (2)); r (m), tau (N m),
    E (Pa), mu (-), ks_ratio (-), mass (kg); column_below/above: fixed modules of B
    below/above the one A starts on.
    """
    r = D.MODULE["r"].check("r", r)
    hh0 = h0(r)
    h_start = check_real("h_start", h_start, -hh0, 2 * r - hh0, hi_open=True, unit="m")
    column_below = check_int("column_below", column_below, 1, 64)
    column_above = check_int("column_above", column_above, 1, 512)
    alpha, _ = mi_angles(h_start, r, 1.0)
    d = 2.0 * r
    bl = BodyList()
    b_ids = []
    for m in range(-column_below, column_above + 1):
        b_ids.append(
            bl.add(
                (0.0, 0.0, d * m),
                role=FIXED,
                material=MAT_B,
                index=m + column_below + 1,
                frame=0,
                group=LOWER_GROUP,
                dynamic=False,
                tag="B",
            )
        )
    a_id = bl.add(
        (d * np.cos(alpha), 0.0, d * np.sin(alpha)),
        role=ACTIVE,
        material=MAT_A,
        index=0,
        blocked=BLOCK_Y | BLOCK_RX | BLOCK_RZ,
        tag="A",
    )
    c_id = bl.add(
        (d, 0.0, d + h_start),
        role=FIXED,
        material=MAT_C,
        index=0,
        frame=1,
        group=UPPER_GROUP,
        dynamic=False,
        tag="C",
    )
    bodies = bl.build(r, mass, E, ks_ratio, mu)
    mats = MaterialTable.from_pairs(3, {(MAT_B, MAT_B): STRONG, (MAT_A, MAT_B): WEAK})
    return Scene(
        name=name,
        kind="primitive_m1",
        bodies=bodies,
        materials=mats,
        active_ids=np.array([a_id], dtype=np.int64),
        torque_axis=np.array([[0.0, -1.0, 0.0]]),
        rolling_direction=np.array([1], dtype=np.int8),
        roll_radial=np.array([[1.0, 0.0, 0.0]]),
        attached_ids=np.array([[b_ids[column_below], -1]], dtype=np.int64),
        line_end=np.array([[b_ids[-1], -1]], dtype=np.int64),
        alpha_align=float(np.arccos(0.5)),
        upper_group=UPPER_GROUP,
        lower_group=LOWER_GROUP,
        upper_ids=np.array([c_id], dtype=np.int64),
        lower_ids=np.array(b_ids, dtype=np.int64),
        n_active_analytic=1,
        r=r,
        tau=float(tau),
        meta={
            "h_start": float(h_start),
            "alpha_start": float(alpha),
            "k": 1.0,
            "b_ids": np.array(b_ids, dtype=np.int64),
            "mu": float(mu),
            "E": float(E),
            # DEMParams choice of the drivers: no rows for kinematic-kinematic pairs
            # (the fixed column's bonds): same motion, and the wall force needs no filtering
            "skip_kinematic_pairs": True,
        },
    )


# ---------------------------------------------------------------- M-II, M-IV, M-V (Fig. 2)
# Fig. 2 is not available; the arrangements below are our reading of the definitions of
# Sec. 2.2, in the plane x-z (y translation and x, z rotations of the actives blocked),
# walls kinematic, one attachment range each; their rigid, frictionless reference is the
# planar linkage of :mod:`catomenv.linkage` (virtual work). M-III is the two-module pump
# column (:func:`catomenv.scenes.pump.build_pump` with Nz = 2, k = sqrt(3)/2, Eqs. (25)-(29)).
#
# * M-II ("an active module pushes another active module, which is attached to the same
#   fixed structure and revolves in the same direction"): A1 on B_0 pushes A2 on B_1, A2
#   pushes C; k = 1. The pivots are 2r apart vertically, so |A1 A2| = 2r keeps
#   theta_1 = theta_2 = alpha(h) of Eq. (17) and F = 2 f_I(h) (Eq. (16), mu = 0): each
#   module does the work of one M-I primitive; the two co-rotating modules slide at
#   their contact.
# * M-IV ("an active module pushes another active module, attached to a different fixed
#   structure"): pump geometry, k = sqrt(3)/2. Wall C (fixed, frame 0) carries A1, wall D
#   (moved and measured, frame 1) carries A2 above it. "Mirror" reading: A1 climbs C and A2
#   is torqued to roll *down* D relative to D, both clockwise (co-rotating, sliding at their
#   contact). With one contact for two actives the configuration at a given h is fixed by
#   the two torque balances; by symmetry it is point-symmetric about the contact. It is
#   stable (a constrained minimum of -sum tau phi, linkage reduced Hessian > 0) only before
#   the straight column, h < 0 (A1 below its pivot, A2 above its pivot): the Hessian
#   eigenvalue is +0.029 tau at h = -0.05 r, +0.53 tau at h = -1.35 r and -0.029 tau at
#   h = +0.05 r (unstable). Its range is h in [m4_h_min, -0.1 r] (A1 attaches to C_0 at
#   alpha = -arcsin(1/2k)). Both torques do work on D.
# * M-V ("an active module rolls simultaneously, but in opposite directions, over two fixed
#   structures"): A between columns B (x = 0) and D (x = 4r), weakly attached to B_0 and
#   D_0 (no slip on both). Two no-slip contacts take 4 constraints from A's 3 planar DOFs
#   and D's 1; they are dependent only at the collinear configuration, so M-V is mobile
#   only instantaneously (rigidly, |B_0 D_0| = 4r + h^2/8r would have to stay 4r). There
#   D moves twice as fast as A and F = tau/2r (:func:`catomenv.linkage.instantaneous_force`).
#   In the DEM the mismatch stretches the weak bonds, which pull D back with ~ kn h^3/64r^2
#   (0.34 % of tau/2r at h = 0.004 r, 0.66 % at 0.005 r for E = 100 MPa): the stroke is limited to
#   ``M5_MAX_STROKE_R`` r.


def _planar_active(bl, pos, material):
    return bl.add(pos, role=ACTIVE, material=material, index=0,
                  blocked=BLOCK_Y | BLOCK_RX | BLOCK_RZ, tag="A")  # fmt: skip


def _column(bl, x, levels, material, frame, group, tag, index_up=True, y=0.0, z0=0.0):
    """Kinematic column; index 100 + m (ascending up) or 100 - m (ascending down), level m."""
    ids = []
    for m in levels:
        ids.append(bl.add((x, y, z0 + 2.0 * bl_r(bl) * m), role=FIXED, material=material,
                          index=100 + m if index_up else 100 - m, frame=frame,
                          group=group, dynamic=False, tag=tag))  # fmt: skip
    return ids


def bl_r(bl):
    return bl._r


def _small_scene(name, kind, bl, r, tau, mats, act, axes, dirs, radial, attached, ends, up, lo,
                 common, meta=None):  # fmt: skip
    bodies = bl.build(r, common["mass"], common["E"], common["ks_ratio"], common["mu"])
    g = bodies.group
    return Scene(
        name=name, kind=kind, bodies=bodies, materials=mats,
        active_ids=np.array(act, dtype=np.int64), torque_axis=np.array(axes, dtype=float),
        rolling_direction=np.array(dirs, dtype=np.int8),
        roll_radial=np.array(radial, dtype=float),
        attached_ids=np.array(attached, dtype=np.int64), line_end=np.array(ends, dtype=np.int64),
        alpha_align=float(np.arccos(0.5)), upper_group=up, lower_group=lo,
        upper_ids=np.flatnonzero((g == up) & ~bodies.dynamic).astype(np.int64),
        lower_ids=np.flatnonzero((g == lo) & ~bodies.dynamic).astype(np.int64),
        n_active_analytic=len(act), r=r, tau=float(tau),
        meta={"mu": common["mu"], "E": common["E"], "planar": True,
              "skip_kinematic_pairs": True, **(meta or {})},
    )  # fmt: skip


# ------------------------------------------------------------------------- rigid references
#: upper end of the M-IV range, units of r: the mirror equilibrium loses stability at h = 0
M4_H_MAX_R = M4_H_START_R[1]


def m2_linkage(r: float, tau: float) -> Linkage:
    """Rigid linkage of M-II (k = 1): A1 on B_0 = (0, 0), A2 on B_1 = (0, 2r), C at
    (2r, 4r + h); torques counter-clockwise (about -y, climbing). Lengths m, tau N m."""
    d = 2.0 * r
    return Linkage(
        [Orbit("B", (0.0, 0.0), d, tau), Orbit("B", (0.0, d), d, tau)],
        [
            Contact("active", 1, 0, dist=d),
            Contact("sphere", 1, frame="C", point=(d, 2 * d), dist=d),
        ],
        moved="C",
    )


def m3_linkage(Nz: int, h: float, r: float, tau: float) -> Linkage:
    """Rigid linkage of an M-III column of Nz modules (the pump, k = sqrt(3)/2) at h (m).

    Module i (0 = bottom) orbits the pair of wall modules at ``(s_i sqrt(3) r, 2r lev_i)``
    (s_i = +1 for even i, wall C; the levels of Eq. (28) at this h, one attachment range),
    torqued to climb; consecutive modules touch; the top one touches the flat device
    ``z = 2r (Nz - 1) + r + h`` (Eq. (26)). Used to check Eqs. (25)-(29) at mu = 0.
    """
    from ..analytic import pump_angles

    g = pump_angles(h, r, Nz, K_PUMP)
    w = g["w"].ravel()
    lev = np.zeros(Nz, dtype=np.int64)
    lev[-1] = Nz - 1
    for i in range(Nz - 1, 0, -1):
        lev[i - 1] = lev[i] - (1 if w[i] > 0 else 0)
    L = 2.0 * K_PUMP * r
    side = np.where(np.arange(Nz) % 2 == 0, 1.0, -1.0)
    orbits = [Orbit("walls", (side[i] * L, 2.0 * r * lev[i]), L, -side[i] * tau) for i in range(Nz)]
    contacts = [Contact("active", i + 1, i, dist=2.0 * r) for i in range(Nz - 1)]
    contacts.append(Contact("wall", Nz - 1, frame="device", point=(0.0, 2.0 * r * (Nz - 1) + r),
                            normal=(0.0, -1.0), dist=r))  # fmt: skip
    return Linkage(orbits, contacts, moved="device")


def m4_linkage(r: float, tau: float) -> Linkage:
    """Rigid linkage of M-IV, mirror reading (k = sqrt(3)/2): A1 on wall C's pivot
    (sqrt(3) r, 0), A2 on wall D's pivot (-sqrt(3) r, 2r + h), both torqued clockwise
    (about +y). Lengths m, tau N m."""
    L = 2.0 * K_PUMP * r
    return Linkage(
        [Orbit("C", (L, 0.0), L, -tau), Orbit("D", (-L, 2.0 * r), L, -tau)],
        [Contact("active", 1, 0, dist=2.0 * r)],
        moved="D",
    )


def m4_h_of_alpha(alpha: float, r: float) -> float:
    """h (m) of the symmetric M-IV equilibrium with A1 at rolling angle alpha (rad) on C.

    A1 = (L - L cos a, L sin a), A2 = (-L + L cos a, 2r + h - L sin a), L = sqrt(3) r,
    |A1 A2| = 2r: ``h = 2 L sin a + sqrt(4r^2 - 4L^2 (1 - cos a)^2) - 2r``.
    """
    L = 2.0 * K_PUMP * r
    dx = 2.0 * L * (1.0 - math.cos(alpha))
    return 2.0 * L * math.sin(alpha) + math.sqrt(4.0 * r * r - dx * dx) - 2.0 * r


def m4_h_min(r: float) -> float:
    """Lower end (m) of the M-IV range: A1 first attaches to C_0 at alpha = -arcsin(1/2k)."""
    return m4_h_of_alpha(-math.asin(1.0 / (2.0 * K_PUMP)), r)


def _m4_guess(h, r):
    p = math.asin(max(-1.0, min(1.0, h / (4.0 * K_PUMP * r))))
    return [math.pi - p, -p]


def m5_force(r: float, tau: float) -> float:
    """M-V frictionless force (N) on D at the collinear configuration: tau/2r.

    Velocity-level virtual work (:func:`catomenv.linkage.instantaneous_force`): no slip on
    B (contact at -r x) and on D (contact at +r x, D at 1 m/s up) give omega = 1/2r,
    v_A = 1/2 (D twice as fast as A), ``F = tau omega``.
    """
    rolls = [(0, (0.0, 0.0), (-r, 0.0)), (0, (0.0, 1.0), (r, 0.0))]
    F, _ = instantaneous_force([(2.0 * r, 0.0)], [tau], rolls, [])
    return F


def primitive_reference(kind: str, h, r: float, tau: float) -> np.ndarray:
    """Rigid frictionless force (N) on the moved frame of M-II, M-IV or M-V at h (m).

    h is the displacement of the moved frame from the reference configuration (M-II:
    the straight column; M-IV: the straight column, h < 0 in its range; M-V: the
    collinear one). M-II, M-IV: equilibria of :func:`m2_linkage` / :func:`m4_linkage` by
    continuation (virtual work, ``F = sum_i tau_i dphi_i/dh``); M-V: :func:`m5_force`,
    for |h| <= ``M5_MAX_STROKE_R`` r only. Raises ConfigError outside the ranges.
    """
    hh = np.asarray(h, dtype=float)
    flat = hh.ravel()
    if kind == "primitive_m5":
        if np.any(np.abs(flat) > M5_MAX_STROKE_R * r * (1 + 1e-9)):
            raise ConfigError(f"M-V reference: |h| must be <= {M5_MAX_STROKE_R} r (instantaneous)")
        return np.full(hh.shape, m5_force(r, tau))
    if kind == "primitive_m2":
        lo, hi = -h0(r), 2.0 * r - h0(r)
        lk = m2_linkage(r, tau)
        guess = lambda x: [mi_angles(x, r, 1.0)[0]] * 2  # noqa: E731
    elif kind == "primitive_m4":
        lo, hi = m4_h_min(r), M4_H_MAX_R * r
        lk = m4_linkage(r, tau)
        guess = lambda x: _m4_guess(x, r)  # noqa: E731
    else:
        raise ConfigError(f"no linkage reference for kind {kind!r}")
    tol = 1e-9 * r
    if np.any(flat < lo - tol) or np.any(flat > hi + tol):
        raise ConfigError(f"{kind} reference: h must lie in [{lo:.6g}, {hi:.6g}] m")
    out = np.empty(flat.size)
    order = np.argsort(flat)
    theta = guess(float(flat[order[0]]))
    for q in order:
        s = lk.solve(float(flat[q]), theta)
        if not s.stable:
            raise CatomenvError(f"{kind}: the rigid equilibrium at h = {flat[q]:.6g} m is unstable")
        out[q] = s.F
        theta = s.theta
    return out.reshape(hh.shape)


# ------------------------------------------------------------------------- builders
def build_m2(h_start=0.0, *, r=D.R_MODULE, tau=D.TAU_MODULE, E=D.E_MODULE,
             mu=D.MU_MODULE, ks_ratio=D.KS_RATIO, mass=D.MASS_MODULE, column_above=2,
             name="primitive_m2") -> Scene:  # fmt: skip
    """M-II: A1 pushes A2, both weakly attached to column B and rolling the same way (up).

    B at x = 0 (kinematic, indexes ascending upwards, levels -1 .. 2 + column_above), A1 on
    B_0, A2 on B_1 at theta_1 = theta_2 = alpha(h_start) of Eq. (17) (the linkage
    equilibrium), the pushed module C of a second frame at (2r, 4r + h_start) (kinematic,
    moved and measured). h_start (m) in [-h0, 2r - h0) (one attachment, Eq. (2)); SI units.
    """
    r = D.MODULE["r"].check("r", r)
    hh0 = h0(r)
    h_start = check_real("h_start", h_start, -hh0, 2 * r - hh0, hi_open=True, unit="m")
    column_above = check_int("column_above", column_above, 1, 64)
    th = m2_linkage(r, tau).solve(h_start, [mi_angles(h_start, r, 1.0)[0]] * 2).theta
    d = 2.0 * r
    bl = BodyList()
    bl._r = r
    b = _column(bl, 0.0, range(-1, 2 + column_above + 1), MAT_B, 0, LOWER_GROUP, "B")
    a1 = _planar_active(bl, (d * math.cos(th[0]), 0.0, d * math.sin(th[0])), MAT_A)
    a2 = _planar_active(bl, (d * math.cos(th[1]), 0.0, d + d * math.sin(th[1])), MAT_A)
    bl.add((d, 0.0, 2 * d + h_start), role=FIXED, material=MAT_C, index=0, frame=1,
           group=UPPER_GROUP, dynamic=False, tag="C")  # fmt: skip
    mats = MaterialTable.from_pairs(3, {(MAT_B, MAT_B): STRONG, (MAT_A, MAT_B): WEAK})
    ax = [0.0, -1.0, 0.0]
    return _small_scene(name, "primitive_m2", bl, r, tau, mats, [a1, a2], [ax, ax], [1, 1],
                        [[1.0, 0, 0]] * 2, [[b[1], -1], [b[2], -1]], [[b[-1], -1]] * 2,
                        UPPER_GROUP, LOWER_GROUP,
                        dict(E=E, mu=mu, ks_ratio=ks_ratio, mass=mass),
                        {"h_start": float(h_start), "k": 1.0})  # fmt: skip


def build_m4(h_start=-1.9 * D.R_MODULE, *, r=D.R_MODULE, tau=D.TAU_MODULE,
             E=D.E_MODULE, mu=D.MU_MODULE, ks_ratio=D.KS_RATIO, mass=D.MASS_MODULE,
             name="primitive_m4") -> Scene:  # fmt: skip
    """M-IV, mirror reading (see the comment above): A1 on wall C pushes A2 on wall D.

    Pump geometry, k = sqrt(3)/2: wall C (fixed, frame 0, lower group) at x = sqrt(3) r,
    wall D (kinematic, moved and measured, frame 1, upper group) at x = -sqrt(3) r, each two
    columns at y = +-r, levels z = 2rm (D shifted by h_start). A1 (material A1, weak with C
    only) on C's level-0 pair, A2 (material A2, weak with D only) on D's level-1 pair, both
    torqued clockwise (about +y): A1 climbs C, A2 rolls down D. They may touch the other
    wall (no bond; only at the straight column, outside the range). Placed at the linkage
    equilibrium at h_start (m, in [m4_h_min(r), -0.1 r]); SI units.
    """
    r = D.MODULE["r"].check("r", r)
    h_start = check_real("h_start", h_start, m4_h_min(r), M4_H_MAX_R * r, unit="m")
    sol = m4_linkage(r, tau).solve(h_start, _m4_guess(h_start, r))
    L = 2.0 * K_PUMP * r
    bl = BodyList()
    bl._r = r
    walls = {}
    for y in (-r, r):
        walls["C", y] = _column(bl, L, range(-2, 3), MAT_C4, 0, LOWER_GROUP, "C", True, y)
        walls["D", y] = _column(bl, -L, range(-1, 4), MAT_D4, 1, UPPER_GROUP, "D", False, y,
                                h_start)  # fmt: skip
    (x1, z1), (x2, z2) = sol.pos
    a1 = _planar_active(bl, (x1, 0.0, z1), MAT_A1)
    a2 = _planar_active(bl, (x2, 0.0, z2), MAT_A2)
    pairs = {(MAT_C4, MAT_C4): STRONG, (MAT_D4, MAT_D4): STRONG,
             (MAT_A1, MAT_C4): WEAK, (MAT_A2, MAT_D4): WEAK}  # fmt: skip
    mats = MaterialTable.from_pairs(4, pairs)
    c0 = [walls["C", -r][2], walls["C", r][2]]  # level 0
    d1 = [walls["D", -r][2], walls["D", r][2]]  # level 1
    ax = [0.0, 1.0, 0.0]
    return _small_scene(name, "primitive_m4", bl, r, tau, mats, [a1, a2], [ax, ax], [1, -1],
                        [[-1.0, 0, 0], [1.0, 0, 0]], [c0, d1],
                        [[walls["C", -r][-1], walls["C", r][-1]],
                         [walls["D", -r][0], walls["D", r][0]]],
                        UPPER_GROUP, LOWER_GROUP,
                        dict(E=E, mu=mu, ks_ratio=ks_ratio, mass=mass),
                        {"h_start": float(h_start), "k": K_PUMP,
                         "theta_start": sol.theta.copy()})  # fmt: skip


def build_m5(*, r=D.R_MODULE, tau=D.TAU_MODULE, E=D.E_MODULE, mu=D.MU_MODULE,
             ks_ratio=D.KS_RATIO, mass=D.MASS_MODULE, column_above=2,
             name="primitive_m5") -> Scene:  # fmt: skip
    """M-V: A rolls at once over B (x = 0, climbing up) and D (x = 4r, climbing down).

    Weakly attached to B_0 and D_0 (collinear, A at (2r, 0)); rolling without slip on both
    moves D up twice as fast as A relative to B, force tau/2r (:func:`m5_force`), mobile
    only instantaneously (see the comment above). D kinematic, moved and measured. SI units.
    """
    bl = BodyList()
    bl._r = r
    levels = range(-1, 1 + column_above + 1)
    b = _column(bl, 0.0, levels, MAT_B, 0, LOWER_GROUP, "B")
    d = _column(bl, 4 * r, levels, MAT_C, 1, UPPER_GROUP, "D", index_up=False)
    a = _planar_active(bl, (2 * r, 0.0, 0.0), MAT_A)
    mats = MaterialTable.from_pairs(3, {(MAT_B, MAT_B): STRONG, (MAT_C, MAT_C): STRONG,
                                        (MAT_A, MAT_B): WEAK, (MAT_A, MAT_C): WEAK})  # fmt: skip
    return _small_scene(name, "primitive_m5", bl, r, tau, mats, [a], [[0.0, -1.0, 0.0]], [1],
                        [[1.0, 0, 0]], [[b[1], d[1]]], [[b[-1], d[0]]], UPPER_GROUP,
                        LOWER_GROUP, dict(E=E, mu=mu, ks_ratio=ks_ratio, mass=mass),
                        {"h_start": 0.0, "k": 1.0})  # fmt: skip
