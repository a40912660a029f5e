"""``catomenv bench configs``: per-point speed of every shipped scene config as a user runs it,
and against Yade 2023.02a on the same scene and program.

For each scene config in ``configs/`` (those :func:`catomenv.config.load_config` accepts:
primitives, pumps, squares; the RL / train / eval configs are not scenes), four
measurements, in this order:

1. ``in_process``: :func:`catomenv.measure.measure_curve` (what ``catomenv measure`` runs)
   on the config as shipped, in this process after a warm-up run of the same config (2
   points), so no compilation or cache loading is counted. Program: the config's (the
   self-checking program of :mod:`catomenv.measure.adaptive` when ``program.tolerance > 0``,
   the default 0.01 of every shipped config; the fixed one at 0). Wall time
   (``perf_counter``) and CPU time (``process_time``) of the call, including the scene
   build, the initial settling and, for the self-checking program, every diagnostic and
   refinement; per point = that / the number of *measured forces* (lifting points plus
   yield points that were measured; the yield point the program skips at dH ~ 0 of a
   square is not one). DEM steps per point likewise (all DEM steps, settling included).
2. ``cli``: the README's command ``catomenv measure configs/<name>.yaml --out DIR`` as a
   subprocess (``python -m catomenv.cli measure ...``, the entry point's own function),
   wall time and CPU time (getrusage of the child) from start to exit: Python
   and package start-up, Numba cache loading (``warm``: the cache this process just
   filled; ``cold``: an empty ``NUMBA_CACHE_DIR``, i.e. compilation, for ``--cold``
   configs), the run, CSV + PNG. Its ``summary.json`` gives ``ms_per_point`` as the CLI
   prints it: the in-process wall time of that run (cache loading included) / its
   ``points`` (lifting + yield rows, the skipped yield point counted).
3. ``ours_fixed``: the first ``--yade-points`` measured forces of the *fixed* program
   (``program.tolerance = 0``; :func:`catomenv.measure.quasistatic.run_program` stopped
   after them), per point wall / CPU time and DEM steps; it gives the increments (dz) that
   Yade repeats.
4. ``yade``: ``yade_scripts/scene_program.py`` (catomenv's fixed program in Yade: the same
   scene exported body by body, same dt, increments, final approach, tolerances, check
   interval and average; :func:`catomenv.bench._yade.scene_program`), stopped after the
   point at which ``--yade-budget`` CPU seconds are spent. Per point CPU and wall time of
   the script's points (settling excluded and reported apart; the index rule runs in
   Python every step, its CPU time reported apart), DEM steps per point, and the ratios
   Yade / ours over the same points. Where the Yade program differs: no deactivation
   (the points compared end before our first one), no wedged test, no self-checking.

Writes ``<out>/bench.json`` (:data:`SCHEMA` lists the keys) and ``<out>/bench.md`` (the
README's table, :func:`markdown_table`) and prints two tables.
"""

from __future__ import annotations

import json
import math
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

TITLE = "Per point as a user runs it: every shipped scene config (CLI, in-process) and Yade"

#: keys of every config's entry in bench.json (the tests check them)
SCHEMA = {
    "config": str,
    "scene_kind": str,
    "n_bodies": int,
    "n_active": int,
    "dt_s": float,
    "program": dict,
    "in_process": dict,
    "cli": dict,
    "ours_fixed": dict,
    "yade": dict,
    "ratios": dict,
}
#: keys of a per-point block (in_process, ours_fixed, yade)
BLOCK_KEYS = ("forces", "wall_s", "cpu_s", "steps", "ms_per_point_wall", "ms_per_point_cpu",
              "steps_per_point")  # fmt: skip


class StopAfter(Exception):
    """Raised by :class:`PointClock` after its limit of points (ends run_program early)."""


class PointClock:
    """``on_point`` callback of run_program / measure_curve: wall and CPU clock, DEM steps,
    kind, dH (m), force (N), status and deactivations after each measured point; raises
    :class:`StopAfter` after ``limit`` points (None: never)."""

    def __init__(self, limit: int | None = None):
        self.limit = limit
        self.t0 = (time.perf_counter(), time.process_time())
        self.points: list[dict] = []
        self.driver = None

    def start(self) -> None:
        self.t0 = (time.perf_counter(), time.process_time())

    def __call__(self, drv, point, kind, k):
        self.driver = drv
        self.points.append({
            "kind": kind,
            "dH_m": float(point.dH),
            "force_N": float(point.force),
            "point_steps": int(point.steps),
            "steps_total": int(drv.steps),
            "status": str(point.status),
            "released": int(drv.released.sum()),
            "wall_s": time.perf_counter() - self.t0[0],
            "cpu_s": time.process_time() - self.t0[1],
        })  # fmt: skip
        if self.limit is not None and len(self.points) >= self.limit:
            raise StopAfter


