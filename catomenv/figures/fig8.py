"""Fig. 8: force-elongation of the 8x2 single-window square actuator (DEM vs Eq. (1)).

Runs ``configs/square_8x2_single.yaml`` (mu = 0.2) at E = 200 and 50 MPa (lifting and
yield) and frictionless at E = 200 MPa, and compares with the analytic F_sq of Eqs. (1)-(5).
"""

from __future__ import annotations

import numpy as np

from .. import analytic as an
from ..measure import mark_statuses, write_csv
from ._dem import base_config, long_table, near_multiples, plt, rel_dev, run_many, status_summary

TITLE = "Fig. 8: 8x2 single-window square actuator, DEM vs analytic, mu = 0.2, E = 200/50 MPa"


def configs(quick: bool):
    base = base_config("square_8x2_single")
    prog = {"program.n_points": 11, "program.dH_end_r": 4.0} if quick else {}
    return [
        ("E200_mu0.2", base.with_overrides({"module.E": 200e6, **prog})),
        ("E50_mu0.2", base.with_overrides({"module.E": 50e6, **prog})),
        (
            "E200_mu0",
            base.with_overrides(
                {"module.E": 200e6, "module.mu": 0.0, "program.kind": "lifting", **prog}
            ),
        ),  # fmt: skip
    ]


def run(out_dir, quick: bool = False) -> list[dict]:
    jobs = configs(quick)
    res = run_many([c for _, c in jobs])
    runs = [(lab, cfg, c) for (lab, cfg), (c, _) in zip(jobs, res)]
    write_csv(out_dir / "fig8.csv", long_table(runs))
    r = jobs[0][1].scene.r
    p = plt()
    fig, ax = p.subplots(figsize=(8, 4.5))
    c0 = runs[0][2]
    ax.plot(c0["dH_m"] / r, c0["analytic_lifting_N"] * 1e6, "b-", lw=1, label="analytic lifting")
    ay = np.where(np.isfinite(c0["analytic_yield_N"]), c0["analytic_yield_N"], np.nan)
    ax.plot(c0["dH_yield_m"] / r, ay * 1e6, "m-", lw=1, label="analytic yield")
    ax.plot(c0["dH_m"] / r, c0["analytic_frictionless_N"] * 1e6, "k-", lw=1, label="analytic mu=0")
    for (lab, _, c), st in zip(runs, ("--", ":", "-.")):
        ax.plot(c["dH_m"] / r, c["lifting_N"] * 1e6, "b" + st if "mu0." in lab else "k" + st,
                label=f"DEM lifting {lab}")  # fmt: skip
        if np.isfinite(c["yield_N"]).any():
            ax.plot(c["dH_yield_m"] / r, c["yield_N"] * 1e6, "m" + st, label=f"DEM yield {lab}")
    ax.set_ylim(0, 2.5 * np.nanmax(c0["analytic_frictionless_N"]) * 1e6)
    for _lab, _cfg, c in runs:
        mark_statuses(ax, c, r)  # points that are not a converged quasi-static force
    ax.set_xlabel("dH / r")
    ax.set_ylabel("force (uN)")
    ax.set_title("Fig. 8: 8x2 single-window square actuator")
    ax.legend(fontsize=7, ncol=2)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out_dir / "fig8.png", dpi=120)
    p.close(fig)

    info = {lab: i for (lab, _), (_, i) in zip(jobs, res)}
    rows = []
    c = runs[2][2]
    d = np.abs(rel_dev(c["lifting_N"], c["analytic_frictionless_N"]))
    rows.append({"claim": "frictionless DEM matches analytic F_sq (Eq. 1)",
                 "measured": f"median |dev| {100 * np.nanmedian(d):.2f} %, "
                             f"max {100 * np.nanmax(d):.1f} % at dH/r = "
                             f"{c['dH_m'][np.nanargmax(d)] / r:.2f}"})  # fmt: skip
    for lab, _, c in runs[:2]:
        fl = c["analytic_frictionless_N"]
        ok = np.isfinite(c["yield_N"])
        order = (c["lifting_N"][ok] < fl[ok]) & (fl[ok] < c["yield_N"][ok])
        rows.append({"claim": f"{lab}: lifting < frictionless < yield",
                     "measured": f"{int(order.sum())}/{int(ok.sum())} points"})  # fmt: skip
    cfg0 = jobs[0][1]
    sc = cfg0.scene
    for lab, _, c in runs[:2]:
        dv = np.abs(rel_dev(c["lifting_N"], c["analytic_lifting_N"]))
        dy = np.abs(rel_dev(c["yield_N"], c["analytic_yield_N"]))
        near = near_multiples(c["dH_m"], r)
        # group 2 (after the last fixed module) is a separate departure: see the docs
        _, n2 = an.n_groups(np.maximum(c["dH_m"], 0), r, sc.Nz, sc.Nx, sc.window_int)
        mid = ~near & (n2 == 0)
        rows.append({"claim": f"{lab}: discrepancy near multiples of 2r (+-0.3 r)",
                     "measured": f"lifting mean |dev| near {100 * np.nanmean(dv[near]):.1f} % "
                                 f"(max {100 * np.nanmax(dv[near]):.1f} %) vs mid-cycle "
                                 f"{100 * np.nanmean(dv[mid]):.1f} %; yield near "
                                 f"{100 * np.nanmean(dy[near]):.1f} % (max "
                                 f"{100 * np.nanmax(dy[near]):.1f} %) vs mid-cycle "
                                 f"{100 * np.nanmean(dy[mid]):.1f} %"})  # fmt: skip
        wide = near & ((dv > 0.05) | (dy > 0.05))
        rows.append({"claim": f"{lab}: width of the discrepancy",
                     "measured": f"{int(wide.sum())}/{int(near.sum())} points near 2r multiples "
                                 f"deviate > 5 % (lifting or yield)"})  # fmt: skip
    c = runs[2][2]
    _, n2 = an.n_groups(np.maximum(c["dH_m"], 0), r, sc.Nz, sc.Nx, sc.window_int)
    d = np.abs(rel_dev(c["lifting_N"], c["analytic_frictionless_N"]))
    rows.append({"claim": "frictionless, outside group 2 (n2 = 0)",
                 "measured": f"max |dev| {100 * np.nanmax(d[n2 == 0]):.2f} % over "
                             f"{int((n2 == 0).sum())} points; in group 2 max "
                             f"{100 * np.nanmax(d[n2 > 0]) if (n2 > 0).any() else 0:.0f} % "
                             "(corner modules meet at 45 deg, see docs)"})  # fmt: skip
    rows.append({"claim": "wall time of the runs (s)",
                 "measured": ", ".join(f"{k}: {v['wall_s']:.0f} s / {v['points']} pts"
                                       for k, v in info.items())})  # fmt: skip
    rows.append({"claim" if rows and "claim" in rows[0] else "run": "point status",
                 "measured" if rows and "claim" in rows[0] else "status": status_summary(runs)})
    return rows
