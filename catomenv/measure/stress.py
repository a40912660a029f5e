"""Per-module vertical stress sigma_zz (Pa) maps, as Yade's bodyStressTensors (Figs. 13, 15, 20)."""

from __future__ import annotations

import numpy as np

from ..validation import check_real


def sigma_zz(driver) -> np.ndarray:
    """(N,) Pa: sigma_zz of every body of a :class:`QuasiStaticDriver`'s simulation.

    sigma = (1/V) sum_c f_c (x) l_c (Yade's sign: compression negative), V = 4/3 pi r^3.
    Contacts between two kinematic bodies are excluded (they exert nothing on the scene).
    """
    s = driver.sim.stress()[:, 2, 2]
    return np.asarray(s, dtype=float)


def square_section(scene, j: int = 1) -> np.ndarray:
    """Body ids of the square actuator's vertical section y = 2r j (all layers, both planes)."""
    ijz = scene.meta["ijz"]
    return np.flatnonzero(ijz[:, 1] == j)


def pump_section(scene) -> np.ndarray:
    """Body ids of the pump's section through the column axis (actives and front wall modules)."""
    b = scene.bodies
    keep = (b.radius < 2 * scene.r) & ((b.pos[:, 1] >= -1e-12) | (b.role == 1))
    return np.flatnonzero(keep)


def plot_map(ax, pos, values, active_mask, r, vmax=None, title=""):
    """Squares coloured by sigma_zz (kPa) at (x, z)/r, dots on active modules."""
    v = np.asarray(values) / 1e3
    vmax = vmax or float(np.nanmax(np.abs(v))) or 1.0
    sc = ax.scatter(pos[:, 0] / r, pos[:, 2] / r, c=v, cmap="coolwarm", vmin=-vmax, vmax=vmax,
                    marker="s", s=120, edgecolors="none")  # fmt: skip
    ax.scatter(pos[active_mask, 0] / r, pos[active_mask, 2] / r, c="k", s=6)
    ax.set_aspect("equal")
    ax.set_xlabel("x / r")
    ax.set_ylabel("z / r")
    ax.set_title(title, fontsize=9)
    return sc


#: largest lifting increment (units of r) on the way to a stress-map elongation
MAX_INCREMENT_R = 0.1


def stress_maps(cfg, dH_list, section=None, max_increment_r: float = MAX_INCREMENT_R):
    """Relax the config's scene at each elongation of dH_list (m, increasing); return a list
    of (dH, sigma_zz (N,), positions (N,3)) and the scene.

    Each elongation is reached by lifting increments (Sec. 4.1, Fig. 7 A-D) of at most
    ``max_increment_r * r``: one big increment leaves a path-dependent, partly
    friction-locked state (pump Nz = 10, mu = 0.04, 0 -> r/2 in one increment: lifting
    force +29 % off Eq. (6); in increments of 0.02-0.25 r: within 2e-4).
    """
    from .quasistatic import driver_from_config

    max_increment_r = check_real("max_increment_r", max_increment_r, 0.0, 2.0, lo_open=True)
    drv = driver_from_config(cfg)
    a = drv.approach
    step = max_increment_r * cfg.scene.r
    drv.relax(10 * a.unbalanced_tol, 10 * a.force_rtol)
    out = []
    for d in dH_list:
        dz = d - drv.dH
        if dz > 0:
            while d - drv.dH > 1e-9 * step:
                drv.increment(min(step, d - drv.dH))
        else:
            drv.relax(a.unbalanced_tol, a.force_rtol)
        out.append((drv.dH, sigma_zz(drv), drv.sim.bodies.pos.copy()))
    return out, drv.scene