def per_point_block(forces: int, wall_s: float, cpu_s: float, steps: int) -> dict:
    """The per-point figures of one run: totals and per measured force (ms, DEM steps)."""
    if forces < 1:
        raise ValueError(f"forces must be >= 1, got {forces}")
    return {
        "forces": int(forces),
        "wall_s": float(wall_s),
        "cpu_s": float(cpu_s),
        "steps": int(steps),
        "ms_per_point_wall": 1e3 * wall_s / forces,
        "ms_per_point_cpu": 1e3 * cpu_s / forces,
        "steps_per_point": steps / forces,
    }


def measured_forces(lifting_steps, yield_steps=None) -> int:
    """Number of measured forces: every lifting point, the yield points with DEM steps
    (a skipped yield point has 0 steps and a NaN force)."""
    n = len(lifting_steps)
    if yield_steps is not None:
        n += sum(1 for s in yield_steps if s > 0)
    return n


def plan_from_points(points: list[dict], cfg=None, creep: float | None = None) -> list:
    """The increments [(kind, dz m)] that produced the clock's points: what Yade repeats.

    With the config and the driver's ``creep`` (m): the increments exactly as
    :func:`catomenv.measure.quasistatic.run_program` computed them (lifting: target - dH,
    at least the creep; yield: -back_r r), so a replay on a fresh driver is bit-identical.
    Without: dH_k - dH_{k-1} (dH_{-1} = 0), equal to rounding.
    """
    out, prev, k = [], 0.0, 0
    if cfg is not None:
        import numpy as np

        p, r = cfg.program, cfg.scene.r
        targets = np.linspace(p.dH_start_r * r, p.dH_end_r * r, p.n_points)
        back = p.back_r * r
    for pt in points:
        if cfg is None:
            dz = pt["dH_m"] - prev
        elif pt["kind"] == "lifting":
            dz = float(targets[k]) - prev
            dz = creep if dz < creep else dz
            k += 1
        else:
            dz = -back
        out.append((pt["kind"], dz))
        prev = pt["dH_m"]
    return out


def before_deactivation(points: list[dict]) -> int:
    """How many leading points end with no module deactivated (the Yade program has no
    deactivation, Sec. 3.1.1)."""
    for k, p in enumerate(points):
        if p["released"] > 0:
            return k
    return len(points)


def ratios(ours: dict, yade: dict) -> dict:
    """Yade / ours per point (CPU, wall, DEM steps), over the same points."""
    def r(a, b):
        return a / b if b > 0 else math.nan

    out = {
        "cpu_per_point": r(yade["ms_per_point_cpu"], ours["ms_per_point_cpu"]),
        "wall_per_point": r(yade["ms_per_point_wall"], ours["ms_per_point_wall"]),
        "steps_per_point": r(yade["steps_per_point"], ours["steps_per_point"]),
    }
    if "ms_per_point_cpu_no_reconnect" in yade:
        out["cpu_per_point_no_reconnect"] = r(yade["ms_per_point_cpu_no_reconnect"],
                                              ours["ms_per_point_cpu"])  # fmt: skip
    return out


def scene_configs(directory=None) -> list[str]:
    """Names of the scene configs in ``directory`` (default: the package's configs/)."""
    from ..config import configs_dir, load_config
    from ..errors import ConfigError

    d = Path(directory) if directory is not None else configs_dir()
    out = []
    for p in sorted(d.glob("*.yaml")):
        try:
            load_config(p)
        except ConfigError:
            continue
        out.append(p.stem)
    return out


def parse_configs(text: str, known: list[str]) -> list[str]:
    """``--configs``: "all" or a comma list of names from ``known``."""
    from ..errors import ConfigError

    if text.strip() == "all":
        return list(known)
    names = [s.strip() for s in text.split(",") if s.strip()]
    if not names:
        raise ConfigError("--configs must name at least one config (or 'all')")
    for n in names:
        if n not in known:
            raise ConfigError(f"--configs: {n!r} is not a scene config; choose from {known}")
    return names


def add_arguments(p):
    p.add_argument("--configs", default="all", help="comma list of scene configs, or 'all'")
    p.add_argument("--yade-points", type=int, default=4,
                   help="measured forces of the fixed program compared with Yade (1-50)")
    p.add_argument("--yade-budget", type=float, default=100.0,
                   help="Yade CPU seconds per config: its run stops after the point that "
                        "passes it (at least one point)")
    p.add_argument("--repeat", type=int, default=3,
                   help="runs of our fixed program's first points; the one with the least "
                        "CPU time is reported (1-20)")
    p.add_argument("--no-yade", action="store_true", help="do not run Yade")
    p.add_argument("--no-cli", action="store_true", help="do not run the CLI subprocess")
    p.add_argument("--cold", default="first",
                   help="configs whose CLI run also starts from an empty Numba cache: "
                        "'first' (the first config), 'all', 'none' or a comma list")
    p.add_argument("--reconcile", type=int, default=0, metavar="ROUNDS",
                   help="also time the M-I per-point figures side by side (bench points, "
                        "run_program as shipped / fixed, measure_curve), ROUNDS rounds")
    p.add_argument("--solvers", default="relax",
                   help="comma list of program.solver values run side by side (relax, "
                        "implicit); the first is the row's main block, Yade runs once")
    p.add_argument("--out", default="out/bench/configs",
                   help="output directory (bench.json, bench.md)")


