"""Mechanical energy conversion efficiency eta = W_out / W_in, Eqs. (8)-(9), from DEM curves."""

from __future__ import annotations

import numpy as np

from .. import analytic as an
from ..errors import ConfigError


def cycle_efficiency(dH, lifting, n_active: int, tau: float, dphi: float, r: float) -> float:
    """eta (-) over the first elongation cycle dH in [0, 2r]: Eqs. (8)-(9).

    ``W_out = int_0^{2r} F/n_active d(dH)`` by the trapezoid rule on the measured points
    (dH in m, increasing; lifting in N), ``W_in = tau * dphi`` (dphi = 2 pi/3 for the square
    actuator, 4 arcsin(sqrt(3)/3) for the pump, Sec. 4.2 and 4.4).
    """
    d = np.asarray(dH, dtype=float)
    f = np.asarray(lifting, dtype=float)
    if n_active < 1:
        raise ConfigError(f"n_active must be >= 1, got {n_active}")
    sel = (d >= -1e-12 * r) & (d <= 2.0 * r * (1 + 1e-9)) & np.isfinite(f)
    if sel.sum() < 2:
        raise ConfigError("need at least two measured points with dH in [0, 2r]")
    return an.efficiency(d[sel], f[sel] / n_active, tau, dphi)


def analytic_sampled_efficiency(cfg, dH) -> float:
    """The rigid-model eta sampled at the same points and integrated the same way (-)."""
    from ..measure.quasistatic import analytic_columns

    sc = cfg.scene
    f = analytic_columns(cfg, np.asarray(dH))["analytic_lifting_N"]
    n = (an.n_active_square(sc.Nz, sc.Nx, sc.window_int) if sc.kind == "square" else
         sc.Nz if sc.kind == "pump" else 1)  # fmt: skip
    dphi = an.DPHI_PUMP if sc.kind == "pump" else an.DPHI_SQUARE
    return cycle_efficiency(dH, f, n, cfg.actuation.tau, dphi, sc.r)


def curve_efficiency(cfg, cols: dict) -> dict:
    """eta of a measured curve (DEM), of the rigid model on the same points and exactly."""
    sc = cfg.scene
    if sc.kind == "square":
        n = an.n_active_square(sc.Nz, sc.Nx, sc.window_int)
        dphi = an.DPHI_SQUARE
        exact = an.efficiency_square(sc.r, cfg.actuation.tau, sc.Nz, sc.Nx, cfg.module.mu,
                                     sc.window_int)  # fmt: skip
    elif sc.kind == "pump":
        n, dphi = sc.Nz, an.DPHI_PUMP
        exact = an.efficiency_pump(sc.r, cfg.actuation.tau, sc.Nz, cfg.module.mu)
    else:
        raise ConfigError(f"efficiency is defined for square and pump scenes, not {sc.kind!r}")
    st = cols.get("lifting_status")
    # an indeterminate point has no unique force (lifting_N NaN): the cycle integral uses
    # the program's value there (lifting_measured_N), and n_indeterminate says how many
    f = cols["lifting_measured_N"] if st is not None else cols["lifting_N"]
    out = {
        "eta_dem": cycle_efficiency(cols["dH_m"], f, n, cfg.actuation.tau, dphi, sc.r),
        "eta_analytic_sampled": analytic_sampled_efficiency(cfg, cols["dH_m"]),
        "eta_analytic": float(exact),
    }
    if st is not None:
        cyc = np.asarray(cols["dH_m"]) <= 2.0 * sc.r * (1 + 1e-9)
        for s in ("refined", "locked", "indeterminate", "budget", "jammed"):
            out[f"n_{s}"] = int(np.sum((st == s) & cyc))
    return out
