"""``catomenv measure CONFIG [--out DIR] [--fidelity F] [--tolerance TOL] [--snapshots]``:
run the quasi-static program of a scene config at the config's fidelity, every point
measured to a relative force tolerance (``program.tolerance``, default 0.01; ``--tolerance``
overrides it; 0 runs the fixed program without diagnostics) and refined where its
diagnostics say so (:mod:`catomenv.measure.adaptive`). ``--select-fidelity TOL`` instead
picks the cheapest fidelity and setting whose bench error meets TOL
(:mod:`catomenv.fidelity.select`).

Writes ``DIR/force.csv`` (``dH_m``, ``lifting_N``, ``yield_N``, for primitives ``h_m``,
the analytic values alongside, and for each point its status, estimate, settings and
diagnostics: ``lifting_status``, ``lifting_estimate_rel``, ...) and ``DIR/force.png``
(measured curves with the analytic curve overlaid, points that are not a converged force
marked), and prints a summary (wall time, steps, largest deviation from the analytic
curve, points per status). ``--snapshots`` writes each point's final state as VTK PolyData
for ParaView and a PNG projection (:mod:`catomenv.measure.snapshot`).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..errors import ConfigError


def add_arguments(p):
    p.add_argument("config", help="scene config (YAML), e.g. configs/primitive_m1.yaml")
    p.add_argument("--out", default=None, help="output directory (default: out/<config name>)")
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="SECTION.KEY=VALUE",
        help="override a config value, e.g. --set module.mu=0.1 (repeatable)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument(
        "--fidelity",
        default=None,
        choices=("elastic", "rigid-frames", "analytic"),
        help="fidelity level (default: the config's 'fidelity', elastic)",
    )
    p.add_argument(
        "--tolerance",
        type=float,
        default=None,
        metavar="TOL",
        help="relative force tolerance of every point (program.tolerance, default 0.01): "
        "points whose diagnostics are not clean are re-approached from their end state "
        "and, where that is not enough, re-measured with slower settings until two agree "
        "within TOL; 0 runs the fixed program without diagnostics",
    )
    p.add_argument(
        "--select-fidelity",
        type=float,
        default=None,
        metavar="TOL",
        help="run the cheapest fidelity and setting whose relative L2 force error in "
        "docs/speed-vs-error.json is <= TOL (catomenv.fidelity.select)",
    )
    p.add_argument(
        "--table", default=None, help="speed-vs-error JSON for --select-fidelity (default: docs/)"
    )
    p.add_argument(
        "--snapshots",
        action="store_true",
        help="write each point's final state: DIR/snapshots/*.vtp (ParaView) and *.png",
    )


def parse_overrides(items: list[str]) -> dict:
    """``["module.mu=0.1", "scene.window=double"]`` -> {"module.mu": 0.1, ...} (YAML values)."""
    import yaml

    out = {}
    for it in items:
        if "=" not in it:
            raise ConfigError(f"--set expects SECTION.KEY=VALUE, got {it!r}")
        k, v = it.split("=", 1)
        out[k.strip()] = yaml.safe_load(v)
    return out


def deviation_summary(cols: dict) -> dict:
    """Largest relative deviation (-) of DEM from the analytic lifting / yield force."""
    out = {}
    for key, ref in (("lifting_N", "analytic_lifting_N"), ("yield_N", "analytic_yield_N")):
        a, b = cols[key], cols[ref]
        ok = np.isfinite(a) & np.isfinite(b) & (np.abs(b) > 0)
        out[f"max_rel_dev_{key[:-2]}"] = (
            float(np.max(np.abs(a[ok] / b[ok] - 1))) if ok.any() else None
        )
    return out


def run(args) -> int:
    from ..config import load_config
    from ..measure import measure_curve, plot_curve, write_csv

    cfg = load_config(args.config)
    if args.set:
        cfg = cfg.with_overrides(parse_overrides(args.set))
    if args.fidelity:
        cfg = cfg.with_overrides({"fidelity": args.fidelity})
    if args.tolerance is not None:
        cfg = cfg.with_overrides({"program.tolerance": args.tolerance})
    chosen = None
    if args.select_fidelity is not None:
        from ..fidelity.select import config_for_tolerance

        cfg, fidelity, chosen = config_for_tolerance(cfg, args.select_fidelity, args.table)
        cfg = cfg.with_overrides({"fidelity": fidelity})
        print(
            f"select-fidelity {args.select_fidelity:g}: {fidelity}/{chosen['setting']} "
            f"(bench error {chosen['error']:.3g}, {chosen.get('time_s', chosen['wall_s']):.3g} s "
            f"on the bench curve; overrides {chosen.get('overrides') or {}})"
        )
    out = Path(args.out or Path("out") / cfg.name)
    out.mkdir(parents=True, exist_ok=True)
    snaps = None
    if args.snapshots:
        from ..measure.snapshot import SnapshotWriter

        snaps = SnapshotWriter(out / "snapshots")
    cols, info = measure_curve(cfg, progress=not args.no_progress, snapshots=snaps)
    write_csv(out / "force.csv", cols)
    plot_curve(out / "force.png", cols, f"{cfg.name}: E = {cfg.module.E / 1e6:g} MPa, "
               f"mu = {cfg.module.mu:g}", cfg.scene.r, cfg.scene.kind)  # fmt: skip
    info.update(deviation_summary(cols))
    info["tolerance"] = float(cfg.program.tolerance)
    if chosen is not None:
        info["select_fidelity"] = float(args.select_fidelity)
        info["setting"] = f"{chosen['level']}/{chosen['setting']}"
        info["bench_error"] = float(chosen["error"])
    info["ms_per_point"] = 1e3 * info["wall_s"] / max(info["points"], 1)
    (out / "summary.json").write_text(json.dumps(info, indent=2, default=float))
    for k, v in info.items():
        print(f"{k:24s} {v:.6g}" if isinstance(v, float) else f"{k:24s} {v}")
    print(f"wrote {out / 'force.csv'} and {out / 'force.png'}")
    if snaps is not None:
        print(f"wrote {len(snaps.written)} snapshots to {snaps.directory}")
    return 0