def parse_solvers(text: str) -> list[str]:
    """``--solvers``: a comma list of distinct :data:`catomenv.defaults.SOLVERS`."""
    from ..defaults import SOLVERS
    from ..errors import ConfigError

    names = [x.strip() for x in str(text).split(",") if x.strip()]
    if not names or len(set(names)) != len(names) or any(n not in SOLVERS for n in names):
        raise ConfigError(f"--solvers = {text!r}; allowed: a comma list of distinct values "
                          f"from {list(SOLVERS)}")  # fmt: skip
    return names


def solver_agreement(ref: dict, other: dict, tol: float) -> dict:
    """Point by point, the forces of two solvers' runs of one config (``measure_curve``
    columns): over the points ``ref`` certifies (status in
    :data:`catomenv.measure.adaptive.CERTIFIED`, both forces
    finite) the relative difference |F - F_ref| / max(|F_ref|, 1e-3 max |F_ref|) (N / N),
    its median and maximum, the points above ``tol`` (the config's tolerance) with their
    statuses; the points ``ref`` certifies and the other does not (``other_flagged``); and
    for every point ``ref`` does not certify, the other run's status."""
    import numpy as np

    from ..measure.adaptive import CERTIFIED

    diffs, above, flagged, other_flagged = [], [], [], []
    for kind, fcol in (("lifting", "lifting_N"), ("yield", "yield_N")):
        fr, fo = np.asarray(ref.get(fcol, [])), np.asarray(other.get(fcol, []))
        sr, so = ref.get(f"{kind}_status"), other.get(f"{kind}_status")
        if sr is None or so is None or len(fr) != len(fo):
            continue
        scale = 1e-3 * float(np.nanmax(np.abs(fr))) if np.isfinite(fr).any() else 0.0
        dh = ref.get("dH_m" if kind == "lifting" else "dH_yield_m")
        for k in range(len(fr)):
            if str(sr[k]) == "":  # a point not measured (the skipped yield point)
                continue
            at = {"kind": kind, "dH_m": float(dh[k]), "ref_status": str(sr[k]),
                  "status": str(so[k]), "ref_N": float(fr[k]), "N": float(fo[k])}  # fmt: skip
            if str(sr[k]) not in CERTIFIED:
                flagged.append(at)
                continue
            if str(so[k]) not in CERTIFIED or not np.isfinite(fo[k]):
                other_flagged.append(at)  # certified by ref, not by the other
                continue
            d = abs(fo[k] - fr[k]) / max(abs(fr[k]), scale, 1e-300)
            diffs.append(d)
            if d > tol:
                above.append({**at, "rel": float(d)})
    return {
        "certified": len(diffs),
        "median_rel": float(np.median(diffs)) if diffs else None,
        "max_rel": float(max(diffs)) if diffs else None,
        "tolerance": float(tol),
        "above_tolerance": above,
        "ref_flagged": flagged,
        "ref_flagged_also_flagged": sum(1 for f in flagged if f["status"] not in CERTIFIED),
        "other_flagged": other_flagged,
    }


def check_args(args, known: list[str]) -> tuple[list[str], set[str]]:
    """Validate the options; return (configs, configs with a cold CLI run)."""
    from ..validation import check_int, check_real

    names = parse_configs(args.configs, known)
    parse_solvers(getattr(args, "solvers", "relax"))
    check_int("--yade-points", args.yade_points, 1, 50)
    check_int("--reconcile", getattr(args, "reconcile", 0), 0, 100)
    check_int("--repeat", getattr(args, "repeat", 1), 1, 20)
    check_real("--yade-budget", args.yade_budget, 0.0, 7200.0, lo_open=True, unit="s")
    c = args.cold.strip()
    cold = (set() if c == "none" else set(names) if c == "all"
            else {names[0]} if c == "first" else set(parse_configs(c, names)))  # fmt: skip
    return names, cold


def _cfg(name, **over):
    from ..config import configs_dir, load_config

    cfg = load_config(configs_dir() / f"{name}.yaml")
    return cfg.with_overrides(over) if over else cfg


def _solver_over(solver: str | None) -> dict:
    return {} if solver is None else {"program.solver": solver}


