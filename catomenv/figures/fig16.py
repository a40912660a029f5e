"""Fig. 16: 8x2 single-window vs 12x2 double-window square actuator, E = 100 MPa, mu = 0.1.

The double-window design (Fig. 14) should show no force drops near multiples of 2r and
match the analytic curve (Sec. 4.3).
"""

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

TITLE = "Fig. 16: 8x2 single vs 12x2 double window, E = 100 MPa, mu = 0.1 (lifting and yield)"


def run(out_dir, quick: bool = False) -> list[dict]:
    prog = {"program.n_points": 11, "program.dH_end_r": 4.0} if quick else {}
    jobs = [
        ("single_8x2", base_config("square_8x2_single_fig16").with_overrides(prog)),
        ("double_12x2", base_config("square_12x2_double").with_overrides(prog)),
    ]
    res = run_many([c for _, c in jobs])
    runs = [(lab, cfg, c) for (lab, cfg), (c, _) in zip(jobs, res)]
    write_csv(out_dir / "fig16.csv", long_table(runs))
    r = jobs[0][1].scene.r
    p = plt()
    fig, ax = p.subplots(figsize=(7.5, 4.2))
    for (lab, _, c), st in zip(runs, ("-", "--")):
        ax.plot(c["dH_m"] / r, c["lifting_N"] * 1e6, "b" + st, label=f"lifting {lab}")
        ax.plot(c["dH_yield_m"] / r, c["yield_N"] * 1e6, "m" + st, label=f"yield {lab}")
        ax.plot(c["dH_m"] / r, c["analytic_lifting_N"] * 1e6, "k" + st, lw=0.6,
                label=f"analytic lifting {lab}")  # fmt: skip
    for _lab, _cfg, c in runs:
        mark_statuses(ax, c, r)  # points that are not a converged quasi-static force
    ax.set_xlabel("dH / r")
    ax.set_ylabel("force (uN)")
    ax.set_title(TITLE, fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out_dir / "fig16.png", dpi=120)
    p.close(fig)
    rows = []
    for (lab, _, c), (_, info) in zip(runs, res):
        dl = rel_dev(c["lifting_N"], c["analytic_lifting_N"])
        dy = rel_dev(c["yield_N"], c["analytic_yield_N"])
        near = near_multiples(c["dH_m"], r)
        rows.append(
            {
                "run": lab,
                "lifting_min_ratio_near_2r_multiples": float(np.nanmin(1 + dl[near]))
                if near.any()
                else float("nan"),
                "lifting_median_abs_dev_pct": 100 * float(np.nanmedian(np.abs(dl))),
                "lifting_max_abs_dev_pct": 100 * float(np.nanmax(np.abs(dl))),
                "yield_median_abs_dev_pct": 100 * float(np.nanmedian(np.abs(dy))),
                "wall_s": info["wall_s"],
            }
        )
    if rows and "claim" in rows[0]:
        rows.append({"claim": "point status", "measured": status_summary(runs)})
    else:
        add_status_column(rows, runs)
    return rows
