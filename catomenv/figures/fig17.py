"""Fig. 17: lifting force of the Nz = 10 pump (mu = 0.04) for three Young's moduli.

``configs/pump_nz10.yaml`` at E = 1, 10, 100 MPa (the paper does not print its three
values), one elongation cycle, against Eqs. (6)-(7). The sawtooth teeth (force drops) are
counted on the DEM and on the analytic curve sampled at the same points (points exactly
at a breakpoint of the rigid model left out, :func:`near_breakpoints`); a shorter column
(Nz = 4) shows that the number of teeth follows Nz.
"""

from __future__ import annotations

import numpy as np

from .. import analytic as an
from ..measure import mark_statuses, write_csv
from ..measure.efficiency import curve_efficiency
from ._dem import add_status_column, base_config, long_table, plt, rel_dev, run_many, status_summary

TITLE = "Fig. 17: pump actuator Nz = 10, mu = 0.04, DEM for three E vs analytic sawtooth"


def count_teeth(f, drop=0.1) -> int:
    """Number of sudden drops: F[k+1] < (1 - drop) F[k] (the teeth of the sawtooth)."""
    f = np.asarray(f, dtype=float)
    ok = np.isfinite(f[1:]) & np.isfinite(f[:-1])
    return int(np.sum(ok & (f[1:] < (1.0 - drop) * f[:-1])))


def near_breakpoints(dH, r: float, Nz: int, tol: float, h_start: float = 0.0) -> np.ndarray:
    """Mask of the elongations dH (m) whose local h (Eq. (7)) lies within tol (m) of a
    breakpoint of Eqs. (25)-(30) inside the cycle (:func:`catomenv.analytic.pump_breakpoints`:
    reattachments and sliding-direction flips). At a flip the sliding velocity is zero and
    the rigid force jumps between its two one-sided limits: any force between them is an
    equilibrium (static friction inside the cone), so a point sampled exactly there says
    nothing about either branch (measured: -13.6 % at dH = 2r, h = 0, Nz = 4, while the
    points 0.02 r either side are within 2e-4)."""
    h = an.pump_h(np.asarray(dH, dtype=float) + h_start, r)
    b = an.pump_breakpoints(r, Nz)
    if b.size == 0:
        return np.zeros(h.shape, dtype=bool)
    return np.min(np.abs(h[:, None] - b[None, :]), axis=1) <= tol


def run(out_dir, quick: bool = False) -> list[dict]:
    base = base_config("pump_nz10")
    prog = {"program.n_points": 21} if quick else {}
    Es = (10e6, 100e6) if quick else (1e6, 10e6, 100e6)
    jobs = [(f"Nz10_E{E / 1e6:g}MPa", base.with_overrides({"module.E": E, **prog})) for E in Es]
    jobs.append(("Nz4_E100MPa", base.with_overrides({"scene.Nz": 4, **prog})))
    res = run_many([c for _, c in jobs])
    runs = [(lab, cfg, c) for (lab, cfg), (c, _) in zip(jobs, res)]
    write_csv(out_dir / "fig17.csv", long_table(runs))
    r = base.scene.r
    p = plt()
    fig, ax = p.subplots(figsize=(7.5, 4.2))
    dd = np.linspace(0, 2 * r, 801)
    ax.plot(dd / r, an.pump_force(dd, r, base.actuation.tau, 10, base.module.mu) * 1e6, "k-",
            lw=1, label="analytic Nz = 10")  # fmt: skip
    for (lab, _, c), st in zip(runs[:-1], ("b.--", "g.--", "r.--")):
        ax.plot(c["dH_m"] / r, c["lifting_N"] * 1e6, st, ms=3, label=f"DEM {lab}")
    for _lab, _cfg, c in runs:
        mark_statuses(ax, c, r)  # points that are not a converged quasi-static force
    ax.set_xlabel("dH / r")
    ax.set_ylabel("lifting force (uN)")
    ax.set_title(TITLE, fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out_dir / "fig17.png", dpi=120)
    p.close(fig)
    rows = []
    for (lab, cfg, c), (_, info) in zip(runs, res):
        dv = np.abs(rel_dev(c["lifting_N"], c["analytic_lifting_N"]))
        eta = curve_efficiency(cfg, c)
        # points exactly at a breakpoint are left out of the tooth count (both curves), and
        # the deviation is also reported away from the jumps (> 0.02 r), where the rigid
        # force is smooth
        at = near_breakpoints(c["dH_m"], r, cfg.scene.Nz, 1e-3 * r, cfg.scene.h_start_r * r)
        off = ~near_breakpoints(c["dH_m"], r, cfg.scene.Nz, 0.02 * r, cfg.scene.h_start_r * r)
        rows.append(
            {
                "run": lab,
                "teeth_dem": count_teeth(c["lifting_N"][~at]),
                "teeth_analytic_same_points": count_teeth(c["analytic_lifting_N"][~at]),
                "points_at_breakpoints": int(at.sum()),
                "jumps_analytic_exact": int(an.pump_breakpoints(r, cfg.scene.Nz).size),
                "median_dev_pct": 100 * float(np.nanmedian(dv)),
                "max_dev_pct": 100 * float(np.nanmax(dv)),
                "max_dev_pct_off_jumps": 100 * float(np.nanmax(dv[off])),
                "eta_dem": eta["eta_dem"],
                "eta_analytic": eta["eta_analytic"],
                "wall_s": info["wall_s"],
            }
        )
    if rows and "claim" in rows[0]:
        rows.append({"claim": "point status", "measured": status_summary(runs)})
    else:
        add_status_column(rows, runs)
    return rows