def run_in_process(name: str, solver: str | None = None) -> tuple[dict, dict]:
    """measure_curve on the shipped config (``program.solver = solver`` if given) after a
    2-point warm-up; (block, details: info, driver, columns)."""
    from ..measure import measure_curve

    over = _solver_over(solver)
    measure_curve(_cfg(name, **{"program.n_points": 2}, **over))  # warm-up: kernels loaded
    cfg = _cfg(name, **over)
    clock = PointClock()
    w0, c0 = time.perf_counter(), time.process_time()
    cols, info = measure_curve(cfg, snapshots=clock)
    wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    ys = cols.get("yield_steps")
    forces = measured_forces(cols["lifting_steps"], ys)
    block = per_point_block(forces, wall, cpu, int(info["steps"]))
    block["cli_points"] = int(info["points"])  # how `catomenv measure` counts
    block["statuses"] = {k: v for k, v in info.items() if k.startswith(("lifting_", "yield_"))}
    block["released"] = clock.points[-1]["released"] if clock.points else 0
    drv = clock.driver
    details = {"info": info, "drv": drv, "cols": cols}
    return block, details


def run_cli(name: str, cold: bool) -> dict:
    """``catomenv measure configs/<name>.yaml --out DIR`` as a subprocess: wall, CPU (s)."""
    from ..config import configs_dir

    with tempfile.TemporaryDirectory(prefix="catomenv-bench-cli-") as tmp:
        out = Path(tmp) / "out"
        cmd = [sys.executable, "-m", "catomenv.cli", "measure",
               str(configs_dir() / f"{name}.yaml"), "--out", str(out)]  # fmt: skip
        env = dict(os.environ)
        if cold:
            env["NUMBA_CACHE_DIR"] = str(Path(tmp) / "numba-cache")
        r0, w0 = resource.getrusage(resource.RUSAGE_CHILDREN), time.perf_counter()
        proc = subprocess.run(cmd, env=env, capture_output=True, text=True)
        wall = time.perf_counter() - w0
        r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        if proc.returncode != 0:
            from ..errors import CatomenvError

            raise CatomenvError(f"{' '.join(cmd)} failed ({proc.returncode}): "
                                f"{proc.stderr.strip()[-800:]}")  # fmt: skip
        summary = json.loads((out / "summary.json").read_text())
    return {
        "command": f"catomenv measure configs/{name}.yaml --out DIR",
        "numba_cache": "cold (empty NUMBA_CACHE_DIR)" if cold else "warm",
        "wall_s": wall,
        "cpu_s": (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime),
        "summary_wall_s": float(summary["wall_s"]),
        "summary_points": int(summary["points"]),
        "summary_ms_per_point": float(summary["ms_per_point"]),
        "steps": int(summary["steps"]),
    }


def run_ours_fixed(name: str, k: int, solver: str | None = None) -> tuple[dict, list, object]:
    """The first k measured forces of the fixed program (``program.solver = solver`` if
    given); (block, points, driver)."""
    from ..measure.quasistatic import run_program
    from ..scenes import build_scene

    over = _solver_over(solver)
    cfg = _cfg(name, **{"program.tolerance": 0.0}, **over)
    scene = build_scene(cfg)
    run_program(_cfg(name, **{"program.tolerance": 0.0, "program.n_points": 1},
                     **over))  # warm-up  # fmt: skip
    clock = PointClock(limit=k)
    w0, c0 = time.perf_counter(), time.process_time()
    try:
        run_program(cfg, scene=scene, on_point=clock)
    except StopAfter:
        pass
    wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    pts = clock.points
    block = per_point_block(len(pts), wall, cpu, pts[-1]["steps_total"])
    block["settle_steps"] = pts[0]["steps_total"] - pts[0]["point_steps"]
    return block, pts, clock.driver


