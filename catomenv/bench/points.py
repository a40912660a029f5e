"""``catomenv bench points``: time per measured quasi-static point, ours next to Yade's.

Three scenes, each measured with the Fig. 7 program of :mod:`catomenv.measure.quasistatic`
and, when :func:`catomenv.bench._yade.yade_available` (default; ``--no-yade`` skips it),
with the Yade 2023.02a reference scripts (docs/yade-reference.md) **in the same run, on
the same points**:

* ``primitive_m1``: the M-I primitive (Appendix A.1), mu = 0.2, lifting and yield, local h
  in [-0.98 r, 0.96 r] (one attachment), yield 1e-4 r below each lifting point (Yade's
  ``down_step``); rigid formula Eq. (16). Yade: ``mi_primitive(h_range=..., n_points=n)``.
* ``square_4x1``: the 4x1 single-window square actuator (Sec. 2.3.1), mu = 0, lifting,
  dH in [0.05 r, 3.3 r]; Eq. (1); both frames rigid (kinematic), as Yade's default scene:
  ours at ``fidelity = rigid-frames`` (:mod:`catomenv.fidelity.rigid_frames`). Yade:
  ``square_4x1_points(dH_points=<our dH>)``.
* ``square_4x1_elastic``: the same points on the elastic scene (frames held by their
  strong bonds, only the two planes kinematic): ours at ``fidelity = elastic`` (the
  config's), Yade ``square_4x1_points(dH_points=<our dH>, dynamic_frames=True)``.
* ``pump_nz4``: a 4-module pump column (Sec. 2.3.2), mu = 0, lifting, dH in
  [0.05 r, 1.9 r]; Eq. (6). Our measuring device is a kinematic sphere of radius 1e4 r
  (flat to 1e-5 r across the column, as Yade's box; the default 50 r sphere tilts the
  contact normal: 0.46 % off Eq. (6) near h = r). Yade: ``pump_column_points(Nz=4,
  dH_points=<our dH>)``.

A *point* is one measured force (a lifting or a yield force); time per point = wall time
of the program (after compilation; ours includes the initial settling) / number of forces,
for both simulators. Accuracy = max relative deviation from the rigid formula over the
points (lifting and yield separately; wedged yield points, where the formula has no
value, are left out). "At the same accuracy": if ours is looser than Yade's on either
force, our program is tightened (``LADDER``: slower final approach, tighter equilibrium
tolerances) and re-measured, up to ``len(LADDER)`` levels; the ratio uses the first level
as accurate as Yade (else the most accurate level, and ``accuracy_matched`` is False).
Our program: the scene's config with the overrides below, the final approach of
``SCENES[name]["approach"]`` (``Approach.creep_profile``: smooth for M-I, with 1000 steps,
and the pump, as their configs; constant speed for the frictionless square, where the smooth
one is no more accurate and slower) and ``DEMParams.skip_kinematic_pairs`` (the scenes'
choice).
``--legacy`` also times the settings before that change (linear creep, all kinematic
pairs, 50 r device) on the same points. Writes ``<out>/bench.json``.
"""

from __future__ import annotations

import dataclasses
import json
import time
from pathlib import Path

import numpy as np

TITLE = "Time per quasi-static point, ours and Yade's: M-I primitive, 4x1 square, 4-module pump"

R = 65e-6  # m, the configs' module radius (the Yade scripts' default)

_SQUARE_4X1 = {
    "config": "square_4x1_single",
    "overrides": {
        "module.mu": 0.0,
        "program.kind": "lifting",
        "program.dH_start_r": 0.05,
        "program.dH_end_r": 3.3,
    },  # fmt: skip
    "points": (24, 8),
    "approach": {"creep_profile": "linear"},
}

#: scene -> config name, config overrides, points (full, --quick), our final approach,
#: fidelity of ours and Yade's script options
SCENES = {
    "primitive_m1": {
        "config": "primitive_m1",
        "overrides": {"program.back_r": 1e-4, "program.dH_start_r": 0.02, "program.dH_end_r": 1.96},
        "points": (12, 4),
        "approach": {"creep_profile": "smooth", "creep_steps": 1000},
    },
    # the same 24 points on both square scenes; mu = 0: the smooth creep (the config's) is
    # no more accurate here and slower (measured), so the constant-speed creep is used
    "square_4x1": {**_SQUARE_4X1, "fidelity": "rigid-frames", "yade": {}},
    "square_4x1_elastic": {**_SQUARE_4X1, "fidelity": "elastic", "yade": {"dynamic_frames": True}},
    "pump_nz4": {
        "config": "pump_nz4",
        "overrides": {"module.mu": 0.0, "program.dH_start_r": 0.05, "program.dH_end_r": 1.9},
        "points": (14, 5),
        "approach": {"creep_profile": "smooth"},
        "device_radius_r": 1e4,
    },
}

#: tightening levels (factors on creep_steps, on unbalanced_tol and force_rtol)
LADDER = ((1.0, 1.0), (2.0, 0.3), (4.0, 0.1))


