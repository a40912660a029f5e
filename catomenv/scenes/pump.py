"""Pump actuator with counter-rotating modules (Sec. 2.3.2, Figs. 5, 6; Appendix A.2).

One column of ``Nz`` active modules between two fixed walls, capped by a measuring
device (Fig. 6); lengths in m, k = sqrt(3)/2:

* Walls: two columns each, at ``x = s sqrt(3) r`` (wall ``s = +1`` "C", ``s = -1`` "D"),
  ``y = +-r``, levels ``z = 2r m``. Every active module touches the two modules of one
  wall at the planar distance ``2kr = sqrt(3) r`` ("each active module is weakly attached
  to two fixed modules", Fig. 6); consecutive active modules hang on opposite walls and
  rotate in opposite directions (M-III). The walls are kinematic (a massive fixed
  structure, Fig. 5).
* Actives: placed by the rigid geometry of Eqs. (27)-(29) at the top-module displacement
  ``h_start`` (:func:`catomenv.analytic.pump_angles`); at ``h = 0`` they form a straight
  column on the axis, module ``i`` at level ``i`` (bottom = 0), touching both walls.
* Materials and indexes as in Fig. 6: 0 = A (actives on wall C), 1 = B (actives on wall
  D), 2 = C, 3 = D; AC and BD weak, CC and DD strong. Wall indexes ascend upwards with the
  level, active ``i`` has index ``i // 2`` (A_k, B_k = k), the device index 0 / material 4.
* Device: a kinematic sphere of radius ``device_radius_r * r`` on the axis, touching the
  top module from above; with a large radius its contact normal stays within
  ``x_top/(R_d + r)`` of vertical, i.e. it acts as the flat bounding wall of Eq. (26).
  Default 1e4 r (0.65 m): the tilt costs 0.004 % of the force near h = r against 0.46 % at
  50 r and 0.025 % at 1e3 r (measured on the 4-module column, docs/reproduction.md); the
  position round-off at that size is ~1e-16 m, < 1e-6 of the contact overlaps. Its contact
  stiffness is kn = 2 E1 R1 E2 R2 / (E1 R1 + E2 R2) -> 2 E r (a plane of the same
  material), where Yade's box uses E r.
  Its reaction is the measured force. The kinematic walls may overlap it; contacts
  between two kinematic bodies do not act on anything dynamic and the measurement sums
  only the forces exerted by dynamic bodies (see :mod:`catomenv.measure.quasistatic`).
"""

from __future__ import annotations

import math

import numpy as np

from .. import defaults as D
from ..analytic import K_PUMP, pump_angles
from ..physics.state import ACTIVE, BLOCK_RX, BLOCK_RZ, BLOCK_Y, FIXED, STRONG, WEAK, MaterialTable
from ..validation import check_int, check_real
from .lattice import LOWER_GROUP, UPPER_GROUP, BodyList
from .scene import Scene

MAT_A, MAT_B, MAT_C, MAT_D, MAT_DEVICE = 0, 1, 2, 3, 4