def run_yade_on(name: str, pts: list[dict], drv, budget: float) -> dict:
    """Yade's run of the fixed program on the increments of ``pts`` (ours_fixed)."""
    from ..scenes import build_scene
    from . import _yade

    cfg = _cfg(name, **{"program.tolerance": 0.0})
    n = before_deactivation(pts)
    if n == 0:
        return {"skipped": "a module deactivated in the first point (Yade has no deactivation)"}
    plan = plan_from_points(pts[:n], cfg, drv.creep)
    usage: dict = {}
    res = _yade.scene_program(build_scene(cfg), plan, dt=drv.sim.dt, approach=drv.approach,
                              creep=drv.creep, creep_steps=drv.creep_steps,
                              damping=cfg.dem.damping, cpu_budget_s=budget,
                              usage=usage, timeout=max(600.0, 20 * budget))  # fmt: skip
    yp = res["points"]
    if not yp:
        ab = res.get("aborted_point") or {}
        return {"skipped": f"the first point did not finish within 2x the budget ({budget:g} "
                           f"CPU s): {ab.get('steps')} steps, {ab.get('cpu_s')} CPU s",
                "aborted_point": ab}  # fmt: skip
    block = per_point_block(len(yp), sum(p["wall_s"] for p in yp), sum(p["cpu_s"] for p in yp),
                            sum(p["steps"] for p in yp))  # fmt: skip
    rec = sum(p["reconnect_cpu_s"] for p in yp)
    block["reconnect_cpu_s"] = rec
    block["ms_per_point_cpu_no_reconnect"] = 1e3 * (block["cpu_s"] - rec) / len(yp)
    block["settle"] = st = res["settle"]
    # as ours is clocked: from the start of the program (initial settling included)
    ws = per_point_block(len(yp), block["wall_s"] + st["wall_s"], block["cpu_s"] + st["cpu_s"],
                         block["steps"] + st["steps"])  # fmt: skip
    ws["ms_per_point_cpu_no_reconnect"] = 1e3 * (
        ws["cpu_s"] - rec - st["reconnect_cpu_s"]) / len(yp)
    block["with_settle"] = ws
    block["process_cpu_s"] = usage.get("cpu_s")
    block["process_wall_s"] = usage.get("wall_s")
    block["budget_hit"] = bool(res["budget_hit"])
    block["aborted_point"] = res.get("aborted_point")
    block["compared_points"] = len(yp)
    block["n_interactions"] = res["n_interactions"]
    block["yade_version"] = res["yade_version"]
    block["points"] = [{k: p[k] for k in ("kind", "dH_m", "force_N", "steps", "cpu_s",
                                          "converged")} for p in yp]  # fmt: skip
    dev = [abs(y["force_N"] / o["force_N"] - 1.0) for y, o in zip(yp, pts)
           if o["force_N"] != 0 and math.isfinite(o["force_N"])]  # fmt: skip
    block["max_rel_force_diff"] = max(dev) if dev else None
    return block


def fixed_prefix(pts: list[dict], n: int) -> dict:
    """Per-point figures of ours over the first n points of ``pts`` (ours_fixed), from the
    clock: from the start of run_program (driver, initial settling) to the n-th point."""
    p = pts[n - 1]
    return per_point_block(n, p["wall_s"], p["cpu_s"], p["steps_total"])


def _fixed_runs(name: str, args, solver: str | None):
    runs = [run_ours_fixed(name, args.yade_points, solver)
            for _ in range(getattr(args, "repeat", 1))]  # fmt: skip
    fx, pts, fdrv = min(runs, key=lambda x: x[0]["cpu_s"])
    fx["repeat_cpu_s"] = [x[0]["cpu_s"] for x in runs]
    if any(x[1][-1]["steps_total"] != pts[-1]["steps_total"] for x in runs):
        raise RuntimeError(f"{name}: the fixed program is not deterministic")
    fx["points"] = pts
    return fx, pts, fdrv


def bench_config(name: str, args, cold: bool, yade: bool) -> dict:
    solvers = parse_solvers(getattr(args, "solvers", "relax"))
    main = solvers[0] if len(solvers) > 1 or solvers != ["relax"] else None
    cfg = _cfg(name, **_solver_over(main))
    ip, det = run_in_process(name, main)
    drv, info = det["drv"], det["info"]
    row = {
        "config": name,
        "scene_kind": cfg.scene.kind,
        "n_bodies": int(info.get("n_bodies", drv.sim.bodies.n)),
        "n_active": int(info.get("n_active", drv.scene.n_active)),
        "dt_s": float(drv.sim.dt),
        "program": {
            "kind": cfg.program.kind,
            "n_points": int(cfg.program.n_points),
            "tolerance": float(cfg.program.tolerance),
            "self_checking": bool(cfg.program.tolerance > 0),
            "solver": cfg.program.solver,
            "creep_profile": drv.approach.creep_profile,
            "creep_steps": int(drv.creep_steps),
            "creep_m": float(drv.creep),
            "unbalanced_tol": float(drv.approach.unbalanced_tol),
            "force_rtol": float(drv.approach.force_rtol),
            "check_every": int(drv.approach.check_every),
        },
        "in_process": ip,
        "cli": {},
        "ours_fixed": {},
        "yade": {},
        "ratios": {},
    }
    if not args.no_cli:
        try:
            row["cli"]["warm"] = run_cli(name, cold=False)
            if cold:
                row["cli"]["cold"] = run_cli(name, cold=True)
        except Exception as exc:  # a failed run is a result of the bench, not its end
            row["cli"]["error"] = f"{type(exc).__name__}: {exc}"
    fx, pts, fdrv = _fixed_runs(name, args, main)
    row["ours_fixed"] = fx
    others = {}
    for sv in solvers[1:]:
        oip, odet = run_in_process(name, sv)
        ofx, _, _ = _fixed_runs(name, args, sv)
        others[sv] = {"in_process": oip, "ours_fixed": ofx,
                      "agreement": solver_agreement(det["cols"], odet["cols"],
                                                    cfg.program.tolerance or 0.01),
                      "speedup_in_process_cpu": ip["ms_per_point_cpu"] / oip["ms_per_point_cpu"],
                      "speedup_fixed_cpu": fx["ms_per_point_cpu"] / ofx["ms_per_point_cpu"]}
    if others:
        row["solvers"] = others
    if yade:
        try:
            y = run_yade_on(name, pts, fdrv, args.yade_budget)
        except Exception as exc:
            y = {"skipped": f"{type(exc).__name__}: {str(exc)[-600:]}"}
        row["yade"] = y
        if "skipped" not in y:
            n = y["compared_points"]
            ours_n = fixed_prefix(pts, n)
            row["ours_fixed"]["first_n"] = ours_n
            row["ratios"] = ratios(ours_n, y["with_settle"])
            for o in others.values():
                opts = o["ours_fixed"]["points"]
                if len(opts) >= n:
                    o["ours_fixed"]["first_n"] = on = fixed_prefix(opts, n)
                    o["ratios"] = ratios(on, y["with_settle"])
    return row


