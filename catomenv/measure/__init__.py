"""Measurement programs on the DEM: quasi-static forces (Sec. 4.1), efficiency, stresses.

* :mod:`.quasistatic` -- the lifting and lifting-plus-yield programs of Fig. 7;
* :mod:`.efficiency` -- eta = W_out / W_in of Eqs. (8)-(9) from a measured curve;
* :mod:`.stress` -- per-module sigma_zz maps (Figs. 13, 15, 20).
"""

from __future__ import annotations

import csv
import time
from pathlib import Path

import numpy as np


def measure_curve(cfg, progress: bool = False) -> tuple[dict[str, np.ndarray], dict]:
    """Run the config's loading program at ``cfg.fidelity``; return (columns, info).

    Columns (SI): ``dH_m``, ``lifting_N``, ``yield_N`` and ``dH_yield_m`` (NaN for the
    lifting-only program), the analytic values alongside (``analytic_lifting_N``,
    ``analytic_yield_N``, ``analytic_frictionless_N``; Eqs. (1)-(7), (16)), for the M-I
    primitive ``h_m``, plus convergence flags and DEM steps per point, and ``yield_wedged``
    (1 where the compressed structure did not yield but stored the wall's work
    elastically: wedged by friction, the rigid model's ``inf``). ``info`` holds the
    scene counts, dt (s), total steps and wall time (s).
    """
    from ..fidelity.select import run_at_fidelity
    from ..scenes import build_scene
    from .quasistatic import analytic_columns

    fidelity = getattr(cfg, "fidelity", "elastic")
    if fidelity == "rigid-frames":
        from ..fidelity.rigid_frames import scene_from_config

        scene = scene_from_config(cfg)
    else:
        scene = build_scene(cfg)
    t0 = time.perf_counter()
    curve = run_at_fidelity(cfg, fidelity, progress=progress, scene=scene)
    wall = time.perf_counter() - t0
    a = curve.arrays()
    n = a["dH_m"].size
    if "yield_N" not in a:
        a["dH_yield_m"] = np.full(n, np.nan)
        a["yield_N"] = np.full(n, np.nan)
    has_y = bool(np.isfinite(a["dH_yield_m"]).any())
    an = analytic_columns(cfg, a["dH_m"], a["dH_yield_m"] if has_y else None)
    cols = {"dH_m": a["dH_m"]}
    if "h_m" in an:
        cols["h_m"] = an["h_m"]
    cols["lifting_N"] = a["lifting_N"]
    cols["yield_N"] = a["yield_N"]
    cols["dH_yield_m"] = a["dH_yield_m"]
    if "h_yield_m" in an:
        cols["h_yield_m"] = an["h_yield_m"]
    cols["analytic_lifting_N"] = an["analytic_lifting_N"]
    cols["analytic_yield_N"] = an.get("analytic_yield_N", np.full(n, np.nan))
    cols["analytic_frictionless_N"] = an["analytic_frictionless_N"]
    cols["lifting_converged"] = a["lifting_converged"].astype(int)
    cols["lifting_steps"] = a["lifting_steps"]
    if "yield_steps" in a:
        cols["yield_converged"] = a["yield_converged"].astype(int)
        cols["yield_steps"] = a["yield_steps"]
        cols["yield_wedged"] = a["yield_wedged"].astype(int)
    info = {
        **scene.summary(),
        "fidelity": fidelity,
        "dt_s": curve.dt,
        "steps": curve.steps,
        "wall_s": wall,
        "points": n + (n if has_y else 0),
    }
    return cols, info


def write_csv(path: str | Path, cols: dict[str, np.ndarray]) -> None:
    """Write equal-length columns as CSV (header = keys; floats with 10 significant digits)."""
    keys = list(cols)
    n = len(next(iter(cols.values()))) if cols else 0
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(keys)
        for k in range(n):
            row = []
            for key in keys:
                v = cols[key][k]
                row.append(f"{v:.10g}" if isinstance(v, (float, np.floating)) else str(v))
            w.writerow(row)


def read_csv(path: str | Path) -> dict[str, np.ndarray]:
    """Read a CSV written by :func:`write_csv` into float arrays."""
    with open(path) as fh:
        rows = list(csv.reader(fh))
    keys, data = rows[0], rows[1:]
    return {k: np.array([float(r[i]) for r in data]) for i, k in enumerate(keys)}


#: the rigid reference of each scene kind, as named in plots
REFERENCE_LABEL = {
    "primitive_m1": "Eq. (16)",
    "square": "Eqs. (1)-(5)",
    "pump": "Eqs. (6)-(7), (25)",
    "primitive_m2": "rigid linkage",
    "primitive_m4": "rigid linkage",
    "primitive_m5": "rigid linkage",
}


def plot_curve(path: str | Path, cols: dict, title: str, r: float, kind: str = "") -> None:
    """force.png: measured lifting/yield forces (uN) against dH/r with the rigid reference of
    the scene ``kind`` overlaid (:data:`REFERENCE_LABEL`; "analytic" if unknown)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.2))
    x = cols["dH_m"] / r
    ref = REFERENCE_LABEL.get(kind, "analytic")
    ax.plot(x, cols["analytic_lifting_N"] * 1e6, "b-", lw=1.2, label=f"{ref}, lifting")
    if np.isfinite(cols["analytic_yield_N"]).any():
        ay = np.where(np.isfinite(cols["analytic_yield_N"]), cols["analytic_yield_N"], np.nan)
        ax.plot(cols["dH_yield_m"] / r, ay * 1e6, "m-", lw=1.2, label=f"{ref}, yield")
    ax.plot(x, cols["analytic_frictionless_N"] * 1e6, "k-", lw=0.8, label=f"{ref}, mu = 0")
    ax.plot(x, cols["lifting_N"] * 1e6, "b.--", ms=4, label="DEM lifting")
    if np.isfinite(cols["yield_N"]).any():
        ax.plot(cols["dH_yield_m"] / r, cols["yield_N"] * 1e6, "m.--", ms=4, label="DEM yield")
    top = np.nanmax(np.where(np.isfinite(cols["analytic_frictionless_N"]),
                             cols["analytic_frictionless_N"], np.nan)) * 1e6  # fmt: skip
    if np.isfinite(top) and top > 0:
        ax.set_ylim(bottom=min(0.0, np.nanmin(cols["lifting_N"]) * 1e6), top=2.0 * top)
    ax.set_xlabel("elongation dH / r")
    ax.set_ylabel("force (uN)")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


__all__ = ["measure_curve", "write_csv", "read_csv", "plot_curve", "REFERENCE_LABEL"]
