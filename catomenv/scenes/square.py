"""Square linear actuator, single- and double-window, any Nz x Nx (Sec. 2.3.1, Figs. 3, 4, 14).

Geometry (worked out from the text; lengths in m, lattice spacing 2r):

* Lattice sites ``(i, j, z)``, ``i, j`` in ``[-Nx, Nx]``, ``z`` in ``[0, Nz + 1]``, centre
  ``(2r i, 2r j, 2r z)``. Column ``(i, j)`` belongs to layer ``l = max(|i|, |j|)`` (the
  square ring at Chebyshev distance ``l``; ``l = 0`` is the central line).
* Frames: the top plane ``z = Nz + 1`` joins the even layers (with the central line) into
  the *upper* frame, the bottom plane ``z = 0`` joins the odd layers into the *lower*
  frame ("joining even and odd layers respectively"). The bottom plane is kinematic and
  fixed, the top plane kinematic and driven vertically: the measured wall.
* Windows: a column has windows iff ``i + j`` is odd. Every windowed column then faces
  full columns in all four directions ("the windows of one layer face a full column of
  modules of the adjacent layer, and conversely"), corners and the central line are full,
  and layer ``l`` has ``4 l`` windowed columns, so ``n_x = sum 4 l = 2 Nx (Nx + 1)``
  (Eq. (4)).
* Active modules of an upper-frame layer climb *up* the next layer towards the centre
  (lower frame) and push the module above them; those of a lower-frame layer climb *down*
  the upper-frame layer inside them and push the module below them. A row of active
  modules deactivates when it reaches the last module of its rolling line after
  ``dH = 2r`` (Sec. 3.1.1): upper-frame rows sit at ``z = Nz - 1 - k p``, lower-frame rows at
  ``z = 2 + k p`` (``k = 0 .. ceil((Nz - 1)/p) - 1``, ``p = 2`` single, ``3`` double), so
  both deactivate together and the count is ``n_x ceil((Nz - 1)/p)`` = n1(0) + n2(0) of
  Eqs. (4)-(5). In the double-window version the window's second, empty site is on the
  side away from the pushed module (Fig. 14: "red modules have empty space above them,
  yellow ones below").
* Materials (Sec. 3.3): 0 lower frame, 1 upper frame (STRONG with itself), 2 actives of
  upper-frame layers (WEAK with 0), 3 actives of lower-frame layers (WEAK with 1); no
  cohesion otherwise, so consecutive layers slide with friction.
* Indexes: along each layer they ascend in the rolling direction of the active modules
  of the layer outside it, with a base that decreases outwards, so that the rolling line
  (layer ``l - 1``) always carries the highest index among all neighbours of an active
  module of layer ``l`` (its own layer ``l`` and layer ``l + 1`` are lower). Planes and
  actives have index 0. This works whether the highest-index rule is taken over all
  neighbours (the paper's wording) or over the cohering ones only.
"""

from __future__ import annotations

import math

import numpy as np

from .. import defaults as D
from ..analytic import n_active_square
from ..errors import ConfigError
from ..physics.state import ACTIVE, FIXED, STRONG, WEAK, MaterialTable
from ..validation import check_choice
from .lattice import LOWER_GROUP, UPPER_GROUP, BodyList
from .scene import Scene

LOWER_FRAME = 0
UPPER_FRAME = 1
MAT_LOWER, MAT_UPPER, MAT_ACT_ON_LOWER, MAT_ACT_ON_UPPER = 0, 1, 2, 3


def window_period(window: str) -> int:
    """p of Eqs. (4)-(5): 2 for single windows, 3 for double windows."""
    return 2 if check_choice("window", window, ("single", "double")) == "single" else 3


def layer_frame(layer: int) -> int:
    """Frame of layer l: even layers (and the central line) upper, odd layers lower."""
    return UPPER_FRAME if layer % 2 == 0 else LOWER_FRAME


