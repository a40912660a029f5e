"""Fig. 12: eta of single- vs double-window actuators (a) vs E, (b) vs height (scalability).

(a) Nx = 2, N_z^act = 4 (8x2 single, 12x2 double), E = 25..200 MPa, mu = 0.1 and 0.5.
(b) E = 100 MPa, Nx = 1, single 2n x 1 and double 3n x 1 with n = N_z^act active rows, mu =
0.1 and 0.5. The paper: single-window eta < 50 % at 64 modules tall (n = 32) and mu = 0.1,
double-window eta nearly independent of height.
"""

from __future__ import annotations

import numpy as np

from ..measure import write_csv
from ..measure.efficiency import curve_efficiency
from ._dem import base_config, plt, run_many
from .fig10 import cycle_overrides

TITLE = "Fig. 12: eta of single vs double window vs E (a) and vs height N_z^act (b)"


def run(out_dir, quick: bool = False) -> list[dict]:
    mus = (0.1,) if quick else (0.1, 0.5)
    Es = (50e6, 200e6) if quick else (25e6, 50e6, 100e6, 200e6)
    ns = (2, 4) if quick else (2, 4, 8, 16, 32)
    cyc = cycle_overrides(6 if quick else 11)
    single = base_config("square_8x2_single")
    double = base_config("square_12x2_double")
    jobs = []
    for m in mus:
        for E in Es:
            for kind, b in (("single", single), ("double", double)):
                jobs.append(("a", kind, E, m, 4, b.with_overrides(
                    {"module.E": E, "module.mu": m, **cyc})))  # fmt: skip
        for n in ns:
            for kind, b, nz in (("single", single, 2 * n), ("double", double, 3 * n)):
                jobs.append(("b", kind, 100e6, m, n, b.with_overrides(
                    {"module.E": 100e6, "module.mu": m, "scene.Nz": nz, "scene.Nx": 1,
                     **cyc})))  # fmt: skip
    res = run_many([j[-1] for j in jobs])
    rows = []
    for (panel, kind, E, m, n, cfg), (c, info) in zip(jobs, res):
        eta = curve_efficiency(cfg, c)
        rows.append({"panel": panel, "design": kind, "E_MPa": E / 1e6, "mu": m, "Nz_act": n,
                     "Nz": cfg.scene.Nz, "Nx": cfg.scene.Nx, **eta,
                     "wall_s": info["wall_s"]})  # fmt: skip
    keys = list(rows[0])
    write_csv(out_dir / "fig12.csv", {k: np.array([r[k] for r in rows]) for k in keys})
    p = plt()
    fig, (a1, a2) = p.subplots(1, 2, figsize=(10, 4))
    for m, col in zip(mus, ("b", "m")):
        for kind, st in (("single", "-o"), ("double", "--s")):
            rr = [r for r in rows if r["panel"] == "a" and r["design"] == kind and r["mu"] == m]
            a1.plot([r["E_MPa"] for r in rr], [r["eta_dem"] for r in rr], col + st,
                    label=f"{kind} mu={m:g}")  # fmt: skip
            rr = [r for r in rows if r["panel"] == "b" and r["design"] == kind and r["mu"] == m]
            a2.plot([r["Nz_act"] for r in rr], [r["eta_dem"] for r in rr], col + st,
                    label=f"{kind} mu={m:g}")  # fmt: skip
    a1.set_xlabel("E (MPa)")
    a2.set_xlabel("N_z^act")
    a2.set_xscale("log", base=2)
    for a in (a1, a2):
        a.set_ylabel("eta")
        a.grid(alpha=0.3)
        a.legend(fontsize=7)
    fig.suptitle(TITLE, fontsize=9)
    fig.tight_layout()
    fig.savefig(out_dir / "fig12.png", dpi=120)
    p.close(fig)
    return rows
