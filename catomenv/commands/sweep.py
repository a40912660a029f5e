"""``catomenv sweep CONFIG --grid KEY=V1,V2,... [--grid ...] [--set k=v] --out DIR
[--engine local|ray] [--workers N] [--address ADDR] [--resume]``: measure every point of a
parameter grid over a scene config (:mod:`catomenv.sweep`).

Writes ``DIR/manifest.json`` (versions, grid, config hashes), ``DIR/runs/<hash>/force.csv``
and ``result.json`` per run, and ``DIR/sweep.csv`` (one row per run and measured point,
with ``run_status``). Exit status 0 if every run succeeded, 1 if any failed (recorded with
its error in ``sweep.csv``), 2 for a usage error.
"""

from __future__ import annotations

from pathlib import Path


def add_arguments(p):
    p.add_argument("config", help="scene config (YAML), e.g. configs/primitive_m1.yaml")
    p.add_argument(
        "--grid",
        action="append",
        default=[],
        metavar="SECTION.KEY=V1,V2,...",
        help="a swept key and its values, e.g. --grid module.mu=0.1,0.2,0.3 (repeatable; "
        "the runs are the Cartesian product, the last key varying fastest)",
    )
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="SECTION.KEY=VALUE",
        help="override a config value for every run, e.g. --set program.n_points=21",
    )
    p.add_argument("--out", default=None, help="output directory (default: out/sweep_<name>)")
    add_engine_arguments(p)
    p.add_argument(
        "--resume",
        action="store_true",
        help="finish a sweep in --out: skip runs already done (by config hash), redo failed",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def add_engine_arguments(p) -> None:
    """``--engine``, ``--workers``, ``--address`` (shared with ``catomenv reproduce``)."""
    p.add_argument(
        "--engine",
        default="local",
        choices=("local", "ray"),
        help="local: this machine (a process pool); ray: warm Ray actors (extra 'ray')",
    )
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="N",
        help="parallel workers (default: CATOMENV_WORKERS or the usable cores; "
        "ray: the cluster's CPUs)",
    )
    p.add_argument(
        "--address",
        default=None,
        metavar="ADDR",
        help="Ray cluster to connect to, e.g. 10.0.0.5:6379 (default: RAY_ADDRESS, "
        "else a local Ray)",
    )


def engine_from_args(args):
    from ..sweep import make_engine

    return make_engine(args.engine, workers=args.workers, address=args.address)


def run(args) -> int:
    from ..config import load_config
    from ..sweep import expand, parse_grid, run_sweep
    from .measure import parse_overrides

    base = load_config(args.config)
    sets = parse_overrides(args.set)
    if sets:
        base = base.with_overrides(sets)
    grid = parse_grid(args.grid)
    expand(base, grid)  # every grid point validated before any engine starts
    out = Path(args.out or Path("out") / f"sweep_{base.name}")
    with engine_from_args(args) as engine:
        s = run_sweep(base, grid, out, engine=engine, resume=args.resume,
                      progress=not args.no_progress, overrides=sets)  # fmt: skip
    print(
        f"{s['runs']} runs: {s['ok']} ok, {s['failed']} failed, {s['skipped']} already done; "
        f"{s['wall_s']:.3g} s on {args.engine}"
    )
    print(f"wrote {s['sweep_csv']} and {s['manifest']}")
    return 1 if s["failed"] else 0
