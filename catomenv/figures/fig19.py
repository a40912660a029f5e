"""Fig. 19: analytic energy conversion efficiency eta of the pump actuator.

(a) eta against the height Nz for four friction coefficients, (b) eta against mu for four
heights; eta of Eqs. (8)-(9) with dphi = 4 arcsin(sqrt(3)/3) (Sec. 4.4), from the rigid
quasi-static force of Eqs. (6)-(7). Frictionless eta = 1 whatever Nz (scalability).
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from .. import R_MODULE, TAU_MODULE
from .. import analytic as A

TITLE = "Fig. 19: analytic pump efficiency eta against Nz (4 mu) and against mu (4 Nz)"
MUS_A = (0.0, 0.02, 0.04, 0.08)
NZ_B = (1, 4, 16, 64)


def grids(quick: bool = False):
    """(Nz values of panel a, mu values of panel b)."""
    if quick:
        return [1, 2, 4, 8, 16, 32], [0.0, 0.05, 0.1]
    nz = [1, 2, 3, 4, 6, 8, 12, 16, 24, 32, 48, 64]
    return nz, list(np.linspace(0.0, 0.1, 21))


def run(out_dir: Path, quick: bool = False) -> list[dict]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir = Path(out_dir)
    r, tau = R_MODULE, TAU_MODULE
    nz_a, mu_b = grids(quick)
    eta_a = {(mu, n): A.efficiency_pump(r, tau, n, mu) for mu in MUS_A for n in nz_a}
    eta_b = {(mu, n): A.efficiency_pump(r, tau, n, mu) for n in NZ_B for mu in mu_b}
    with (out_dir / "fig19.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["panel", "Nz", "mu", "eta"])
        for (mu, n), e in eta_a.items():
            w.writerow(["a", n, repr(float(mu)), repr(e)])
        for (mu, n), e in eta_b.items():
            w.writerow(["b", n, repr(float(mu)), repr(e)])
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2), sharey=True)
    colors = plt.cm.plasma(np.linspace(0.0, 0.8, 4))
    for c, mu in zip(colors, MUS_A):
        ax1.plot(
            nz_a, [eta_a[(mu, n)] for n in nz_a], "o-", color=c, ms=4, label=f"$\\mu$ = {mu:g}"
        )
    ax1.set_xscale("log", base=2)
    ax1.set_xlabel("actuator height $N_z$")
    ax1.set_ylabel(r"efficiency $\eta$")
    ax1.set_title("(a)")
    ax1.legend()
    for c, n in zip(colors, NZ_B):
        ax2.plot(mu_b, [eta_b[(mu, n)] for mu in mu_b], "o-", color=c, ms=4, label=f"$N_z$ = {n}")
    ax2.set_xlabel(r"friction coefficient $\mu$")
    ax2.set_title("(b)")
    ax2.legend()
    for ax in (ax1, ax2):
        ax.set_ylim(0, 1.05)
        ax.grid(alpha=0.3)
    fig.suptitle("Analytic energy conversion efficiency of the pump actuator")
    fig.tight_layout()
    fig.savefig(out_dir / "fig19.png", dpi=120)
    plt.close(fig)
    rows = []
    for n in nz_a:
        row = {"Nz": n}
        for mu in MUS_A:
            row[f"eta(mu={mu:g})"] = eta_a[(mu, n)]
        rows.append(row)
    return rows