def add_arguments(p):
    p.add_argument("--scenes", default=",".join(SCENES), help="comma list of " + ",".join(SCENES))
    p.add_argument("--quick", action="store_true", help="fewer points per scene (4, 8, 8, 5)")
    p.add_argument("--no-yade", action="store_true", help="do not run Yade side by side")
    p.add_argument(
        "--legacy", action="store_true", help="also time the earlier settings (linear creep, ...)"
    )
    p.add_argument("--out", default="out/bench", help="output directory (writes bench.json)")


def _warm():
    """Compile (or load) the kernels on a tiny run so that timing excludes compilation."""
    from ..config import configs_dir, load_config
    from ..measure.quasistatic import run_program

    cfg = load_config(configs_dir() / "primitive_m1.yaml").with_overrides(
        {"program.n_points": 1, "program.kind": "lifting"}
    )
    run_program(cfg)


def _config(name: str, n: int):
    from ..config import configs_dir, load_config

    spec = SCENES[name]
    ov = {**spec["overrides"], "program.n_points": int(n)}
    return load_config(configs_dir() / f"{spec['config']}.yaml").with_overrides(ov)


def _scene(name: str, cfg, legacy: bool):
    from ..scenes import build_scene
    from ..scenes.pump import build_pump

    spec = SCENES[name]
    if "device_radius_r" in spec and not legacy:
        sc, mo = cfg.scene, cfg.module
        scene = build_pump(sc.Nz, h_start=sc.h_start_r * sc.r, column_below=sc.column_below,
                           column_above=sc.column_above, planar=sc.planar, name=cfg.name,
                           r=sc.r, tau=cfg.actuation.tau, E=mo.E, mu=mo.mu,
                           ks_ratio=mo.ks_ratio, mass=mo.mass * cfg.dem.mass_scale,
                           device_radius_r=spec["device_radius_r"])  # fmt: skip
    elif spec.get("fidelity") == "rigid-frames":
        from ..fidelity.rigid_frames import scene_from_config

        scene = scene_from_config(cfg)
    else:
        scene = build_scene(cfg)
    if legacy:
        scene.meta["skip_kinematic_pairs"] = False
    return scene


def _max_dev(x, ref) -> float | None:
    x, ref = np.asarray(x, dtype=float), np.asarray(ref, dtype=float)
    ok = np.isfinite(x) & np.isfinite(ref) & (np.abs(ref) > 0)
    return float(np.max(np.abs(x[ok] / ref[ok] - 1.0))) if ok.any() else None


def run_ours(name: str, n: int, level: int = 0, legacy: bool = False) -> dict:
    """Our program on scene ``name`` with n lifting points at tightening ``level``.

    Returns ms_per_point, steps_per_point, the deviations (-), the measured dH (m) and,
    for M-I, the local h (m) of the lifting points.
    """
    from ..measure.quasistatic import Approach, analytic_columns, run_program

    cfg = _config(name, n)
    scene = _scene(name, cfg, legacy)
    ap = Approach.from_program(cfg.program)
    k_steps, k_tol = LADDER[level]
    if legacy:  # the settings before the smooth approach: constant speed, 3000 steps
        ap = dataclasses.replace(ap, creep_profile="linear")
    else:
        ap = dataclasses.replace(ap, **SCENES[name]["approach"])
    ap = dataclasses.replace(ap, creep_steps=int(round(ap.creep_steps * k_steps)),
                             unbalanced_tol=ap.unbalanced_tol * k_tol,
                             force_rtol=ap.force_rtol * k_tol)  # fmt: skip
    t0 = time.perf_counter()
    curve = run_program(cfg, scene=scene, approach=ap)
    wall = time.perf_counter() - t0
    a = curve.arrays()
    dy = a.get("dH_yield_m")
    an = analytic_columns(cfg, a["dH_m"], dy)
    forces = len(curve.lifting) + sum(1 for p in curve.yielding if p.steps > 0)
    out = {
        "points": forces,
        "ms_per_point": 1e3 * wall / forces,
        "steps_per_point": curve.steps / forces,
        "us_per_step": 1e6 * wall / max(curve.steps, 1),
        "max_rel_dev_lifting": _max_dev(a["lifting_N"], an["analytic_lifting_N"]),
        "max_rel_dev_yield": (
            _max_dev(a["yield_N"], an["analytic_yield_N"]) if dy is not None else None
        ),
        "converged": bool(a["lifting_converged"].all()),
        "level": level,
        "creep_profile": ap.creep_profile,
        "creep_steps": ap.creep_steps,
        "unbalanced_tol": ap.unbalanced_tol,
        "skip_kinematic_pairs": bool(scene.meta.get("skip_kinematic_pairs", False)),
        "fidelity": SCENES[name].get("fidelity", "elastic"),
        "n_bodies": int(scene.bodies.n),
        "dH_m": a["dH_m"].tolist(),
    }
    if "h_m" in an:
        out["h_m"] = np.asarray(an["h_m"]).tolist()
    return out


