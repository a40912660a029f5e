"""``catomenv bench accuracy``: wall time against error for every fidelity level and setting.

Three scenes, each a shortened paper curve (configs/ with program overrides, below):

* ``mi``: the M-I primitive (``primitive_m1``, mu = 0.2, E = 100 MPa), lifting and yield at
  7 local displacements h in [-0.9 r, 0.9 r] (Eq. (16));
* ``square``: the Fig. 8 actuator (``square_8x2_single``, 8x2 single window, mu = 0.2,
  E = 200 MPa), lifting and yield for dH in [0, 2r] (6 points, first cycle);
* ``pump``: the Fig. 17 pump (``pump_nz10``, Nz = 10, mu = 0.04, E = 100 MPa), lifting for
  dH in [0, 2r] (21 points).

Levels and settings (:data:`SETTINGS`): ``elastic`` (the full DEM) and ``rigid-frames``
(:mod:`catomenv.fidelity.rigid_frames`) at several numerical settings (dt safety factor,
equilibrium tolerance, creep steps per increment, wall speed, damping, mass scaling, the
pump's planar mode, the implicit solver ``program.solver = implicit``), and ``analytic``
(Eqs. (1)-(7), (16)). The reference of a scene is the
elastic DEM at the finest setting (``elastic/ref``: dt safety 0.3, tolerances / 10, 3x the
creep steps, half the wall speed). Error = relative L2 norm of the force curve (lifting and
yield points concatenated) against the reference, ``||F - F_ref|| / ||F_ref||``; time = wall
time of the whole curve (s), kernels compiled beforehand. With Yade installed
(:func:`catomenv.bench._yade.yade_available`) Yade's M-I run at its default setting on the
same h points is added (level ``yade``).

Writes ``docs/speed-vs-error.md`` (tables, Pareto fronts marked), ``docs/speed-vs-error.png``
(time against error per scene, Pareto front drawn) and ``docs/speed-vs-error.json`` (the
table that :mod:`catomenv.fidelity.select` reads). ``--quick``: two settings per level
and fewer points (smoke run); ``--out DIR`` writes there instead of docs/.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np

from ..errors import ConfigError

TITLE = "speed vs error: wall time against relative L2 force error per fidelity and setting"

R = 65e-6

#: scene -> (config name, program overrides of the full run, of the quick run)
SCENES = {
    "mi": (
        "primitive_m1",
        {"program.dH_start_r": 0.1, "program.dH_end_r": 1.9, "program.n_points": 7},
        {"program.dH_start_r": 0.1, "program.dH_end_r": 1.9, "program.n_points": 3},
    ),
    "square": (
        "square_8x2_single",
        {"program.dH_start_r": 0.0, "program.dH_end_r": 2.0, "program.n_points": 6},
        {"program.dH_start_r": 0.0, "program.dH_end_r": 1.2, "program.n_points": 4},
    ),
    "pump": (
        "pump_nz10",
        {"program.dH_start_r": 0.0, "program.dH_end_r": 2.0, "program.n_points": 21},
        {"program.dH_start_r": 0.0, "program.dH_end_r": 1.0, "program.n_points": 6},
    ),
}


def _ref_overrides(cfg) -> dict:
    p = cfg.program
    return {
        "dem.dt_safety": 0.3,
        "program.unbalanced_tol": p.unbalanced_tol / 10,
        "program.force_rtol": p.force_rtol / 10,
        "program.creep_steps": 3 * p.creep_steps,
        "program.speed": p.speed / 2,
    }


def _smooth(cfg, steps: int) -> dict | None:
    """Final approach with the sin^2 velocity profile in ``steps`` steps (None if the
    config has no ``program.creep_profile``)."""
    if not hasattr(cfg.program, "creep_profile"):
        return None
    return {"program.creep_profile": "smooth", "program.creep_steps": steps}


#: (level, setting name, overrides as a function of the base config); "ref" is the reference
SETTINGS = [
    ("elastic", "ref", _ref_overrides),
    ("elastic", "default", lambda c: {}),
    ("elastic", "dt0.3", lambda c: {"dem.dt_safety": 0.3}),
    ("elastic", "tol1e-2", lambda c: {"program.unbalanced_tol": 1e-2, "program.force_rtol": 1e-2}),
    ("elastic", "creep1000", lambda c: {"program.creep_steps": 1000}),
    ("elastic", "damp0.6", lambda c: {"dem.damping": 0.6}),
    ("elastic", "speed2x", lambda c: {"program.speed": 2 * c.program.speed}),
    ("elastic", "mass10", lambda c: {"dem.mass_scale": 10.0}),
    ("elastic", "soft10", lambda c: {"module.E": c.module.E / 10}),
    ("elastic", "smooth1000", lambda c: _smooth(c, 1000)),
    ("elastic", "planar", lambda c: {"scene.planar": True} if c.scene.kind == "pump" else None),
    (
        "elastic",
        "fast",
        lambda c: {
            "program.creep_steps": 1000,
            "program.unbalanced_tol": 1e-2,
            "program.force_rtol": 1e-2,
            "dem.damping": 0.6,
        },
    ),
    ("elastic", "implicit", lambda c: {"program.solver": "implicit"}),
    ("rigid-frames", "default", lambda c: {}),
    ("rigid-frames", "implicit", lambda c: {"program.solver": "implicit"}),
    ("rigid-frames", "creep1000", lambda c: {"program.creep_steps": 1000}),
    (
        "rigid-frames",
        "tol1e-2",
        lambda c: {"program.unbalanced_tol": 1e-2, "program.force_rtol": 1e-2},
    ),
    ("rigid-frames", "soft10", lambda c: {"module.E": c.module.E / 10}),
    (
        "rigid-frames",
        "soft10-creep1000",
        lambda c: {"module.E": c.module.E / 10, "program.creep_steps": 1000},
    ),
    ("rigid-frames", "smooth1000", lambda c: _smooth(c, 1000)),
    (
        "rigid-frames",
        "soft10-smooth1000",
        lambda c: (
            None if _smooth(c, 1000) is None else {**_smooth(c, 1000), "module.E": c.module.E / 10}
        ),
    ),  # fmt: skip
    (
        "rigid-frames",
        "soft100-creep1000",
        lambda c: {"module.E": c.module.E / 100, "program.creep_steps": 1000},
    ),
    (
        "rigid-frames",
        "fast",
        lambda c: {
            "program.creep_steps": 1000,
            "program.unbalanced_tol": 1e-2,
            "program.force_rtol": 1e-2,
            "dem.damping": 0.6,
        },
    ),
    ("analytic", "default", lambda c: {}),
]
QUICK = {("elastic", "ref"), ("elastic", "default"), ("rigid-frames", "default"),
         ("rigid-frames", "soft10-creep1000"), ("rigid-frames", "implicit"),
         ("analytic", "default")}  # fmt: skip


def add_arguments(p):
    p.add_argument("--scenes", default=",".join(SCENES), help="comma list of " + ",".join(SCENES))
    p.add_argument("--quick", action="store_true", help="smoke run: fewer settings and points")
    p.add_argument("--no-yade", action="store_true", help="skip the Yade M-I point")
    p.add_argument("--out", default=None, help="output directory (default: docs/)")
    p.add_argument(
        "--replot", default=None, metavar="JSON", help="only rewrite .md/.png from a .json"
    )


# ---------------------------------------------------------------------------- measuring
def measure_forces(cfg, fidelity: str) -> dict:
    """Run the config's loading program at ``fidelity``; forces (N), positions (m), time (s).

    Returns ``dH``, ``lifting``, ``dH_yield``, ``yield`` (NaN where not measured), ``wall_s``
    (wall time, s), ``cpu_s`` (CPU time of this process, s) and ``steps``. ``analytic``
    evaluates Eqs. (1)-(7), (16) at the program's points.
    """
    from ..measure.quasistatic import analytic_columns

    p = cfg.program
    if fidelity == "analytic":
        t0, c0 = time.perf_counter(), time.process_time()
        r = cfg.scene.r
        dH = np.linspace(p.dH_start_r * r, p.dH_end_r * r, p.n_points)
        if cfg.scene.kind != "primitive_m1":
            dH = np.maximum(dH, 0.0)
        dHy = dH - p.back_r * r if p.kind == "lifting_yield" else None
        an = analytic_columns(cfg, dH, dHy)
        out = {
            "dH": dH,
            "lifting": an["analytic_lifting_N"],
            "dH_yield": dHy if dHy is not None else np.full(dH.size, np.nan),
            "yield": an.get("analytic_yield_N", np.full(dH.size, np.nan)),
            "steps": 0,
        }
        if dHy is not None and cfg.scene.kind != "primitive_m1":
            out["yield"] = np.where(dH - p.back_r * r < p.back_r * r, np.nan, out["yield"])
        out["wall_s"] = time.perf_counter() - t0
        out["cpu_s"] = time.process_time() - c0
        return out
    if fidelity == "elastic":
        from ..measure.quasistatic import run_program
    elif fidelity == "rigid-frames":
        from ..fidelity.rigid_frames import run_program
    else:
        raise ConfigError(
            f"fidelity = {fidelity!r} is not allowed; choose one of "
            "['elastic', 'rigid-frames', 'analytic']"
        )
    t0, c0 = time.perf_counter(), time.process_time()
    curve = run_program(cfg)
    wall = time.perf_counter() - t0
    cpu = time.process_time() - c0
    a = curve.arrays()
    n = a["dH_m"].size
    return {
        "dH": a["dH_m"],
        # the forces as measured: the self-checking program reports no force (NaN) at an
        # indeterminate point; the error is that of the measured number, and the points it
        # does not certify are counted apart
        "lifting": a.get("lifting_measured_N", a["lifting_N"]),
        "dH_yield": a.get("dH_yield_m", np.full(n, np.nan)),
        "yield": a.get("yield_measured_N", a.get("yield_N", np.full(n, np.nan))),
        "uncertified": uncertified(a),
        "wall_s": wall,
        "cpu_s": cpu,
        "steps": int(curve.steps),
    }


def uncertified(columns: dict) -> int:
    """Measured points whose status is not certified (:data:`catomenv.measure.adaptive.
    CERTIFIED`; lifting and yield; a point not measured has an empty status)."""
    from ..measure.adaptive import CERTIFIED

    n = 0
    for kind in ("lifting", "yield"):
        st = columns.get(f"{kind}_status")
        if st is not None:
            n += sum(1 for x in st if str(x) not in ("", *CERTIFIED))
    return n


def force_vector(res: dict) -> np.ndarray:
    """Lifting then yield forces of a result as one vector (N)."""
    return np.concatenate([np.asarray(res["lifting"], float), np.asarray(res["yield"], float)])


def rel_l2(f, ref) -> float:
    """Relative L2 error ||f - ref|| / ||ref|| over the entries finite in both (-).

    Eq.-free definition of the issue: the force curve as one vector. An entry finite in
    ``ref`` but not in ``f`` (e.g. an analytic wedge, f = inf) makes the error infinite.
    """
    f = np.asarray(f, dtype=float)
    ref = np.asarray(ref, dtype=float)
    if f.shape != ref.shape:
        raise ConfigError(f"force curves differ in length: {f.shape} vs {ref.shape}")
    have = np.isfinite(ref)
    if not have.any():
        raise ConfigError("the reference force curve has no finite entry")
    if not np.all(np.isfinite(f[have])):
        return math.inf
    return float(np.linalg.norm(f[have] - ref[have]) / np.linalg.norm(ref[have]))


def off_multiples(res: dict, r: float, half_width_r: float = 0.3) -> np.ndarray:
    """Mask over :func:`force_vector` entries whose elongation (lifting dH, yield dH) is
    farther than ``half_width_r * r`` from every multiple of 2r (where Sec. 4.2 puts the
    frame-elasticity discrepancy)."""
    d = np.concatenate([np.asarray(res["dH"], float), np.asarray(res["dH_yield"], float)])
    u = d / (2.0 * r)
    return np.abs(u - np.round(u)) * 2.0 > half_width_r


def pareto(points: list[tuple[float, float]]) -> list[bool]:
    """Mask of the non-dominated (time, error) pairs: no other is at least as fast and as
    accurate and strictly better in one of the two."""
    out = []
    for i, (t, e) in enumerate(points):
        dom = any(
            (t2 <= t and e2 <= e and (t2 < t or e2 < e))
            for j, (t2, e2) in enumerate(points)
            if j != i
        )
        out.append(not dom)
    return out


def _yade_mi(cfg) -> dict | None:
    from . import _yade

    if not _yade.yade_available():
        return None
    p, r = cfg.program, cfg.scene.r
    h = cfg.scene.h_start_r * r + np.linspace(p.dH_start_r * r, p.dH_end_r * r, p.n_points)
    res = _yade.mi_primitive(
        mu=cfg.module.mu,
        young=cfg.module.E,
        ks_ratio=cfg.module.ks_ratio,
        damping=cfg.dem.damping,
        n_points=p.n_points,
        h_range=(float(h[0]), float(h[-1])),
        down_step=p.back_r * r,
    )
    pts = res["points"]
    return {
        "lifting": np.array([q["lifting_N"] for q in pts], dtype=float),
        "yield": np.array(
            [np.nan if q.get("yield_N") is None else q["yield_N"] for q in pts], dtype=float
        ),
        "wall_s": float(res["wall_s"]),
        "cpu_s": float(res["wall_s"]),  # Yade's own timer (one thread)
        "steps": int(res.get("steps_total", 0)),
    }


def _warm():
    """Compile (or load) the kernels of both DEM fidelities before anything is timed."""
    from ..config import configs_dir, load_config

    cfg = load_config(configs_dir() / "primitive_m1.yaml").with_overrides(
        {"program.n_points": 1, "program.kind": "lifting"}
    )
    measure_forces(cfg, "elastic")
    measure_forces(cfg, "rigid-frames")


# ---------------------------------------------------------------------------- output
def _plot(path: Path, rows: list[dict], scenes: list[str]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(scenes), figsize=(5.2 * len(scenes), 4.2), squeeze=False)
    colors = {"elastic": "tab:blue", "rigid-frames": "tab:orange", "analytic": "tab:green",
              "yade": "tab:red"}  # fmt: skip
    for ax, sc in zip(axes[0], scenes):
        rs = [r for r in rows if r["scene"] == sc and r["setting"] != "ref"]
        floor = 1e-6
        for r in rs:
            e = max(r["error"], floor) if math.isfinite(r["error"]) else np.nan
            ax.scatter(max(r["time_s"], 1e-5), e, c=colors[r["level"]], s=40 if r["pareto"] else 18,
                       edgecolors="k" if r["pareto"] else "none", zorder=3)  # fmt: skip
            ax.annotate(f"{r['level'][:1]}:{r['setting']}", (max(r["time_s"], 1e-5), e),
                        fontsize=6, xytext=(3, 2), textcoords="offset points")  # fmt: skip
        front = sorted((r for r in rs if r["pareto"]), key=lambda r: r["time_s"])
        if front:
            ax.step([max(r["time_s"], 1e-5) for r in front],
                    [max(r["error"], floor) for r in front], where="post", c="k", lw=0.8,
                    ls="--", label="Pareto front")  # fmt: skip
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("CPU time of the curve (s)")
        ax.set_ylabel("relative L2 error vs elastic/ref")
        ax.set_title(sc)
        ax.grid(alpha=0.3, which="both")
        for lev, c in colors.items():
            ax.scatter([], [], c=c, label=lev)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _pct(x: float) -> str:
    return f"{100 * x:.3g} %" if math.isfinite(x) else "inf"


def _markdown(rows: list[dict], meta: dict) -> str:
    lines = [
        "# Speed against error of the fidelity levels",
        "",
        "Written by `catomenv bench accuracy` (catomenv/bench/accuracy.py); do not edit by hand.",
        "",
        "Error = relative L2 norm of the force curve (lifting and yield points concatenated)",
        "against the reference `elastic/ref` (elastic DEM, dt safety 0.3, equilibrium",
        "tolerances / 10, 3x creep steps, half wall speed). Time = time of the whole curve",
        "(CPU time of the process, s: on a shared machine it is steadier than the wall time,",
        "also given; kernels compiled beforehand; Yade's time is its own wall clock).",
        "'error off 2r': the same norm over the points farther than 0.3 r from a multiple of",
        "2r, where the paper (Sec. 4.2) places the frame-elasticity discrepancy.",
        "Forces: the measured ones (`*_measured_N`), also where the configs' self-checking",
        "program reports none (NaN: an indeterminate point); 'points not certified' counts",
        "the points of any status but converged and refined.",
        "Pareto front (no setting both faster and more accurate): marked **yes**.",
        "",
        f"Run: {meta['date']}, quick = {meta['quick']}, total {meta['total_s']:.0f} s.",
        "",
    ]
    for sc in meta["scenes"]:
        info = meta["scene_info"][sc]
        lines += [
            f"## {sc}: {info['config']} ({info['desc']})",
            "",
            "| level | setting | overrides | CPU time (s) | wall (s) | error | error off 2r "
            "| speed-up vs elastic/default | DEM steps | points not certified | Pareto |",
            "|---|---|---|---|---|---|---|---|---|---|---|",
        ]
        for r in rows:
            if r["scene"] != sc:
                continue
            err = "ref" if r["setting"] == "ref" and r["level"] == "elastic" else (
                f"{100 * r['error']:.3g} %" if math.isfinite(r["error"]) else "inf")  # fmt: skip
            ov = ", ".join(f"{k}={v}" for k, v in r["overrides"].items()) or "-"
            sp = r.get("speedup_vs_elastic_default")
            lines.append(
                f"| {r['level']} | {r['setting']} | {ov} | {r['time_s']:.3g} | {r['wall_s']:.3g} "
                f"| {err} | {_pct(r['error_off2r'])} | "
                f"{'-' if sp is None else f'{sp:.3g}x'} | {r['steps']} | "
                f"{r.get('uncertified', '-')} | {'**yes**' if r['pareto'] else ''} |"
            )
        lines.append("")
    lines += meta.get("notes", [])
    return "\n".join(lines) + "\n"


def run(args) -> dict:
    from ..config import configs_dir, load_config

    scenes = [s for s in args.scenes.split(",") if s]
    bad = [s for s in scenes if s not in SCENES]
    if bad:
        raise ConfigError(f"--scenes {bad} unknown; choose from {list(SCENES)}")
    out = Path(args.out) if args.out else Path(__file__).resolve().parents[2] / "docs"
    out.mkdir(parents=True, exist_ok=True)
    if args.replot:
        data = json.loads(Path(args.replot).read_text())
        meta, rows = data["meta"], data["rows"]
        meta["notes"] = _notes(rows)
        (out / "speed-vs-error.md").write_text(_markdown(rows, meta))
        _plot(out / "speed-vs-error.png", rows, meta["scenes"])
        print(f"rewrote {out / 'speed-vs-error.md'} and .png from {args.replot}")
        return data
    t_start = time.perf_counter()
    _warm()
    rows, scene_info = [], {}
    for sc in scenes:
        cfg_name, ov_full, ov_quick = SCENES[sc]
        base = load_config(configs_dir() / f"{cfg_name}.yaml").with_overrides(
            ov_quick if args.quick else ov_full
        )
        p = base.program
        scene_info[sc] = {
            "config": cfg_name,
            "desc": f"E = {base.module.E / 1e6:g} MPa, mu = {base.module.mu:g}, "
            f"{p.kind}, dH/r in [{p.dH_start_r:g}, {p.dH_end_r:g}], {p.n_points} points",
            "E_Pa": base.module.E,
            "mu": base.module.mu,
        }
        results = []
        for level, name, fn in SETTINGS:
            if args.quick and (level, name) not in QUICK:
                continue
            ov = fn(base)
            if ov is None:
                continue
            cfg = base.with_overrides(ov) if ov else base
            res = measure_forces(cfg, level)
            results.append((level, name, ov, res))
            print(f"  {sc:7s} {level:12s} {name:16s} {res['cpu_s']:8.3f} s cpu "
                  f"{res['wall_s']:8.3f} s wall", flush=True)  # fmt: skip
        if sc == "mi" and not args.no_yade:
            try:
                y = _yade_mi(base)
            except Exception as exc:  # noqa: BLE001  (Yade failures are reported, not fatal)
                print(f"  Yade M-I run failed: {exc}")
                y = None
            if y is not None:
                results.append(("yade", "default", {}, y))
        ref = force_vector(results[0][3])
        off = off_multiples(results[0][3], base.scene.r)
        t_def = next(r[3]["cpu_s"] for r in results if r[:2] == ("elastic", "default"))
        srows = []
        for level, name, ov, res in results:
            e = rel_l2(force_vector(res), ref)
            srows.append({
                "scene": sc,
                "level": level,
                "setting": name,
                "overrides": {k: v for k, v in ov.items()},
                "wall_s": float(res["wall_s"]),
                "cpu_s": float(res["cpu_s"]),
                "time_s": float(res["cpu_s"]),
                "error": 0.0 if (level, name) == ("elastic", "ref") else e,
                "error_off2r": 0.0 if (level, name) == ("elastic", "ref") else rel_l2(
                    force_vector(res)[off], ref[off]),
                "steps": int(res["steps"]),
                "uncertified": int(res.get("uncertified", 0)),
                "speedup_vs_elastic_default": t_def / max(res["cpu_s"], 1e-12),
                "lifting_N": [float(x) for x in res["lifting"]],
                "yield_N": [float(x) for x in res["yield"]],
                "dH_m": [float(x) for x in results[0][3]["dH"]],
                "dH_yield_m": [float(x) for x in results[0][3]["dH_yield"]],
            })  # fmt: skip
        cand = [r for r in srows if r["setting"] != "ref" or r["level"] != "elastic"]
        mask = pareto([(r["time_s"], r["error"]) for r in cand])
        for r in srows:
            r["pareto"] = False
        for r, m in zip(cand, mask):
            r["pareto"] = bool(m)
        rows += srows
    total = time.perf_counter() - t_start
    meta = {
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "quick": bool(args.quick),
        "total_s": total,
        "scenes": scenes,
        "scene_info": scene_info,
        "notes": _notes(rows),
    }
    print(f"{'scene':7s} {'level':12s} {'setting':10s} {'time s':>9s} {'error':>10s} pareto")
    for r in rows:
        print(f"{r['scene']:7s} {r['level']:12s} {r['setting']:10s} {r['time_s']:9.3f} "
              f"{100 * r['error']:9.3f}% {'*' if r['pareto'] else ''}")  # fmt: skip
    stem = "speed-vs-error"
    (out / f"{stem}.json").write_text(
        json.dumps({"meta": meta, "rows": rows}, indent=1, default=_json_default)
    )
    (out / f"{stem}.md").write_text(_markdown(rows, meta))
    _plot(out / f"{stem}.png", rows, scenes)
    print(f"wrote {out / (stem + '.md')}, .png and .json ({total:.0f} s)")
    return {"meta": meta, "rows": rows}


def _json_default(x):
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    if isinstance(x, np.bool_):
        return bool(x)
    raise TypeError(type(x).__name__)


def _rigid_cost_line(rows: list[dict]) -> str:
    """Square: elastic/ref against rigid-frames/default lifting forces at multiples of 2r."""
    rs = {(r["level"], r["setting"]): r for r in rows if r["scene"] == "square"}
    ref, rig = rs.get(("elastic", "ref")), rs.get(("rigid-frames", "default"))
    if not (ref and rig and "dH_m" in ref):
        return ""
    r = R
    parts = []
    for k, d in enumerate(ref["dH_m"]):
        u = d / (2 * r)
        if abs(u - round(u)) < 0.05:
            fe, fr = ref["lifting_N"][k], rig["lifting_N"][k]
            parts.append(f"{100 * (1 - fe / fr):.0f} % at dH = {d / r:.1f} r")
    return ", ".join(parts)


def _worst_point_line(rows: list[dict], scene: str) -> str:
    """Largest deviation of elastic/default from elastic/ref over the lifting points."""
    rs = {(r["level"], r["setting"]): r for r in rows if r["scene"] == scene}
    ref, e = rs.get(("elastic", "ref")), rs.get(("elastic", "default"))
    if not (ref and e and "dH_m" in ref):
        return ""
    a, b = np.array(e["lifting_N"]), np.array(ref["lifting_N"])
    k = int(np.nanargmax(np.abs(a - b)))
    return (
        f"dH = {ref['dH_m'][k] / R:.2g} r: {a[k] * 1e6:.3g} uN against {b[k] * 1e6:.3g} uN "
        f"of the reference"
    )


def _notes(rows: list[dict]) -> list[str]:
    """Summary (rigid-frames and the cheapest settings against elastic) and notes."""
    out = ["## Summary", ""]
    for sc in dict.fromkeys(r["scene"] for r in rows):
        rs = {(r["level"], r["setting"]): r for r in rows if r["scene"] == sc}
        e, g = rs.get(("elastic", "default")), rs.get(("rigid-frames", "default"))
        if e and g:
            out.append(
                f"* {sc}: rigid-frames/default {e['time_s'] / max(g['time_s'], 1e-12):.3g}x "
                f"faster than elastic/default, error {_pct(g['error'])} (elastic/default "
                f"{_pct(e['error'])}); away from multiples of 2r {_pct(g['error_off2r'])} "
                f"(elastic/default {_pct(e['error_off2r'])})."
            )
        rig = [r for r in rows if r["scene"] == sc and r["level"] == "rigid-frames"]
        if e and rig:
            best = min(rig, key=lambda r: r["time_s"])
            out.append(
                f"  Fastest rigid-frames setting `{best['setting']}`: "
                f"{e['time_s'] / max(best['time_s'], 1e-12):.3g}x faster than elastic/default, "
                f"error {_pct(best['error'])} (off 2r {_pct(best['error_off2r'])})."
            )
    cost = _rigid_cost_line(rows)
    worst = _worst_point_line(rows, "pump")
    out += [
        "",
        "## Notes",
        "",
        "* **Levels.** `elastic`: the full DEM (catomenv.physics). `rigid-frames`",
        "  (catomenv/fidelity/rigid_frames.py): every fixed module kinematic (lower frame at",
        "  rest, upper frame moving with the wall), strong bonds and kinematic-kinematic",
        "  contacts dropped, unreachable fixed modules culled, force = reaction of the active",
        "  modules on the upper frame. `analytic`: Eqs. (1)-(7), (16) (no DEM).",
        "* **What rigid frames cost.** Frame elasticity and friction between sliding layers.",
        "  On the 8x2 square at E = 200 MPa this is the Fig. 8 discrepancy near multiples of",
        "  2r: there the elastic lifting force of the reference is below the rigid one"
        + (f" ({cost})" if cost else "")
        + ";",
        "  the windows shorten under load and squeeze the active modules (Sec. 4.2, Fig. 13).",
        "  Rigid-frames reproduces the analytic curve there, so its whole-curve error is",
        "  dominated by those points; away from them ('error off 2r') it is within about",
        "  1-2 % of the reference. On the M-I primitive and the pump the builders' frames are",
        "  already kinematic: rigid-frames gives the elastic numbers.",
        "* **Pump.** The L2 norm is dominated by single outliers near the sawtooth's peaks"
        + (f"; the largest deviation of elastic/default is at {worst}" if worst else "")
        + ".",
        "* **Settings.** `dt0.3`: dt = 0.3 x P-wave step; `tol1e-2`: equilibrium tolerances",
        "  1e-2; `creepN`: N steps of final approach per increment; `damp0.6`: Cundall damping",
        "  0.6; `mass10`: density x 10 (dt x 3.2, but the active modules then roll 3.2x slower:",
        "  no net gain); `speed2x`: twice the wall speed of the fast move; `softN`: contact",
        "  stiffness E/N (stiffness scaling: the quasi-static forces of rigid bodies do not",
        "  depend on E, overlaps grow as tau/(E r^3); dt grows as sqrt(N)); `planar` (pump",
        "  only): out-of-plane DOFs of the actives blocked (the column moves in its plane",
        "  anyway: same numbers, same cost); `fast`: creep 1000 + tol 1e-2 + damping 0.6;",
        "  `smoothN`: final approach of N steps with the sin^2 velocity profile.",
        "  Adaptive time steps are not implemented (the P-wave dt is already the stability",
        "  limit of the stiffest contact; the cost is in relaxation, not in dt).",
        "* **Cost model.** The DEM steps per point are set by the active modules' catch-up",
        "  and ringing, which rigid frames do not shorten; rigid-frames gains per step (fewer",
        "  contact rows and dynamic bodies), and softer contacts and fewer creep steps cut",
        "  the steps.",
        "",
    ]
    return out
