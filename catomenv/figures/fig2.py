"""Fig. 2: the five actuation primitives M-I..M-V, frictionless DEM force against the rigid
reference.

Fig. 2 itself is missing from our copy of the paper; the scenes are our readings of the
definitions of Sec. 2.2 (``catomenv/scenes/primitives.py``, docs/reproduction.md). One
config each, all at mu = 0 and E = 100 MPa: ``primitive_m1_mu0`` (reference Eq. (16)),
``primitive_m2``, ``primitive_m3`` (the 2-module pump column, Eqs. (25)-(26)),
``primitive_m4`` and ``primitive_m5``; M-II, M-IV and M-V against the rigid planar linkage
of :mod:`catomenv.linkage` (virtual work). Forces are plotted in units of tau/r against the
elongation dH of the moved frame.
"""

from __future__ import annotations

import numpy as np

from ..measure import REFERENCE_LABEL, write_csv
from ._dem import base_config, long_table, plt, rel_dev, run_many

TITLE = "Fig. 2: actuation primitives M-I..M-V, frictionless DEM vs rigid reference"

#: (label, config, our reading of Sec. 2.2)
PRIMITIVES = (
    ("M-I", "primitive_m1_mu0", "A rolls on B and pushes C of a second frame (k = 1)"),
    ("M-II", "primitive_m2", "A1 pushes A2, both on B, same rotation; A2 pushes C"),
    ("M-III", "primitive_m3", "A1 pushes A2 on the opposite wall, counter-rotating (pump)"),
    ("M-IV", "primitive_m4", "A1 on wall C pushes A2 on the moved wall D (mirror)"),
    ("M-V", "primitive_m5", "A rolls on B and D at once, in opposite directions"),
)


def run(out_dir, quick: bool = False) -> list[dict]:
    jobs = []
    for lab, name, _ in PRIMITIVES:
        cfg = base_config(name)
        if quick:
            cfg = cfg.with_overrides({"program.n_points": max(3, cfg.program.n_points // 3)})
        jobs.append((lab, cfg))
    res = run_many([c for _, c in jobs])
    runs = [(lab, cfg, c) for (lab, cfg), (c, _) in zip(jobs, res)]
    write_csv(out_dir / "fig2.csv", long_table(runs))
    p = plt()
    fig, axes = p.subplots(1, len(runs), figsize=(3.2 * len(runs), 3.4))
    for ax, (lab, cfg, c) in zip(axes, runs):
        r, unit = cfg.scene.r, cfg.actuation.tau / cfg.scene.r
        x = c["dH_m"] / r
        ref = REFERENCE_LABEL.get(cfg.scene.kind, "analytic")
        ax.plot(x, c["analytic_frictionless_N"] / unit, "k-", lw=1, label=ref)
        ax.plot(x, c["lifting_N"] / unit, "b.", ms=4, label="DEM")
        ax.set_title(lab, fontsize=9)
        ax.set_xlabel("dH / r")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    axes[0].set_ylabel("force (tau / r)")
    fig.suptitle(TITLE, fontsize=9)
    fig.tight_layout()
    fig.savefig(out_dir / "fig2.png", dpi=120)
    p.close(fig)
    rows = []
    for (lab, name, reading), (_, cfg, c), (_, info) in zip(PRIMITIVES, runs, res):
        dv = np.abs(rel_dev(c["lifting_N"], c["analytic_frictionless_N"]))
        unit = cfg.actuation.tau / cfg.scene.r
        rows.append(
            {
                "primitive": lab,
                "config": name,
                "reading": reading,
                "reference": REFERENCE_LABEL.get(cfg.scene.kind, "analytic"),
                "points": int(np.isfinite(dv).sum()),
                "dH_first_r": float(c["dH_m"][0] / cfg.scene.r),
                "dH_last_r": float(c["dH_m"][-1] / cfg.scene.r),
                "mean_force_tau_per_r": float(np.mean(c["lifting_N"]) / unit),
                "max_rel_dev": float(np.nanmax(dv)),
                "wall_s": info["wall_s"],
            }
        )
    return rows
