"""Fig. 11: lifting and yield force per active module, single-window Nz x 1 (4x1 .. 32x1),
E = 100 MPa, mu = 0.2 (the text does not state mu; 0.2 as in Figs. 8-9)."""

from __future__ import annotations

import numpy as np

from ..measure import mark_statuses, write_csv
from ._dem import add_status_column, base_config, long_table, plt, run_many, status_summary

TITLE = "Fig. 11: force per active module, single-window Nz x 1, E = 100 MPa, mu = 0.2"


def run(out_dir, quick: bool = False) -> list[dict]:
    base = base_config("square_4x1_single")
    nzs = (4, 8) if quick else (4, 8, 16, 32)
    prog = {"program.dH_end_r": 4.0, "program.n_points": 11 if quick else 21}
    jobs = [(f"{nz}x1", base.with_overrides({"scene.Nz": nz, **prog})) for nz in nzs]
    res = run_many([c for _, c in jobs])
    runs = [(lab, cfg, c) for (lab, cfg), (c, _) in zip(jobs, res)]
    write_csv(out_dir / "fig11.csv", long_table(runs))
    r = base.scene.r
    p = plt()
    fig, ax = p.subplots(figsize=(7.5, 4.2))
    rows = []
    for (lab, _cfg, c), (_, info) in zip(runs, res):
        n = info["n_active"]
        (ln,) = ax.plot(c["dH_m"] / r, c["lifting_N"] / n * 1e9, "-", label=f"lifting {lab}")
        ax.plot(c["dH_yield_m"] / r, c["yield_N"] / n * 1e9, "--", color=ln.get_color())
        first = c["dH_m"] <= 2 * r
        rows.append({"run": lab, "n_active": n,
                     "mean_lifting_per_module_nN_first_cycle":
                         float(np.nanmean(c["lifting_N"][first] / n) * 1e9),
                     "mean_analytic_per_module_nN_first_cycle":
                         float(np.nanmean(c["analytic_lifting_N"][first] / n) * 1e9),
                     "wall_s": info["wall_s"]})  # fmt: skip
    for (_lab, _cfg, c), (_, info) in zip(runs, res):
        mark_statuses(ax, c, r, scale=1e9 / info["n_active"])  # not a converged force
    ax.set_xlabel("dH / r")
    ax.set_ylabel("force per active module (nN)")
    ax.set_title(TITLE, fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out_dir / "fig11.png", dpi=120)
    p.close(fig)
    if rows and "claim" in rows[0]:
        rows.append({"claim": "point status", "measured": status_summary(runs)})
    else:
        add_status_column(rows, runs)
    return rows
