"""Fig. 18: analytic lifting force of the pump actuator per active module, one cycle.

Four actuator heights Nz, (a) mu = 0 and (b) mu = 0.04; Eqs. (6)-(7) with the M-III
recursion (22)-(32), r = 65 um, tau = 16 pN m (Sec. 4). The table gives, per (mu, Nz),
the efficiency eta of Eqs. (8)-(9) and the extreme forces per module over the cycle.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from .. import R_MODULE, TAU_MODULE
from .. import analytic as A

TITLE = "Fig. 18: analytic pump lifting force per active module (4 heights, mu = 0, 0.04)"
NZ = (1, 4, 16, 64)
MUS = (0.0, 0.04)


def curves(quick: bool = False):
    """dict (mu, Nz) -> (dH in m, lifting force per active module in N)."""
    r, tau = R_MODULE, TAU_MODULE
    n = 801 if quick else 4001
    dH = np.linspace(0.0, 2 * r, n)
    return {(mu, nz): (dH, A.pump_force(dH, r, tau, nz, mu, 1) / nz) for mu in MUS for nz in NZ}


def run(out_dir: Path, quick: bool = False) -> list[dict]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir = Path(out_dir)
    r, tau = R_MODULE, TAU_MODULE
    data = curves(quick)
    rows = []
    with (out_dir / "fig18.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["mu", "Nz", "dH_m", "F_lifting_per_module_N"])
        for (mu, nz), (dH, F) in data.items():
            for x, y in zip(dH, F):
                w.writerow([mu, nz, repr(float(x)), repr(float(y))])
            rows.append(
                {
                    "mu": mu,
                    "Nz": nz,
                    "eta": A.efficiency_pump(r, tau, nz, mu),
                    "Fmin_per_module_uN": float(F.min() * 1e6),
                    "Fmax_per_module_uN": float(F.max() * 1e6),
                    "jumps_per_cycle": int(len(A.pump_breakpoints(r, nz, 1)) if nz > 1 else 0),
                }
            )
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), sharey=True)
    colors = plt.cm.viridis(np.linspace(0.0, 0.85, len(NZ)))
    for ax, mu, tag in zip(axes, MUS, "ab"):
        for c, nz in zip(colors, NZ):
            dH, F = data[(mu, nz)]
            ax.plot(dH / (2 * r), F * 1e6, color=c, lw=1.1, label=f"$N_z$ = {nz}")
        ax.set_title(f"({tag}) $\\mu$ = {mu:g}")
        ax.set_xlabel(r"$\Delta H / 2r$")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel(r"lifting force per active module $\bar F$ [µN]")
    axes[0].set_ylim(bottom=0)
    axes[1].legend()
    fig.suptitle("Analytic lifting force of the pump actuator per active module")
    fig.tight_layout()
    fig.savefig(out_dir / "fig18.png", dpi=120)
    plt.close(fig)
    return rows
