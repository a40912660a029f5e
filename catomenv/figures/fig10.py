"""Fig. 10: efficiency eta (Eqs. (8)-(9)) vs mu, 8x2 single-window for several E, 12x2 double.

Each point is one DEM lifting run over the first cycle dH in [0, 2r] (trapezoid rule on
the measured points; the analytic eta is given both exactly and sampled on the same points).
"""

from __future__ import annotations

import numpy as np

from ..measure import write_csv
from ..measure.efficiency import curve_efficiency
from ._dem import base_config, plt, run_many

TITLE = "Fig. 10: eta vs mu, 8x2 single-window (E = 50/100/200 MPa) and 12x2 double (100 MPa)"


def cycle_overrides(n_points: int) -> dict:
    return {"program.kind": "lifting", "program.dH_start_r": 0.0, "program.dH_end_r": 2.0,
            "program.n_points": n_points}  # fmt: skip


def run(out_dir, quick: bool = False) -> list[dict]:
    mus = (0.1, 0.3) if quick else (0.1, 0.2, 0.3, 0.4, 0.5)
    Es = (50e6, 200e6) if quick else (50e6, 100e6, 200e6)
    cyc = cycle_overrides(6 if quick else 11)
    single = base_config("square_8x2_single")
    double = base_config("square_12x2_double")
    jobs = []
    for E in Es:
        for m in mus:
            jobs.append(("single", E, m, single.with_overrides({"module.E": E, "module.mu": m,
                                                                **cyc})))  # fmt: skip
    for m in mus:
        jobs.append(("double", 100e6, m, double.with_overrides({"module.mu": m, **cyc})))
    res = run_many([j[3] for j in jobs])
    rows = []
    for (kind, E, m, cfg), (c, info) in zip(jobs, res):
        eta = curve_efficiency(cfg, c)
        rows.append({"design": kind, "E_MPa": E / 1e6, "mu": m, **eta, "wall_s": info["wall_s"]})
    keys = list(rows[0])
    write_csv(out_dir / "fig10.csv", {k: np.array([r[k] for r in rows]) for k in keys})
    p = plt()
    fig, ax = p.subplots(figsize=(6.5, 4.2))
    for E, st in zip(Es, ("o--", "s--", "^--")):
        rr = [r for r in rows if r["design"] == "single" and r["E_MPa"] == E / 1e6]
        ax.plot(
            [r["mu"] for r in rr], [r["eta_dem"] for r in rr], st, label=f"single E={E / 1e6:g}"
        )
    rr = [r for r in rows if r["design"] == "double"]
    ax.plot([r["mu"] for r in rr], [r["eta_dem"] for r in rr], "g^-", label="double 12x2 E=100")
    rr = [r for r in rows if r["design"] == "single" and r["E_MPa"] == Es[0] / 1e6]
    ax.plot([r["mu"] for r in rr], [r["eta_analytic"] for r in rr], "k^", label="analytic")
    ax.set_xlabel("mu")
    ax.set_ylabel("eta")
    ax.set_title(TITLE, fontsize=8)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out_dir / "fig10.png", dpi=120)
    p.close(fig)
    return rows