def run(args) -> dict:
    from . import _yade

    known = scene_configs()
    names, cold = check_args(args, known)
    yade = (not args.no_yade) and _yade.yade_available()
    results = {"configs": {}, "load_start": os.getloadavg(), "yade": yade}
    for name in names:
        print(f"[bench configs] {name} ...", flush=True)
        results["configs"][name] = bench_config(name, args, name in cold, yade)
    if getattr(args, "reconcile", 0):
        results["reconcile_m1"] = reconcile_m1(args.reconcile)
    results["load_end"] = os.getloadavg()
    print(format_tables(results))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "bench.json").write_text(json.dumps(results, indent=1, default=float))
    (out / "bench.md").write_text(markdown_table(results))
    print(f"wrote {out / 'bench.json'} and {out / 'bench.md'}")
    return results


#: the M-I per-point figures reconciled by --reconcile (name -> what it runs)
RECONCILE = {
    "bench_points": "catomenv bench points' M-I row (run_ours: 12 + 12 points, back 1e-4 r, "
                    "final approach 1000 steps, self-checking)",
    "run_program": "run_program(configs/primitive_m1.yaml) as shipped (25 + 25 points, "
                   "3000-step final approach, self-checking)",
    "run_program_fixed": "the same with program.tolerance = 0 (fixed program)",
    "measure_curve": "measure_curve(configs/primitive_m1.yaml), what `catomenv measure` runs",
}  # fmt: skip


def _reconcile_once(which: str) -> dict:
    from ..measure import measure_curve
    from ..measure.quasistatic import run_program

    w0, c0 = time.perf_counter(), time.process_time()
    if which == "bench_points":
        from .points import run_ours

        r = run_ours("primitive_m1", 12)
        forces, steps = r["points"], r["steps_per_point"] * r["points"]
    elif which == "measure_curve":
        cols, info = measure_curve(_cfg("primitive_m1"))
        forces = measured_forces(cols["lifting_steps"], cols.get("yield_steps"))
        steps = info["steps"]
    else:
        over = {"program.tolerance": 0.0} if which == "run_program_fixed" else {}
        curve = run_program(_cfg("primitive_m1", **over))
        forces = len(curve.lifting) + sum(1 for p in curve.yielding if p.steps > 0)
        steps = curve.steps
    return per_point_block(forces, time.perf_counter() - w0, time.process_time() - c0,
                           int(round(steps)))  # fmt: skip


def reconcile_m1(rounds: int) -> dict:
    """The M-I per-point figures in one process, alternating, ``rounds`` rounds after one
    warm-up of each; per variant the per-point blocks of every round."""
    for k in RECONCILE:
        _reconcile_once(k)
    out = {k: {"what": v, "rounds": []} for k, v in RECONCILE.items()}
    for _ in range(rounds):
        for k in RECONCILE:
            out[k]["rounds"].append(_reconcile_once(k))
    return out


def _f(x, fmt="{:.3g}") -> str:
    return "-" if x is None or (isinstance(x, float) and not math.isfinite(x)) else fmt.format(x)