def run_yade(name: str, ours: dict) -> dict:
    """The Yade reference program on the points ``ours`` measured (same scene, same dH/h)."""
    from . import _yade

    cfg = _config(name, len(ours["dH_m"]))
    mu = float(cfg.module.mu)
    if name == "primitive_m1":
        h = np.asarray(ours["h_m"])
        if not np.allclose(h, np.linspace(h[0], h[-1], h.size), rtol=0, atol=1e-6 * R):
            raise RuntimeError("M-I points are not evenly spaced; Yade takes a range")
        res = _yade.mi_primitive(mu=mu, young=cfg.module.E, ks_ratio=cfg.module.ks_ratio,
                                 n_points=int(h.size), h_range=(float(h[0]), float(h[-1])),
                                 down_step=cfg.program.back_r * cfg.scene.r)  # fmt: skip
        forces = 2 * len(res["points"])
    elif name.startswith("square_4x1"):
        res = _yade.square_4x1_points(mu=mu, young=cfg.module.E, ks_ratio=cfg.module.ks_ratio,
                                      dH_points=list(ours["dH_m"]),
                                      **SCENES[name]["yade"])  # fmt: skip
        forces = len(res["points"])
    else:
        res = _yade.pump_column_points(Nz=4, mu=mu, young=cfg.module.E,
                                       ks_ratio=cfg.module.ks_ratio,
                                       dH_points=list(ours["dH_m"]))  # fmt: skip
        forces = len(res["points"])

    def dev(key):
        v = [abs(p[key]) for p in res["points"] if p.get(key) is not None]
        return max(v) if v else None

    return {
        "points": forces,
        "ms_per_point": 1e3 * float(res["wall_s"]) / forces,
        "steps_per_point": float(sum(p["steps"] for p in res["points"])) / forces,
        "max_rel_dev_lifting": dev("rel_dev_lifting"),
        "max_rel_dev_yield": dev("rel_dev_yield") if name == "primitive_m1" else None,
        "yade_version": res.get("yade_version"),
    }


def _looser(ours: dict, ref: dict) -> bool:
    for k in ("max_rel_dev_lifting", "max_rel_dev_yield"):
        a, b = ours.get(k), ref.get(k)
        if a is not None and b is not None and a > b:
            return True
    return False


def _worst(r: dict) -> float:
    return max(v for v in (r["max_rel_dev_lifting"], r["max_rel_dev_yield"], 0.0) if v is not None)


def _pct(x) -> str:
    return "-" if x is None else f"{100 * x:.4f}%"


def run(args) -> dict:
    from ..errors import ConfigError
    from . import _yade

    names = [s.strip() for s in args.scenes.split(",") if s.strip()]
    for n in names:
        if n not in SCENES:
            raise ConfigError(f"--scenes: {n!r} unknown; choose from {sorted(SCENES)}")
    yade = (not args.no_yade) and _yade.yade_available()
    _warm()
    results = {}
    for n in names:
        npts = SCENES[n]["points"][1 if args.quick else 0]
        ours = run_ours(n, npts)
        row = {"ours": ours, "tightened": []}
        if getattr(args, "legacy", False):
            row["legacy"] = run_ours(n, npts, legacy=True)
        if yade:
            ref = run_yade(n, ours)
            row["yade"] = ref
            runs = [ours]
            while _looser(runs[-1], ref) and len(runs) < len(LADDER):
                runs.append(run_ours(n, npts, len(runs)))
            if _looser(runs[-1], ref):  # no level reached Yade's: the most accurate one
                ours = min(runs, key=_worst)
            else:
                ours = runs[-1]
            row["ours"] = ours
            row["tightened"] = [r for r in runs if r is not ours]
            row["accuracy_matched"] = not _looser(ours, ref)
            row["speedup_vs_yade"] = ref["ms_per_point"] / ours["ms_per_point"]
        results[n] = row
    _print(results)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "bench.json").write_text(json.dumps(results, indent=2, default=float))
    print(f"wrote {out / 'bench.json'}")
    return results


def _print(results: dict) -> None:
    print(f"{'scene':13s} {'who':7s} {'pts':>4s} {'ms/pt':>9s} {'steps/pt':>9s} "
          f"{'dev_lift':>10s} {'dev_yield':>10s} {'speed-up':>9s}")  # fmt: skip
    for n, row in results.items():
        rows = [("ours", row["ours"])]
        if "legacy" in row:
            rows.append(("legacy", row["legacy"]))
        if "yade" in row:
            rows.append(("yade", row["yade"]))
        for who, r in rows:
            sp = ""
            if who == "ours" and "speedup_vs_yade" in row:
                sp = f"{row['speedup_vs_yade']:8.1f}x" + ("" if row["accuracy_matched"] else "*")
            print(f"{n:13s} {who:7s} {r['points']:4d} {r['ms_per_point']:9.2f} "
                  f"{r['steps_per_point']:9.0f} {_pct(r['max_rel_dev_lifting']):>10s} "
                  f"{_pct(r['max_rel_dev_yield']):>10s} {sp:>9s}")  # fmt: skip
    if any(not row.get("accuracy_matched", True) for row in results.values()):
        print("* ours is looser than Yade's on this scene after every tightening level")
