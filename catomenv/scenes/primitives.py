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
"""

from __future__ import annotations

import numpy as np

from ..analytic import h0, mi_angles
from ..physics.state import ACTIVE, BLOCK_RX, BLOCK_RZ, BLOCK_Y, FIXED, STRONG, WEAK, MaterialTable
from ..validation import check_int, check_real
from .lattice import LOWER_GROUP, UPPER_GROUP, BodyList
from .scene import Scene

MAT_B, MAT_A, MAT_C = 0, 1, 2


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
    r: float = 65e-6,
    tau: float = 16e-12,
    E: float = 100e6,
    mu: float = 0.0,
    ks_ratio: float = 0.3,
    mass: float = 0.69e-9,
    column_below: int = 2,
    column_above: int = 2,
    name: str = "primitive_m1",
) -> Scene:
    """Build the M-I primitive of Appendix A.1 (k = 1) at local displacement h_start (m).

    h_start must lie inside one attachment, ``[-h0, 2r - h0)`` (Eq. (2)); r (m), tau (N m),
    E (Pa), mu (-), ks_ratio (-), mass (kg); column_below/above: fixed modules of B
    below/above the one A starts on.
    """
    r = check_real("r", r, 0.0, None, lo_open=True, unit="m")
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
# Fig. 2 itself is not available; the arrangements below follow the definitions of
# Sec. 2.2 in the plane x-z (y translation and x, z rotations of the actives blocked),
# on the cubic lattice of spacing 2r, walls kinematic. M-III is the two-module pump
# column (:func:`catomenv.scenes.pump.build_pump` with Nz = 2, k = sqrt(3)/2). M-IV is not
# built: stacking A2 (on structure D) on A1 (on B) on this lattice makes A1 touch D and A2
# touch B, and no index assignment then satisfies the highest-index rule for both.


def _planar_active(bl, pos, material):
    return bl.add(pos, role=ACTIVE, material=material, index=0,
                  blocked=BLOCK_Y | BLOCK_RX | BLOCK_RZ, tag="A")  # fmt: skip


def _column(bl, x, levels, material, frame, group, tag, index_up=True):
    """Kinematic column; index 100 + m (ascending up) or 100 - m (ascending down), level m."""
    ids = []
    for m in levels:
        ids.append(bl.add((x, 0.0, 2.0 * bl_r(bl) * m), role=FIXED, material=material,
                          index=100 + m if index_up else 100 - m, frame=frame,
                          group=group, dynamic=False, tag=tag))  # fmt: skip
    return ids


def bl_r(bl):
    return bl._r


def _small_scene(name, kind, bl, r, tau, mats, act, axes, dirs, radial, attached, ends, up, lo,
                 common):  # fmt: skip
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
        meta={"mu": common["mu"], "E": common["E"], "planar": True},
    )  # fmt: skip


def build_m2(*, r=65e-6, tau=16e-12, E=100e6, mu=0.0, ks_ratio=0.3, mass=0.69e-9,
             column_above=2, name="primitive_m2") -> Scene:  # fmt: skip
    """M-II: A1 pushes A2, both weakly attached to column B and rolling the same way (up).

    B at x = 0 (kinematic, indexes ascending upwards), A1 at (2r, 0), A2 at (2r, 2r), the
    pushed module C of a second frame at (2r, 4r) (kinematic, measured). SI units.
    """
    bl = BodyList()
    bl._r = r
    b = _column(bl, 0.0, range(-1, 2 + column_above + 1), MAT_B, 0, LOWER_GROUP, "B")
    a1 = _planar_active(bl, (2 * r, 0.0, 0.0), MAT_A)
    a2 = _planar_active(bl, (2 * r, 0.0, 2 * r), MAT_A)
    bl.add((2 * r, 0.0, 4 * r), role=FIXED, material=MAT_C, index=0, frame=1,
           group=UPPER_GROUP, dynamic=False, tag="C")  # fmt: skip
    mats = MaterialTable.from_pairs(3, {(MAT_B, MAT_B): STRONG, (MAT_A, MAT_B): WEAK})
    ax = [0.0, -1.0, 0.0]
    return _small_scene(name, "primitive_m2", bl, r, tau, mats, [a1, a2], [ax, ax], [1, 1],
                        [[1.0, 0, 0]] * 2, [[b[1], -1], [b[2], -1]], [[b[-1], -1]] * 2,
                        UPPER_GROUP, LOWER_GROUP,
                        dict(E=E, mu=mu, ks_ratio=ks_ratio, mass=mass))  # fmt: skip


def build_m5(*, r=65e-6, tau=16e-12, E=100e6, mu=0.0, ks_ratio=0.3, mass=0.69e-9,
             column_above=2, name="primitive_m5") -> Scene:  # fmt: skip
    """M-V: A rolls at once over B (x = 0, climbing up) and D (x = 4r, climbing down).

    Weakly attached to B_0 and D_0; rolling without slip on both moves D up twice as fast
    as A relative to B (the two structures in opposite directions). D kinematic, measured.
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
                        LOWER_GROUP, dict(E=E, mu=mu, ks_ratio=ks_ratio, mass=mass))  # fmt: skip