LEGEND = """\
what each figure counts (per point = per measured force: lifting points + measured yield points):
  CLI s           `catomenv measure configs/<name>.yaml --out DIR` start to exit, wall (CPU), warm
                  Numba cache; [cold] empty cache (compilation)
  CLI ms/pt       the CLI's own ms_per_point: in-process wall time of that run (cache loading
                  included) / its rows (lifting + yield, the skipped yield point counted)
  in-proc ms/pt   measure_curve after a warm-up, wall (CPU) / forces; the config's program
                  (self-checking: diagnostics and refinements included), settling included
  steps/pt        all DEM steps of that run / forces
  k               forces compared with Yade: the first k of the FIXED program (tolerance 0);
                  ours: the least CPU time of --repeat runs
  ours / Yade     CPU (wall) ms and DEM steps per point over those k, from the start of the
                  program (initial settling included in both); Yade's index rule runs in
                  Python every step, 'no-rec' leaves its CPU time out; x = Yade / ours;
                  max dF = largest |F_Yade / F_ours - 1| over the k forces"""


def format_tables(results: dict) -> str:
    rows = results["configs"]
    lines = [f"{'config':24s} {'bodies':>6s} {'forces':>6s} {'CLI s wall (cpu)':>17s} "
             f"{'[cold]':>7s} {'CLI ms/pt':>9s} {'in-proc ms/pt (cpu)':>20s} {'steps/pt':>8s} "
             f"{'program':>8s} statuses"]  # fmt: skip
    for name, r in rows.items():
        ip, cli = r["in_process"], r.get("cli", {})
        w = cli.get("warm", {})
        c = cli.get("cold", {})
        st = ",".join(f"{k}={v}" for k, v in ip.get("statuses", {}).items())
        lines.append(
            f"{name:24s} {r['n_bodies']:6d} {ip['forces']:6d} "
            f"{_f(w.get('wall_s'), '{:7.2f}'):>8s} ({_f(w.get('cpu_s'), '{:6.2f}')}) "
            f"{_f(c.get('wall_s'), '{:7.1f}'):>7s} {_f(w.get('summary_ms_per_point'), '{:9.2f}')} "
            f"{ip['ms_per_point_wall']:10.2f} ({ip['ms_per_point_cpu']:7.2f}) "
            f"{ip['steps_per_point']:8.0f} "
            f"{'self-chk' if r['program']['self_checking'] else 'fixed':>8s} {st}"
        )  # fmt: skip
    if any(r.get("yade") for r in rows.values()):
        lines.append("")
        lines.append(f"{'config':24s} {'k':>3s} {'ours ms/pt cpu':>14s} {'steps/pt':>9s} "
                     f"{'Yade ms/pt cpu':>14s} {'(wall)':>8s} {'no-rec':>8s} {'steps/pt':>9s} "
                     f"{'x cpu':>7s} {'x no-rec':>8s} {'x steps':>7s} {'max dF':>8s}")  # fmt: skip
    for name, r in rows.items():
        y = r.get("yade", {})
        if not y:
            continue
        if "skipped" in y:
            lines.append(f"{name:24s} Yade skipped: {y['skipped']}")
            continue
        o, ys = r["ours_fixed"]["first_n"], y["with_settle"]
        ra = r["ratios"]
        lines.append(
            f"{name:24s} {y['compared_points']:3d} {o['ms_per_point_cpu']:14.2f} "
            f"{o['steps_per_point']:9.0f} {ys['ms_per_point_cpu']:14.1f} "
            f"{ys['ms_per_point_wall']:8.1f} {ys['ms_per_point_cpu_no_reconnect']:8.1f} "
            f"{ys['steps_per_point']:9.0f} {ra['cpu_per_point']:7.1f} "
            f"{_f(ra.get('cpu_per_point_no_reconnect'), '{:8.1f}')} "
            f"{ra['steps_per_point']:7.3f} {_f(y.get('max_rel_force_diff'), '{:8.2e}')}"
        )  # fmt: skip
    if any(r.get("solvers") for r in rows.values()):
        lines.append("")
        lines.append(solver_table(results))
    rec = results.get("reconcile_m1")
    if rec:
        lines.append("")
        lines.append(f"{'M-I per point':18s} {'forces':>6s} {'steps/pt':>8s} "
                     f"{'ms/pt wall (min-max)':>21s} {'ms/pt cpu (min-max)':>20s}  what")
        for k, v in rec.items():
            rs = v["rounds"]
            w = [x["ms_per_point_wall"] for x in rs]
            c = [x["ms_per_point_cpu"] for x in rs]
            lines.append(f"{k:18s} {rs[0]['forces']:6d} {rs[0]['steps_per_point']:8.0f} "
                         f"{min(w):9.2f}-{max(w):<9.2f}   {min(c):8.2f}-{max(c):<9.2f}  "
                         f"{v['what']}")  # fmt: skip
    lines.append("")
    lines.append(LEGEND)
    return "\n".join(lines)


def _ms(x: float) -> str:
    return f"{x:.0f}" if x >= 100 else f"{x:.3g}"


