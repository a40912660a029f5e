"""``catomenv bench points``: DEM time per measured quasi-static point on three scenes.

Scenes (configs/): the M-I primitive (``primitive_m1``, mu = 0.2, lifting and yield), the
4x1 single-window square actuator (``square_4x1_single``, lifting) and a 4-module pump
column (``pump_nz4``, lifting), each measured with the Fig. 7 program of
:mod:`catomenv.measure.quasistatic`. For every scene: wall time per point (ms), DEM steps
per point, and the accuracy reached (largest relative deviation from the rigid formulas,
Eqs. (1), (6), (16)). With ``--yade`` and a Yade executable present, the same scenes are
timed in Yade via :mod:`catomenv.bench._yade` for the speed-up; otherwise the reference
times the Yade-side engineer measured are quoted (95 ms, 1.5 s and 1 s per point).
Kernels are compiled (or loaded from Numba's cache) before timing. Writes
``<out>/bench_points.json``.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

TITLE = "DEM time per quasi-static point: M-I primitive, 4x1 square, 4-module pump"

#: Yade time per point measured by the Yade-side engineer on the same scenes (s)
YADE_REFERENCE_S = {"primitive_m1": 0.095, "square_4x1": 1.5, "pump_nz4": 1.0}

SCENES = {
    "primitive_m1": ("primitive_m1", {"program.n_points": 12}),
    "square_4x1": (
        "square_4x1_single",
        {
            "module.mu": 0.0,
            "program.kind": "lifting",
            "program.n_points": 12,
            "program.dH_end_r": 3.0,
        },
    ),
    "pump_nz4": ("pump_nz4", {"module.mu": 0.0, "program.n_points": 14}),
}


def add_arguments(p):
    p.add_argument("--scenes", default=",".join(SCENES), help="comma list of " + ",".join(SCENES))
    p.add_argument("--points", type=int, default=None, help="points per scene (default per scene)")
    p.add_argument("--yade", action="store_true", help="also time Yade if it is installed")
    p.add_argument("--out", default="out/bench", help="output directory")


def _warm():
    """Compile (or load) the kernels on a tiny run so that timing excludes compilation."""
    from ..config import configs_dir, load_config
    from ..measure import measure_curve

    cfg = load_config(configs_dir() / "primitive_m1.yaml").with_overrides(
        {"program.n_points": 1, "program.kind": "lifting"}
    )
    measure_curve(cfg)


def _yade_time(name: str) -> float | None:
    from . import _yade

    if not _yade.yade_available():
        return None
    if name == "primitive_m1":
        res = _yade.mi_primitive(mu=0.2, n_points=6)
    elif name == "square_4x1":
        res = _yade.square_4x1_points(mu=0.0, n_points=4)
    else:
        res = _yade.pump_column_points(Nz=4, mu=0.0, n_points=4)
    return float(res.get("wall_s_per_point", np.nan))


def run(args) -> dict:
    from ..commands.measure import deviation_summary
    from ..config import configs_dir, load_config
    from ..errors import ConfigError
    from ..measure import measure_curve

    names = [s.strip() for s in args.scenes.split(",") if s.strip()]
    for n in names:
        if n not in SCENES:
            raise ConfigError(f"scene {n!r} unknown; choose from {sorted(SCENES)}")
    _warm()
    results = {}
    for n in names:
        cfg_name, ov = SCENES[n]
        if args.points:
            ov = {**ov, "program.n_points": int(args.points)}
        cfg = load_config(configs_dir() / f"{cfg_name}.yaml").with_overrides(ov)
        t0 = time.perf_counter()
        cols, info = measure_curve(cfg)
        wall = time.perf_counter() - t0
        dev = deviation_summary(cols)
        per = wall / info["points"]
        yade = _yade_time(n) if args.yade else None
        ref = yade if yade is not None else YADE_REFERENCE_S[n]
        results[n] = {
            "config": cfg_name,
            "mu": cfg.module.mu,
            "E_Pa": cfg.module.E,
            "points": info["points"],
            "ms_per_point": 1e3 * per,
            "steps_per_point": info["steps"] / info["points"],
            "us_per_step": 1e6 * wall / max(info["steps"], 1),
            "max_rel_dev_lifting": dev["max_rel_dev_lifting"],
            "max_rel_dev_yield": dev["max_rel_dev_yield"],
            "yade_s_per_point": ref,
            "yade_source": "measured" if yade is not None else "reference",
            "speedup_vs_yade": ref / per,
        }
    print(f"{'scene':14s} {'pts':>4s} {'ms/pt':>8s} {'steps/pt':>9s} {'us/step':>8s} "
          f"{'dev_lift':>9s} {'dev_yield':>9s} {'yade s/pt':>9s} {'speedup':>8s}")  # fmt: skip
    for n, r in results.items():
        dy = r["max_rel_dev_yield"]
        print(f"{n:14s} {r['points']:4d} {r['ms_per_point']:8.2f} {r['steps_per_point']:9.0f} "
              f"{r['us_per_step']:8.2f} {100 * r['max_rel_dev_lifting']:8.3f}% "
              f"{'' if dy is None else f'{100 * dy:8.3f}%':>9s} {r['yade_s_per_point']:9.3f} "
              f"{r['speedup_vs_yade']:7.1f}x")  # fmt: skip
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "bench_points.json").write_text(json.dumps(results, indent=2, default=float))
    print(f"wrote {out / 'bench_points.json'}")
    return results