def build_pump(
    Nz: int,
    *,
    h_start: float = 0.0,
    r: float = D.R_MODULE,
    tau: float = D.TAU_MODULE,
    E: float = D.E_MODULE,
    mu: float = D.MU_MODULE,
    ks_ratio: float = D.KS_RATIO,
    mass: float = D.MASS_MODULE,
    column_below: int = 1,
    column_above: int = 2,
    planar: bool = False,
    device_radius_r: float = 1e4,
    name: str | None = None,
) -> Scene:
    """Build a one-column pump of Nz active modules (see the module docstring).

    h_start (m, in [-r, r)): local displacement of the top module (Eq. (7)); r (m),
    tau (N m), E (Pa), mu (-), ks_ratio (-), mass (kg); column_below/above: wall levels
    below the lowest / above the highest attachment; planar: block out-of-plane motion of
    the actives; device_radius_r: device radius in units of r.
    """
    Nz = D.SCENE["Nz"].check("Nz", Nz)
    r = D.MODULE["r"].check("r", r)
    h_start = check_real("h_start", h_start, -r, r, hi_open=True, unit="m")
    column_below = check_int("column_below", column_below, 0, 64)
    column_above = check_int("column_above", column_above, 1, 512)
    device_radius_r = check_real("device_radius_r", device_radius_r, 1.0, 1e4)
    k = K_PUMP
    g = pump_angles(h_start, r, Nz, k)
    s, c, w = g["s"].ravel(), g["c"].ravel(), g["w"].ravel()
    # level of the fixed modules each active hangs on, going down from the top (Eq. (28))
    lev = np.zeros(Nz, dtype=np.int64)
    lev[-1] = Nz - 1
    for i in range(Nz - 1, 0, -1):
        lev[i - 1] = lev[i] - (1 if w[i] > 0 else 0)
    # consecutive modules hang on opposite walls; the bottom one on wall C (Fig. 6)
    side = np.where(np.arange(Nz) % 2 == 0, 1, -1).astype(np.int64)
    d = 2.0 * r
    wx = math.sqrt(3.0) * r
    m_lo = int(lev.min()) - column_below
    m_hi = Nz - 1 + column_above
    bl = BodyList()
    wall = {}
    for sd, mat in ((1, MAT_C), (-1, MAT_D)):
        for m in range(m_lo, m_hi + 1):
            for y in (-r, r):
                wall[(sd, m, y > 0)] = bl.add(
                    (sd * wx, y, d * m),
                    role=FIXED,
                    material=mat,
                    index=m - m_lo + 1,
                    frame=0,
                    group=LOWER_GROUP,
                    dynamic=False,
                    tag="wall",
                )
    blocked = (BLOCK_Y | BLOCK_RX | BLOCK_RZ) if planar else 0
    act, axes, radial, attached, ends = [], [], [], [], []
    for i in range(Nz):
        x = side[i] * wx * (1.0 - c[i])
        z = d * lev[i] + 2.0 * k * r * s[i]
        act.append(
            bl.add(
                (x, 0.0, z),
                role=ACTIVE,
                material=MAT_A if side[i] > 0 else MAT_B,
                index=i // 2,
                blocked=blocked,
                tag="active",
            )
        )
        e_r = np.array([-float(side[i]), 0.0, 0.0])  # from the wall towards the module
        axes.append(np.cross(e_r, [0.0, 0.0, 1.0]))  # climbs up its wall
        radial.append(e_r)
        attached.append((wall[(side[i], lev[i], False)], wall[(side[i], lev[i], True)]))
        ends.append((wall[(side[i], m_hi, False)], wall[(side[i], m_hi, True)]))
    top = bl.pos[act[-1]]
    rd = device_radius_r * r
    dev = bl.add(
        (0.0, 0.0, top[2] + math.sqrt((r + rd) ** 2 - top[0] ** 2 - top[1] ** 2)),
        role=FIXED,
        material=MAT_DEVICE,
        index=0,
        frame=1,
        group=UPPER_GROUP,
        dynamic=False,
        radius=rd,
        tag="device",
    )
    bodies = bl.build(r, mass, E, ks_ratio, mu)
    mats = MaterialTable.from_pairs(
        5,
        {
            (MAT_A, MAT_C): WEAK,
            (MAT_B, MAT_D): WEAK,
            (MAT_C, MAT_C): STRONG,
            (MAT_D, MAT_D): STRONG,
        },
    )
    gr = bodies.group
    return Scene(
        name=name or f"pump_nz{Nz}",
        kind="pump",
        bodies=bodies,
        materials=mats,
        active_ids=np.array(act, dtype=np.int64),
        torque_axis=np.array(axes, dtype=float),
        rolling_direction=np.ones(Nz, dtype=np.int8),
        roll_radial=np.array(radial, dtype=float),
        attached_ids=np.array(attached, dtype=np.int64),
        line_end=np.array(ends, dtype=np.int64),
        alpha_align=math.acos(k / (k + 1.0)),
        upper_group=UPPER_GROUP,
        lower_group=LOWER_GROUP,
        upper_ids=np.array([dev], dtype=np.int64),
        lower_ids=np.flatnonzero(gr == LOWER_GROUP).astype(np.int64),
        n_active_analytic=Nz,
        r=r,
        tau=float(tau),
        meta={
            "Nz": Nz,
            "k": k,
            "h_start": float(h_start),
            "side": side,
            "levels": lev,
            "device_id": dev,
            "device_radius": rd,
            "mu": float(mu),
            "E": float(E),
            # DEMParams choice of the drivers: no rows for kinematic-kinematic pairs
            # (wall bonds, device-wall overlaps): same motion, and the wall force needs no filtering
            "skip_kinematic_pairs": True,
        },
    )