def _not_converged(statuses: dict) -> str:
    from ..measure.adaptive import CERTIFIED

    bad = {}
    for k, v in statuses.items():
        st = k.split("_", 1)[1]
        if st not in CERTIFIED:
            bad[st] = bad.get(st, 0) + v
    return ", ".join(f"{v} {k}" for k, v in sorted(bad.items())) or "0"


def solver_table(results: dict) -> str:
    """Markdown table of the ``--solvers`` comparison: per config and further solver, CPU ms
    per measured point of the config's program (in-process) for the first solver and this
    one, their ratio, the fixed program's ratio, agreement over the points the first solver
    certifies, and Yade / this solver (fixed program, first k points)."""
    lines = ["| config | bodies | solver | in-process CPU ms per point, first / this | "
             "speed-up | fixed program speed-up | certified points compared | median / max "
             "relative difference | above the tolerance | certified by the first, not by "
             "this | not certified by the first: also flagged by this | Yade / this, CPU |",
             "|" + "---|" * 12]  # fmt: skip
    ratios_all: dict = {}
    for name, r in results["configs"].items():
        for sv, o in (r.get("solvers") or {}).items():
            a, ip = o["agreement"], r["in_process"]
            ratios_all.setdefault(sv, []).append(o["speedup_in_process_cpu"])
            yr = o.get("ratios", {}).get("cpu_per_point")
            # every measured point is compared, flagged by the first, or flagged by this
            lost = (len(a["other_flagged"]) if "other_flagged" in a
                    else ip["forces"] - a["certified"] - len(a["ref_flagged"]))  # fmt: skip
            lines.append(
                f"| {name} | {r['n_bodies']} | {sv} | {_ms(ip['ms_per_point_cpu'])} / "
                f"{_ms(o['in_process']['ms_per_point_cpu'])} | "
                f"{o['speedup_in_process_cpu']:.2f}× | {o['speedup_fixed_cpu']:.2f}× | "
                f"{a['certified']} | {_f(a['median_rel'], '{:.1e}')} / "
                f"{_f(a['max_rel'], '{:.1e}')} | {len(a['above_tolerance'])} | {lost} | "
                f"{a['ref_flagged_also_flagged']} of {len(a['ref_flagged'])} | "
                f"{_f(yr, '{:.0f}×')} |"
            )  # fmt: skip
    import statistics

    for sv, xs in ratios_all.items():
        lines.append(f"\nMedian in-process speed-up of {sv} over the {len(xs)} configs: "
                     f"{statistics.median(xs):.2f}× (min {min(xs):.2f}×, max {max(xs):.2f}×).")
    return "\n".join(lines) + "\n"


def markdown_table(results: dict) -> str:
    """The README's "per point, as a user runs it" table (Markdown) of a bench run, and the
    ``--solvers`` table (:func:`solver_table`) when the run compared solvers."""
    head = ("| config | bodies | forces | `catomenv measure`, s wall (CPU) | in-process ms "
            "per point, wall (CPU) | DEM steps per point | points not converged | first k "
            "forces, fixed program: CPU ms per point, ours / Yade | Yade / ours, CPU (without "
            "Yade's Python index rule) | Yade / ours, DEM steps |")  # fmt: skip
    lines = [head, "|" + "---|" * 10]
    for name, r in results["configs"].items():
        ip, cli = r["in_process"], r.get("cli", {})
        w, c = cli.get("warm", {}), cli.get("cold")
        cl = f"{_f(w.get('wall_s'), '{:.1f}')} ({_f(w.get('cpu_s'), '{:.1f}')})"
        if c:
            cl += f"; cold cache {c['wall_s']:.0f} ({c['cpu_s']:.0f})"
        y = r.get("yade") or {}
        if y and "skipped" not in y:
            o, ys, ra = r["ours_fixed"]["first_n"], y["with_settle"], r["ratios"]
            yk = (f"k = {y['compared_points']}: {_ms(o['ms_per_point_cpu'])} / "
                  f"{_ms(ys['ms_per_point_cpu'])}")  # fmt: skip
            yr = (f"{ra['cpu_per_point']:.0f}× "
                  f"({_f(ra.get('cpu_per_point_no_reconnect'), '{:.0f}')}×)")  # fmt: skip
            ysteps = f"{ra['steps_per_point']:.3f}"
        else:
            yk, yr, ysteps = (y.get("skipped", "not run"), "–", "–")
        lines.append(
            f"| {name} | {r['n_bodies']} | {ip['forces']} | {cl} | "
            f"{_ms(ip['ms_per_point_wall'])} ({_ms(ip['ms_per_point_cpu'])}) | "
            f"{ip['steps_per_point']:.0f} | {_not_converged(ip.get('statuses', {}))} | "
            f"{yk} | {yr} | {ysteps} |"
        )
    out = "\n".join(lines) + "\n"
    if any(r.get("solvers") for r in results["configs"].values()):
        out += "\n" + solver_table(results)
    return out
