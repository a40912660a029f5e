"""``catomenv bench NAME``: one benchmark per module in :mod:`catomenv.bench`.

A benchmark module ``catomenv/bench/<name>.py`` defines ``TITLE``,
``add_arguments(parser)`` and ``run(args) -> dict``; it prints a table and writes
``<out>/bench.json`` (or the file its issue names). Benchmarks read clocks; tests never do.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil

from ..errors import ConfigError


def available() -> dict[str, str]:
    from .. import bench

    return {
        i.name: f"catomenv.bench.{i.name}"
        for i in pkgutil.iter_modules(bench.__path__)
        if not i.name.startswith("_")
    }


def add_arguments(p):
    p.add_argument("name", nargs="?", help="benchmark name (see --list)")
    p.add_argument("rest", nargs=argparse.REMAINDER, help="options of that benchmark")
    p.add_argument("--list", action="store_true", help="list the benchmarks")


def run(args) -> int:
    benches = available()
    if args.list or not args.name:
        for name, mod in sorted(benches.items()):
            print(f"{name:10s} {importlib.import_module(mod).TITLE}")
        return 0
    if args.name not in benches:
        raise ConfigError(f"benchmark {args.name!r} unknown; choose one of {sorted(benches)}")
    module = importlib.import_module(benches[args.name])
    p = argparse.ArgumentParser(prog=f"catomenv bench {args.name}", description=module.TITLE)
    module.add_arguments(p)
    module.run(p.parse_args(args.rest))
    return 0
