"""Measurement programs on the DEM: quasi-static forces (Sec. 4.1), efficiency, stresses.

* :mod:`.quasistatic` -- the lifting and lifting-plus-yield programs of Fig. 7;
* :mod:`.adaptive` -- every point measured to a tolerance, with a status
  (:func:`catomenv.measure.adaptive.measure_point`), from the diagnostics of
  :mod:`.diagnose` (friction mobilisation, balance) and :mod:`.equilibrium` (uniqueness);
* :mod:`.snapshot` -- a point's final state as VTK PolyData and a PNG;
* :mod:`.efficiency` -- eta = W_out / W_in of Eqs. (8)-(9) from a measured curve;
* :mod:`.stress` -- per-module sigma_zz maps (Figs. 13, 15, 20).
"""

from __future__ import annotations

import csv
import time
from pathlib import Path

import numpy as np


def measure_curve(
    cfg, progress: bool = False, snapshots=None
) -> tuple[dict[str, np.ndarray], dict]:
    """Run the config's loading program at ``cfg.fidelity``; return (columns, info).

    Columns (SI): ``dH_m``, ``lifting_N``, ``yield_N`` and ``dH_yield_m`` (NaN for the
    lifting-only program), the analytic values alongside (``analytic_lifting_N``,
    ``analytic_yield_N``, ``analytic_frictionless_N``; Eqs. (1)-(7), (16)), for the M-I
    primitive ``h_m``, plus convergence flags and DEM steps per point, and ``yield_wedged``
    (1 where the compressed structure did not yield but stored the wall's work
    elastically: wedged by friction, the rigid model's ``inf``), and the evidence of
    every point of the self-checking program (:mod:`catomenv.measure.adaptive`;
    :func:`catomenv.measure.quasistatic.point_columns`): ``lifting_status`` (converged |
    refined | locked | indeterminate | wedged | jammed | budget), ``lifting_measured_N`` (the
    program's force; ``lifting_N`` is NaN where indeterminate), ``lifting_estimate_rel``,
    the settings used (``lifting_level``, ``lifting_speed_m_per_s``, ``lifting_creep_s0``,
    ``lifting_creep_steps``) and the diagnostics (``lifting_unbalanced_rel``,
    ``lifting_mobilisation_min``, ``lifting_n_unmobilised``, ``lifting_n_reversed``,
    ``lifting_friction_deficit_rel``, ``lifting_wall_contacts``, ``lifting_unique``,
    ``lifting_range_lo_N``, ``lifting_range_hi_N``), the same with ``yield_``.
    ``info`` holds the scene counts, dt (s), total steps, wall time (s) and the number of
    points per status. ``snapshots``: a callback ``(drv, point, kind, k)`` run after each
    DEM point (:class:`catomenv.measure.snapshot.SnapshotWriter`).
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
    curve = run_at_fidelity(cfg, fidelity, progress=progress, scene=scene, on_point=snapshots)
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
    # the evidence of every point (catomenv.measure.adaptive): status, estimate, settings,
    # diagnostics; yield columns are NaN / "" for the lifting-only program
    for prefix in ("lifting", "yield"):
        for k, v in a.items():
            if k.startswith(prefix + "_") and k not in cols and k != f"{prefix}_N":
                cols[k] = v
    if "yield_status" not in cols and "lifting_status" in cols:
        for k in [k for k in cols if k.startswith("lifting_") and k not in LIFTING_ONLY]:
            name = "yield_" + k[len("lifting_"):]
            if name not in cols:
                v = cols[k]
                cols[name] = (np.full(n, "", dtype=object) if v.dtype == object
                              else np.full(n, np.nan))  # fmt: skip
    info = {
        **scene.summary(),
        "fidelity": fidelity,
        "dt_s": curve.dt,
        "steps": curve.steps,
        "wall_s": wall,
        "points": n + (n if has_y else 0),
        **status_counts(cols),
    }
    return cols, info


#: lifting columns with no yield counterpart to pad (measure_curve)
LIFTING_ONLY = ("lifting_converged", "lifting_steps")


def status_counts(cols: dict) -> dict[str, int]:
    """{"lifting_<status>": count, "yield_<status>": count} over the measured points."""
    out = {}
    for prefix in ("lifting", "yield"):
        st = cols.get(f"{prefix}_status")
        if st is None:
            continue
        for s in np.unique([x for x in st if x]):
            out[f"{prefix}_{s}"] = int(np.sum(st == s))
    return out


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
    """Read a CSV written by :func:`write_csv`: float arrays, and object arrays of strings
    for the columns that are not numbers (``*_status``, ``run``)."""
    with open(path) as fh:
        rows = list(csv.reader(fh))
    keys, data = rows[0], rows[1:]
    out = {}
    for i, k in enumerate(keys):
        col = [r[i] for r in data]
        try:
            out[k] = np.array([float(x) for x in col])
        except ValueError:
            out[k] = np.array(col, dtype=object)
    return out


#: the rigid reference of each scene kind, as named in plots
REFERENCE_LABEL = {
    "primitive_m1": "Eq. (16)",
    "square": "Eqs. (1)-(5)",
    "pump": "Eqs. (6)-(7), (25)",
    "primitive_m2": "rigid linkage",
    "primitive_m4": "rigid linkage",
    "primitive_m5": "rigid linkage",
}


#: how plots mark the points that are not a converged quasi-static force
STATUS_MARKERS = {
    "indeterminate": ("x", "tab:red", "indeterminate (range of equilibria)"),
    "budget": ("o", "tab:orange", "not converged (budget)"),
    "locked": ("D", "tab:olive", "locked (friction holds; force unique)"),
    "jammed": ("s", "tab:gray", "jammed (no wall contact)"),
    "wedged": ("^", "tab:purple", "wedged"),
}


def mark_statuses(ax, cols: dict, r: float, scale: float = 1e6) -> None:
    """Overlay markers on the points whose status is not converged/refined, at the
    program's value (``*_measured_N``), in units of ``1/scale`` N (uN by default)."""
    for prefix, xkey in (("lifting", "dH_m"), ("yield", "dH_yield_m")):
        st = cols.get(f"{prefix}_status")
        if st is None:
            continue
        y = cols.get(f"{prefix}_measured_N", cols.get(f"{prefix}_N"))
        seen = set(ax.get_legend_handles_labels()[1])
        for status, (m, color, label) in STATUS_MARKERS.items():
            sel = np.asarray(st == status, dtype=bool)
            if sel.any():
                text = f"{prefix}: {label}"
                ax.plot(cols[xkey][sel] / r, y[sel] * scale, m, color=color, mfc="none", ms=8,
                        label=None if text in seen else text)  # fmt: skip
                seen.add(text)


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
    mark_statuses(ax, cols, r)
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


__all__ = [
    "measure_curve",
    "write_csv",
    "read_csv",
    "plot_curve",
    "mark_statuses",
    "status_counts",
    "REFERENCE_LABEL",
    "STATUS_MARKERS",
]
