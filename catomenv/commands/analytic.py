"""``catomenv analytic {square,pump}``: rigid quasi-static force-elongation curves.

Writes ``<out>/analytic_<kind>.csv`` (header with units) and ``<out>/analytic_<kind>.png``
and prints the efficiency eta of Eqs. (8)-(9). Only numpy and matplotlib (Agg) are used.

* ``square``: Eq. (1) with Eqs. (2)-(5) and (16); by default up to full extension.
* ``pump``: Eqs. (6)-(7) with the recursion (22)-(32); by default one cycle (2r).
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from .. import R_MODULE, TAU_MODULE
from .. import analytic as A
from ..validation import check_int, check_real


def add_arguments(p):
    p.add_argument("kind", choices=["square", "pump"], help="actuator type")
    p.add_argument("--Nz", type=int, default=None, help="height (default 8 square, 10 pump)")
    p.add_argument("--Nx", type=int, default=2, help="square: number of layers (default 2)")
    p.add_argument(
        "--window", type=int, default=1, help="square: 1 single-window, 2 double (default 1)"
    )
    p.add_argument("--mu", type=float, default=0.0, help="friction coefficient (default 0)")
    p.add_argument("--r", type=float, default=R_MODULE, help="module radius, m (default 65e-6)")
    p.add_argument("--tau", type=float, default=TAU_MODULE, help="torque, N m (default 16e-12)")
    p.add_argument(
        "--dH-max",
        dest="dH_max",
        type=float,
        default=None,
        help="largest elongation, m (default: full extension square, 2r pump)",
    )
    p.add_argument("--points", type=int, default=2001, help="samples of dH (default 2001)")
    p.add_argument("--out", default="out", help="output directory (default out/)")


def _write_csv(path: Path, header: list[str], cols: list[np.ndarray]) -> None:
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        for row in zip(*cols):
            w.writerow([repr(float(v)) if isinstance(v, (float, np.floating)) else v for v in row])


def square_curve(Nz, Nx, mu, window, r, tau, dH_max=None, points=2001):
    """Columns of the square actuator's force-elongation table (SI), Eq. (1)."""
    Nz = check_int("Nz", Nz, 2)
    Nx = check_int("Nx", Nx, 1)
    points = check_int("points", points, 2)
    p = 2 if window == 1 else 3
    rows0 = -(-(Nz - 1) // p)
    if dH_max is None:
        dH_max = 2 * r * ((rows0 - 1) * p + 2.0)  # just past the last deactivation
    dH_max = check_real("dH_max", dH_max, 0.0, None, lo_open=True, unit="m")
    dH = np.linspace(0.0, dH_max, points)
    n1, n2 = A.n_groups(dH, r, Nz, Nx, window)
    h1, h2 = A.h_groups(dH, r)
    cols = {
        "dH_m": dH,
        "F_lifting_N": A.square_force(dH, r, tau, Nz, Nx, mu, 1, window),
        "F_yield_N": A.square_force(dH, r, tau, Nz, Nx, mu, -1, window),
        "F_frictionless_N": A.square_force(dH, r, tau, Nz, Nx, 0.0, 1, window),
        "n1": n1,
        "n2": n2,
        "h1_m": h1,
        "h2_m": h2,
    }
    return cols


def pump_curve(Nz, mu, r, tau, dH_max=None, points=2001):
    """Columns of the pump actuator's force-elongation table (SI), Eqs. (6)-(7)."""
    Nz = check_int("Nz", Nz, 1)
    points = check_int("points", points, 2)
    if dH_max is None:
        dH_max = 2 * r
    dH_max = check_real("dH_max", dH_max, 0.0, None, lo_open=True, unit="m")
    dH = np.linspace(0.0, dH_max, points)
    Fl = A.pump_force(dH, r, tau, Nz, mu, 1)
    return {
        "dH_m": dH,
        "h_m": A.pump_h(dH, r),
        "F_lifting_N": Fl,
        "F_yield_N": A.pump_force(dH, r, tau, Nz, mu, -1),
        "F_frictionless_N": A.pump_force(dH, r, tau, Nz, 0.0, 1),
        "F_lifting_per_module_N": Fl / Nz,
    }


def _plot(path: Path, cols: dict, r: float, title: str, per: float = 1.0) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x = cols["dH_m"] / (2 * r)
    fig, ax = plt.subplots(figsize=(7, 4.2))
    scale = 1e6 / per
    for key, lab, sty in [
        ("F_yield_N", "yield", dict(color="purple")),
        ("F_frictionless_N", "frictionless", dict(color="black", lw=1.0)),
        ("F_lifting_N", "lifting", dict(color="tab:blue")),
    ]:
        y = np.where(np.isfinite(cols[key]), cols[key], np.nan) * scale
        ax.plot(x, y, label=lab, **sty)
    ax.set_xlabel(r"$\Delta H / 2r$")
    ax.set_ylabel("force per active module [µN]" if per != 1.0 else "force [µN]")
    ax.set_title(title)
    # M-I forces diverge at the alignment of B, A, C (group 2, Eq. (16)): clip the view
    ref = (
        np.nanmedian(
            np.where(np.isfinite(cols["F_frictionless_N"]), cols["F_frictionless_N"], np.nan)
        )
        * scale
    )
    top = (
        min(
            np.nanmax(np.where(np.isfinite(cols["F_yield_N"]), cols["F_yield_N"], np.nan)) * scale,
            4.0 * ref,
        )
        * 1.05
    )
    ax.set_ylim(0, top if np.isfinite(top) and top > 0 else None)
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def run(args) -> int:
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    r = check_real("r", args.r, 0.0, None, lo_open=True, unit="m")
    tau = check_real("tau", args.tau, unit="N m")
    mu = check_real("mu", args.mu, 0.0, None)
    if args.kind == "square":
        Nz = 8 if args.Nz is None else args.Nz
        window = check_int("window", args.window, 1, 2)
        cols = square_curve(Nz, args.Nx, mu, window, r, tau, args.dH_max, args.points)
        eta = A.efficiency_square(r, tau, Nz, args.Nx, mu, window)
        kind = "single" if window == 1 else "double"
        title = f"square actuator {Nz}x{args.Nx} {kind}-window, mu = {mu:g}, eta = {eta:.3f}"
    else:
        Nz = 10 if args.Nz is None else args.Nz
        cols = pump_curve(Nz, mu, r, tau, args.dH_max, args.points)
        eta = A.efficiency_pump(r, tau, Nz, mu)
        title = f"pump actuator Nz = {Nz}, mu = {mu:g}, eta = {eta:.3f}"
    csv_path = out / f"analytic_{args.kind}.csv"
    png_path = out / f"analytic_{args.kind}.png"
    _write_csv(csv_path, list(cols), list(cols.values()))
    _plot(png_path, cols, r, title)
    Fl = cols["F_lifting_N"]
    print(title)
    print(f"max lifting force {np.max(Fl):.4g} N, eta = {eta:.4f}")
    print(f"wrote {csv_path} and {png_path}")
    return 0
