"""``catomenv bench sweep``: what each sweep engine costs per run, side by side in one run.

Workload: the M-I primitive (``configs/primitive_m1.yaml``, as shipped) swept over
``module.mu`` with ``--runs`` runs, measured by :func:`catomenv.sweep.worker.run_point`
exactly as ``catomenv sweep`` runs them. Engines, in this order:

* ``serial`` -- in process, after a warm-up run (the reference);
* ``local pool (fork)`` -- the local engine: children forked from a compiled parent;
* ``local pool (spawn)`` -- the same pool with spawned children, each loading Numba's
  cache (what a pool without the compile-before-fork step costs);
* ``ray tasks (new process each)`` -- one Ray task per run on a new worker process
  (``max_calls=1``): what warm actors avoid;
* ``ray actors (local)`` -- the Ray engine on a local ``ray.init``;
* ``ray actors (ADDRESS)`` -- the Ray engine on an existing cluster (``--address``).

Per engine: ``startup_s`` (engine creation, ``ray.init``, actor start and compile) once,
then the best of ``--repeat`` timings of the whole sweep (``sweep_s``), ``per_run_ms``
and the overhead per run against serial (``overhead_ms``; negative = parallel gain). The
numbers of every engine are checked bit-identical to serial. Writes
``<out>/bench_sweep.json``.
"""

from __future__ import annotations

import json
import os
import time

from ..errors import ConfigError
from ..sweep.worker import same_columns

TITLE = "sweep engines: startup and overhead per run (serial, local pool, Ray tasks/actors)"


def add_arguments(p):
    p.add_argument("--runs", type=int, default=3, help="runs in the sweep (module.mu values)")
    p.add_argument("--repeat", type=int, default=3, help="timings per engine (best is kept)")
    p.add_argument("--workers", type=int, default=2, help="workers of the parallel engines")
    p.add_argument("--address", default=None, help="also time the Ray engine on this cluster")
    p.add_argument("--no-ray", action="store_true", help="skip the Ray rows")
    p.add_argument("--out", default="out/bench", help="output directory")


def _cfgs(n: int):
    from ..config import configs_dir, load_config

    base = load_config(configs_dir() / "primitive_m1.yaml")
    return [base.with_overrides({"module.mu": round(0.05 + 0.4 * i / max(n - 1, 1), 6)})
            for i in range(n)]  # fmt: skip


def _same(a: list, b: list) -> bool:
    return all(
        x["status"] == y["status"] == "ok"
        and same_columns(x["columns"], y["columns"])
        for x, y in zip(a, b)
    )


def _time_engine(make, cfgs, repeat: int):
    t0 = time.perf_counter()
    eng = make()
    eng.prepare(cfgs)
    startup = time.perf_counter() - t0
    best, res = float("inf"), None
    try:
        for _ in range(repeat):
            t0 = time.perf_counter()
            res = eng.map(cfgs)
            best = min(best, time.perf_counter() - t0)
    finally:
        eng.close()
    return startup, best, res


def _ray_tasks(cfgs, repeat: int, workers: int):
    import ray

    from ..sweep.worker import run_point

    t0 = time.perf_counter()
    ray.init(address="local", num_cpus=workers, include_dashboard=False, logging_level="warning")
    task = ray.remote(num_cpus=1, max_calls=1)(run_point)
    startup = time.perf_counter() - t0
    best, res = float("inf"), None
    try:
        for _ in range(repeat):
            t0 = time.perf_counter()
            res = ray.get([task.remote(c) for c in cfgs])
            best = min(best, time.perf_counter() - t0)
    finally:
        ray.shutdown()
    return startup, best, res


def run(args) -> dict:
    from ..sweep import LocalEngine
    from ..sweep.worker import run_point, warm_up

    if args.runs < 1 or args.repeat < 1 or args.workers < 1:
        raise ConfigError("--runs, --repeat and --workers must be >= 1")
    cfgs = _cfgs(args.runs)
    warm_up(cfgs)
    run_point(cfgs[0])
    rows = []

    def row(name, startup, sweep, res):
        rows.append({"engine": name, "startup_s": startup, "sweep_s": sweep,
                     "per_run_ms": 1e3 * sweep / len(cfgs), "same_numbers": None,
                     "_res": res})  # fmt: skip

    row("serial", *_time_engine(lambda: LocalEngine(1), cfgs, args.repeat))
    row("local pool (fork)",
        *_time_engine(lambda: LocalEngine(args.workers), cfgs, args.repeat))  # fmt: skip
    row("local pool (spawn)",
        *_time_engine(lambda: LocalEngine(args.workers, start_method="spawn"), cfgs,
                      args.repeat))  # fmt: skip
    try:
        import ray  # noqa: F401
    except ImportError:
        print("Ray is not installed (pip install 'catomenv[ray]'): no Ray rows")
        args.no_ray = True
    if not args.no_ray:
        from ..sweep.ray_engine import RayEngine

        row("ray tasks (new process each)", *_ray_tasks(cfgs, args.repeat, args.workers))
        row("ray actors (local)",
            *_time_engine(lambda: RayEngine(args.workers, init_kwargs={"num_cpus": args.workers}),
                          cfgs, args.repeat))  # fmt: skip
        if args.address:
            row(f"ray actors ({args.address})",
                *_time_engine(lambda: RayEngine(args.workers, address=args.address), cfgs,
                              args.repeat))  # fmt: skip
    ref, ref_res = rows[0], rows[0]["_res"]
    for r in rows:
        r["same_numbers"] = _same(r.pop("_res"), ref_res)
        r["overhead_ms"] = r["per_run_ms"] - ref["per_run_ms"]
    print(f"{len(cfgs)}-run M-I sweep, {args.workers} workers, best of {args.repeat}, "
          f"{os.cpu_count()} cores")  # fmt: skip
    print(f"| {'engine':32s} | startup s | sweep s | per run ms | overhead ms | same |")
    print(f"|{'-' * 34}|-----------|---------|------------|-------------|------|")
    for r in rows:
        print(f"| {r['engine']:32s} | {r['startup_s']:9.2f} | {r['sweep_s']:7.3f} | "
              f"{r['per_run_ms']:10.1f} | {r['overhead_ms']:11.1f} | "
              f"{str(r['same_numbers']):4s} |")  # fmt: skip
    os.makedirs(args.out, exist_ok=True)
    path = os.path.join(args.out, "bench_sweep.json")
    meta = {"runs": len(cfgs), "workers": args.workers, "repeat": args.repeat,
            "cores": os.cpu_count(), "config": "primitive_m1"}  # fmt: skip
    with open(path, "w") as fh:
        json.dump({"meta": meta, "rows": rows}, fh, indent=2)
    print(f"wrote {path}")
    return {"meta": meta, "rows": rows}
