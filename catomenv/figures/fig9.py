"""Fig. 9: 8x2 single-window actuator, E = 100 MPa, mu = 0.2 and 0.4, first two cycles."""

from __future__ import annotations

import numpy as np

from ..measure import mark_statuses, write_csv
from ._dem import (
    add_status_column,
    base_config,
    long_table,
    near_multiples,
    plt,
    rel_dev,
    run_many,
    status_summary,
)

TITLE = "Fig. 9: 8x2 single-window, E = 100 MPa, mu = 0.2 / 0.4, lifting and yield vs analytic"


def run(out_dir, quick: bool = False) -> list[dict]:
    base = base_config("square_8x2_single")
    prog = {"program.dH_end_r": 4.0, "program.n_points": 11 if quick else 21}
    jobs = [(f"mu{m:g}", base.with_overrides({"module.E": 100e6, "module.mu": m, **prog}))
            for m in (0.2, 0.4)]  # fmt: skip
    res = run_many([c for _, c in jobs])
    runs = [(lab, cfg, c) for (lab, cfg), (c, _) in zip(jobs, res)]
    write_csv(out_dir / "fig9.csv", long_table(runs))
    r = base.scene.r
    p = plt()
    fig, ax = p.subplots(figsize=(7.5, 4.2))
    for (lab, _, c), st in zip(runs, (":", "--")):
        ax.plot(c["dH_m"] / r, c["lifting_N"] * 1e6, "b" + st, label=f"DEM lifting {lab}")
        ax.plot(c["dH_yield_m"] / r, c["yield_N"] * 1e6, "m" + st, label=f"DEM yield {lab}")
        ax.plot(c["dH_m"] / r, c["analytic_lifting_N"] * 1e6, "b-", lw=0.7)
        ay = np.where(np.isfinite(c["analytic_yield_N"]), c["analytic_yield_N"], np.nan)
        ax.plot(c["dH_yield_m"] / r, ay * 1e6, "m-", lw=0.7)
    ax.plot(c["dH_m"] / r, c["analytic_frictionless_N"] * 1e6, "k-", lw=1, label="mu = 0")
    ax.set_ylim(0, 3 * np.nanmax(c["analytic_frictionless_N"]) * 1e6)
    for _lab, _cfg, c in runs:
        mark_statuses(ax, c, r)  # points that are not a converged quasi-static force
    ax.set_xlabel("dH / r")
    ax.set_ylabel("force (uN)")
    ax.set_title(TITLE, fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out_dir / "fig9.png", dpi=120)
    p.close(fig)
    rows = []
    for lab, _, c in runs:
        dv = np.abs(rel_dev(c["lifting_N"], c["analytic_lifting_N"]))
        near = near_multiples(c["dH_m"], r)
        rows.append({"run": lab,
                     "lifting_dev_near_2r_pct": 100 * float(np.nanmean(dv[near])),
                     "lifting_dev_elsewhere_pct": 100 * float(np.nanmean(dv[~near]))})  # fmt: skip
    if rows and "claim" in rows[0]:
        rows.append({"claim": "point status", "measured": status_summary(runs)})
    else:
        add_status_column(rows, runs)
    return rows
