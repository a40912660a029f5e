"""``catomenv reproduce FIG``: one paper figure per module in :mod:`catomenv.figures`.

A figure module ``catomenv/figures/figNN.py`` defines ``TITLE`` (one line) and
``run(out_dir: pathlib.Path, quick: bool = False) -> list[dict]``, which writes
``figNN.csv`` and ``figNN.png`` into ``out_dir`` and returns the rows of the summary table
that is printed here (and written as ``figNN_table.md``). The DEM runs of a figure go
through :func:`catomenv.figures._dem.run_many`, which uses the engine chosen here
(``--engine local|ray``, ``--workers``, ``--address``; :mod:`catomenv.sweep`).
"""

from __future__ import annotations

import importlib
import pkgutil
from pathlib import Path

from ..errors import ConfigError


def available() -> dict[str, str]:
    """Map figure name (``fig8``, ``fig18``, ...) to its module path."""
    from .. import figures

    out = {}
    for info in pkgutil.iter_modules(figures.__path__):
        if info.name.startswith("fig"):
            out[info.name] = f"catomenv.figures.{info.name}"
    return dict(sorted(out.items(), key=lambda kv: _fig_key(kv[0])))


def _fig_key(name: str):
    digits = "".join(ch for ch in name[3:] if ch.isdigit())
    return (int(digits) if digits else 0, name)


def add_arguments(p):
    p.add_argument("figure", help="figure name, e.g. fig18 (see --list)", nargs="?")
    p.add_argument("--out", default="out", help="output directory (default: out/)")
    p.add_argument("--quick", action="store_true", help="coarser sampling, for smoke runs")
    p.add_argument("--list", action="store_true", help="list the reproducible figures")
    from .sweep import add_engine_arguments

    add_engine_arguments(p)  # the figure sweeps run on this engine (catomenv.sweep)


def format_table(rows: list[dict]) -> str:
    """Render rows (dicts with the same keys) as a Markdown table."""
    if not rows:
        return ""
    keys = list(rows[0])
    lines = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    for r in rows:
        cells = []
        for k in keys:
            v = r.get(k, "")
            cells.append(f"{v:.4g}" if isinstance(v, float) else str(v))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def run(args) -> int:
    figs = available()
    if args.list or not args.figure:
        for name, mod in figs.items():
            print(f"{name:8s} {importlib.import_module(mod).TITLE}")
        return 0
    if args.figure not in figs:
        raise ConfigError(f"figure {args.figure!r} is not reproducible; choose one of {list(figs)}")
    module = importlib.import_module(figs[args.figure])
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    from ..sweep.engines import LazyEngine, use_engine
    from .sweep import engine_from_args

    if args.address and args.engine != "ray":
        engine_from_args(args)  # the usage error, before any figure runs
    with LazyEngine(lambda: engine_from_args(args), args.engine) as engine, use_engine(engine):
        rows = module.run(out, quick=args.quick)
    table = format_table(rows)
    (out / f"{args.figure}_table.md").write_text(f"# {module.TITLE}\n\n{table}\n")
    print(f"# {module.TITLE}")
    print(table)
    print(f"wrote {out / (args.figure + '.csv')} and {out / (args.figure + '.png')}")
    return 0
