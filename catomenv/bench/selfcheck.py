"""``catomenv bench selfcheck``: cost per point of the self-checking program next to the
fixed one, in the same run, on the same points.

Each scene is measured twice, alternating, with its config's program: ``program.tolerance
= 0`` (the fixed program of Fig. 7: one increment per point, no diagnostics) and the
default tolerance (0.01, :func:`catomenv.measure.adaptive.measure_point`: diagnostics at
every point, flagged points re-approached and, where that is not enough, re-measured
slower). Scenes (``--scenes``):

* ``primitive_m1``, ``square_4x1``, ``pump_nz4``: the shipped configs (mu = 0.2, 0.2, 0.04),
  the issue's three cost rows;
* ``fig8_E200``, ``fig8_E50``, ``fig8_mu0``: the three curves of ``catomenv reproduce fig8``
  (8x2 single window, mu = 0.2 at 200 and 50 MPa, frictionless), the README quick start.

A *point* is one measured force (lifting or yield). Reported per scene and program: wall
time per point (ms; after compilation, one process, so the two programs share the
machine's load), DEM steps per point, the ratios self-checking / fixed, the statuses, and
the accuracy against the rigid formula (Eqs. (1), (6), (16)): median and max |F/F_rigid -
1| over the lifting points of regular positions (the self-checking program's converged or
refined points; the fixed program on the same points). ``--quick``: 11 points per curve.
Writes ``<out>/bench.json``.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

TITLE = "Cost per point of the self-checking program next to the fixed one (same run)"

#: scene -> (config or fig8 label, overrides, points --quick)
SCENES = {
    "primitive_m1": ("primitive_m1", {}, 11),
    "square_4x1": ("square_4x1_single", {}, 11),
    "pump_nz4": ("pump_nz4", {}, 11),
    "fig8_E200": ("fig8:E200_mu0.2", {}, None),
    "fig8_E50": ("fig8:E50_mu0.2", {}, None),
    "fig8_mu0": ("fig8:E200_mu0", {}, None),
}


def add_arguments(p):
    p.add_argument("--scenes", default=",".join(SCENES), help="comma list of " + ",".join(SCENES))
    p.add_argument("--quick", action="store_true", help="11 points per curve")
    p.add_argument("--out", default="out/bench", help="output directory (writes bench.json)")


def _config(name: str, quick: bool):
    from ..config import configs_dir, load_config

    src, ov, nq = SCENES[name]
    if src.startswith("fig8:"):
        from ..figures import fig8

        return dict(fig8.configs(quick))[src[5:]].with_overrides(ov)
    cfg = load_config(configs_dir() / f"{src}.yaml").with_overrides(ov)
    if quick:
        p = cfg.program
        cfg = cfg.with_overrides({"program.n_points": min(nq, p.n_points)})
    return cfg


def _warm():
    from ..config import configs_dir, load_config
    from ..measure.quasistatic import run_program

    for name in ("primitive_m1", "square_8x2_single"):
        run_program(load_config(configs_dir() / f"{name}.yaml").with_overrides(
            {"program.n_points": 1, "program.kind": "lifting"}))  # fmt: skip


def run_one(cfg) -> dict:
    """Measure ``cfg``; wall and steps per point, statuses, deviations from the rigid
    formula (per lifting point, NaN where it has none)."""
    from ..measure.quasistatic import analytic_columns, run_program

    t0 = time.perf_counter()
    curve = run_program(cfg)
    wall = time.perf_counter() - t0
    a = curve.arrays()
    pts = curve.lifting + [p for p in curve.yielding if p.steps > 0]
    an = analytic_columns(cfg, a["dH_m"])["analytic_lifting_N"]
    with np.errstate(divide="ignore", invalid="ignore"):
        dev = np.where(np.abs(an) > 0, a["lifting_N"] / an - 1.0, np.nan)
    statuses: dict[str, int] = {}
    for p in pts:
        statuses[p.status] = statuses.get(p.status, 0) + 1
    return {
        "points": len(pts),
        "wall_s": wall,
        "ms_per_point": 1e3 * wall / len(pts),
        "steps": int(curve.steps),
        "steps_per_point": curve.steps / len(pts),
        "statuses": statuses,
        "lifting_status": [p.status for p in curve.lifting],
        "lifting_dev": [float(x) for x in dev],
    }


def _accuracy(dev: list, sel: np.ndarray) -> tuple[float, float]:
    d = np.abs(np.asarray(dev, dtype=float))[sel]
    d = d[np.isfinite(d)]
    return (float(np.median(d)), float(np.max(d))) if d.size else (float("nan"),) * 2


def run(args) -> dict:
    from ..errors import ConfigError
    from ..measure.adaptive import CERTIFIED

    names = [s.strip() for s in args.scenes.split(",") if s.strip()]
    for n in names:
        if n not in SCENES:
            raise ConfigError(f"--scenes: {n!r} unknown; choose from {sorted(SCENES)}")
    _warm()
    results = {}
    for n in names:
        cfg = _config(n, args.quick)
        fixed = run_one(cfg.with_overrides({"program.tolerance": 0.0}))
        checked = run_one(cfg.with_overrides({"program.tolerance": 0.01}))
        # regular points: converged or refined by the self-checking program
        sel = np.isin(checked["lifting_status"], CERTIFIED)
        for r in (fixed, checked):
            r["median_dev"], r["max_dev"] = _accuracy(r["lifting_dev"], sel)
        results[n] = {
            "fixed": fixed,
            "selfcheck": checked,
            "time_ratio": checked["wall_s"] / fixed["wall_s"],
            "steps_ratio": checked["steps"] / max(fixed["steps"], 1),
        }
    _print(results)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "bench.json").write_text(json.dumps(results, indent=2, default=float))
    print(f"wrote {out / 'bench.json'}")
    return results


def _print(results: dict) -> None:
    print(f"{'scene':13s} {'program':10s} {'pts':>4s} {'ms/pt':>8s} {'steps/pt':>9s} "
          f"{'x time':>7s} {'x steps':>8s} {'median dev':>11s} {'max dev':>9s}  "
          "statuses")  # fmt: skip
    for n, row in results.items():
        for who in ("fixed", "selfcheck"):
            r = row[who]
            xt = f"{row['time_ratio']:.2f}" if who == "selfcheck" else ""
            xs = f"{row['steps_ratio']:.2f}" if who == "selfcheck" else ""
            st = ", ".join(f"{k} {v}" for k, v in sorted(r["statuses"].items()))
            print(f"{n:13s} {who:10s} {r['points']:4d} {r['ms_per_point']:8.1f} "
                  f"{r['steps_per_point']:9.0f} {xt:>7s} {xs:>8s} {r['median_dev']:11.2e} "
                  f"{r['max_dev']:9.2e}  {st}")  # fmt: skip