def active_levels(Nz: int, window: str, frame: int) -> list[tuple[int, int]]:
    """(level of the active module, level of the empty site or -1) of one windowed column."""
    p = window_period(window)
    n = -(-(Nz - 1) // p)
    out = []
    for k in range(n):
        if frame == UPPER_FRAME:
            a = Nz - 1 - k * p
            gap = a - 1
        else:
            a = 2 + k * p
            gap = a + 1
        if p == 2 or not (1 <= gap <= Nz):
            gap = -1
        out.append((a, gap))
    return out


def _index(layer: int, z: int, Nx: int, Nz: int) -> int:
    base = (Nx - layer) * (Nz + 3)
    outer_up = layer_frame(layer + 1) == UPPER_FRAME  # actives of layer l+1 climb up
    return base + 1 + (z if outer_up else Nz + 1 - z)


def _radial(i: int, j: int) -> np.ndarray:
    if abs(i) > abs(j):
        return np.array([math.copysign(1.0, i), 0.0, 0.0])
    return np.array([0.0, math.copysign(1.0, j), 0.0])


def build_square(
    Nz: int,
    Nx: int,
    window: str = "single",
    *,
    r: float = D.R_MODULE,
    tau: float = D.TAU_MODULE,
    E: float = D.E_MODULE,
    mu: float = D.MU_MODULE,
    ks_ratio: float = D.KS_RATIO,
    mass: float = D.MASS_MODULE,
    name: str | None = None,
) -> Scene:
    """Build the ``Nz x Nx`` square linear actuator (see the module docstring).

    Parameters: Nz (modules between the planes, >= 2), Nx (layers, >= 1), window
    (``single``/``double``), r (m), tau (N m), E (Pa), mu (-), ks_ratio (-), mass (kg).
    """
    Nz = D.BACKEND_SCENE["square"]["Nz"].check("Nz", Nz)
    Nx = D.SCENE["Nx"].check("Nx", Nx)
    window = check_choice("window", window, ("single", "double"))
    r = D.MODULE["r"].check("r", r)
    d = 2.0 * r
    bl = BodyList()
    ijz, ring = [], []
    # windowed sites: (i, j, z) -> active?/gap
    sites = {}
    for i in range(-Nx, Nx + 1):
        for j in range(-Nx, Nx + 1):
            layer = max(abs(i), abs(j))
            if (i + j) % 2 == 1:
                for a, gap in active_levels(Nz, window, layer_frame(layer)):
                    sites[(i, j, a)] = "active"
                    if gap >= 0:
                        sites[(i, j, gap)] = "gap"
    ids = {}
    for z in range(Nz + 2):
        for i in range(-Nx, Nx + 1):
            for j in range(-Nx, Nx + 1):
                layer = max(abs(i), abs(j))
                pos = (d * i, d * j, d * z)
                kind = sites.get((i, j, z))
                if z == 0 or z == Nz + 1:
                    upper = z == Nz + 1
                    fr = UPPER_FRAME if upper else LOWER_FRAME
                    ids[(i, j, z)] = bl.add(
                        pos,
                        role=FIXED,
                        material=MAT_UPPER if upper else MAT_LOWER,
                        index=0,
                        frame=fr,
                        group=UPPER_GROUP if upper else LOWER_GROUP,
                        dynamic=False,
                        tag="plane",
                    )
                    ring.append(-1)
                elif kind == "gap":
                    continue
                elif kind == "active":
                    fr = layer_frame(layer)
                    ids[(i, j, z)] = bl.add(
                        pos,
                        role=ACTIVE,
                        material=MAT_ACT_ON_LOWER if fr == UPPER_FRAME else MAT_ACT_ON_UPPER,
                        index=0,
                        frame=-1,
                        group=-1,
                        dynamic=True,
                        tag="active",
                    )
                    ring.append(layer)
                else:
                    fr = layer_frame(layer)
                    ids[(i, j, z)] = bl.add(
                        pos,
                        role=FIXED,
                        material=MAT_UPPER if fr == UPPER_FRAME else MAT_LOWER,
                        index=_index(layer, z, Nx, Nz),
                        frame=fr,
                        group=-1,
                        dynamic=True,
                        tag="layer",
                    )
                    ring.append(layer)
                ijz.append((i, j, z))
    bodies = bl.build(r, mass, E, ks_ratio, mu)
    mats = MaterialTable.from_pairs(
        4,
        {
            (MAT_LOWER, MAT_LOWER): STRONG,
            (MAT_UPPER, MAT_UPPER): STRONG,
            (MAT_ACT_ON_LOWER, MAT_LOWER): WEAK,
            (MAT_ACT_ON_UPPER, MAT_UPPER): WEAK,
        },
    )
    # active modules in a fixed order: by layer, then level, then column
    act = [(k, v) for k, v in sites.items() if v == "active"]
    act.sort(key=lambda kv: (max(abs(kv[0][0]), abs(kv[0][1])), kv[0][2], kv[0][0], kv[0][1]))
    active_ids, axes, dirs, radial, attached, ends = [], [], [], [], [], []
    zhat = np.array([0.0, 0.0, 1.0])
    for (i, j, z), _ in act:
        layer = max(abs(i), abs(j))
        e_r = _radial(i, j)
        up = layer_frame(layer) == UPPER_FRAME
        axis = np.cross(e_r, zhat) if up else np.cross(zhat, e_r)
        inner = (i - int(e_r[0]), j - int(e_r[1]), z)
        if inner not in ids or sites.get(inner) is not None:
            raise ConfigError(f"square builder: active module at {(i, j, z)} has no rolling line")
        active_ids.append(ids[(i, j, z)])
        axes.append(axis)
        dirs.append(1 if up else -1)
        radial.append(e_r)
        attached.append((ids[inner], -1))
        ends.append((ids[(inner[0], inner[1], Nz if up else 1)], -1))
    n_an = n_active_square(Nz, Nx, 1 if window == "single" else 2)
    if len(active_ids) != n_an:
        raise ConfigError(
            f"square builder: {len(active_ids)} active modules, Eqs. (4)-(5) give {n_an}"
        )
    g = bodies.group
    return Scene(
        name=name or f"square_{Nz}x{Nx}_{window}",
        kind="square",
        bodies=bodies,
        materials=mats,
        active_ids=np.array(active_ids, dtype=np.int64),
        torque_axis=np.array(axes, dtype=float).reshape(-1, 3),
        rolling_direction=np.array(dirs, dtype=np.int8),
        roll_radial=np.array(radial, dtype=float).reshape(-1, 3),
        attached_ids=np.array(attached, dtype=np.int64).reshape(-1, 2),
        line_end=np.array(ends, dtype=np.int64).reshape(-1, 2),
        alpha_align=math.acos(0.5),
        upper_group=UPPER_GROUP,
        lower_group=LOWER_GROUP,
        upper_ids=np.flatnonzero(g == UPPER_GROUP).astype(np.int64),
        lower_ids=np.flatnonzero(g == LOWER_GROUP).astype(np.int64),
        n_active_analytic=n_an,
        r=r,
        tau=float(tau),
        meta={
            "Nz": Nz,
            "Nx": Nx,
            "window": window,
            "p": window_period(window),
            "n_x": 2 * Nx * (Nx + 1),
            "ijz": np.array(ijz, dtype=np.int64),
            "layer": np.array(ring, dtype=np.int64),
            "mu": float(mu),
            "E": float(E),
            # DEMParams choice of the drivers: no rows for kinematic-kinematic pairs (frame
            # bonds, E-O contacts; they carry exactly zero force): same motion and forces
            "skip_kinematic_pairs": True,
        },
    )
