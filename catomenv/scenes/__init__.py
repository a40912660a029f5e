"""Scene builders: config -> :class:`Scene` (bodies, materials, metadata). They do not step.

* :func:`build_m1` -- the M-I primitive of Appendix A.1 (:mod:`.primitives`);
* :func:`build_m2`, :func:`build_m4`, :func:`build_m5` -- the primitives M-II, M-IV, M-V
  of Sec. 2.2 (our reading of Fig. 2, :mod:`.primitives`); M-III is the pump with Nz = 2;
* :func:`build_square` -- the square linear actuator, single/double window (:mod:`.square`);
* :func:`build_pump` -- the one-column pump with counter-rotating modules (:mod:`.pump`);
* :func:`build_scene` -- dispatch on a validated :class:`catomenv.config.Config`.
"""

from __future__ import annotations

from .lattice import LOWER_GROUP, UPPER_GROUP, min_gap, touching_pairs
from .primitives import build_m1, build_m2, build_m4, build_m5, mi_local_h
from .pump import build_pump
from .scene import Scene
from .square import build_square


def build_scene(cfg) -> Scene:
    """Build the scene of a :class:`catomenv.config.Config` (mass times dem.mass_scale)."""
    sc, mo = cfg.scene, cfg.module
    common = dict(
        r=sc.r,
        tau=cfg.actuation.tau,
        E=mo.E,
        mu=mo.mu,
        ks_ratio=mo.ks_ratio,
        mass=mo.mass * cfg.dem.mass_scale,
    )
    if sc.kind == "primitive_m1":
        return build_m1(
            sc.h_start_r * sc.r,
            column_below=sc.column_below,
            column_above=sc.column_above,
            name=cfg.name,
            **common,
        )
    if sc.kind == "primitive_m2":
        return build_m2(sc.h_start_r * sc.r, column_above=sc.column_above, name=cfg.name,
                        **common)  # fmt: skip
    if sc.kind == "primitive_m4":
        return build_m4(sc.h_start_r * sc.r, name=cfg.name, **common)
    if sc.kind == "primitive_m5":
        return build_m5(column_above=sc.column_above, name=cfg.name, **common)
    if sc.kind == "square":
        return build_square(sc.Nz, sc.Nx, sc.window, name=cfg.name, **common)
    return build_pump(
        sc.Nz,
        h_start=sc.h_start_r * sc.r,
        column_below=sc.column_below,
        column_above=sc.column_above,
        planar=sc.planar,
        name=cfg.name,
        **common,
    )


__all__ = [
    "Scene",
    "build_m1",
    "build_m2",
    "build_m4",
    "build_m5",
    "build_square",
    "build_pump",
    "build_scene",
    "mi_local_h",
    "min_gap",
    "touching_pairs",
    "LOWER_GROUP",
    "UPPER_GROUP",
]
