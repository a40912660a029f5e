"""``catomenv`` command line: a thin dispatcher.

Each sub-command lives in ``catomenv/commands/<name>.py`` and defines
``add_arguments(parser)`` and ``run(args) -> int``. Only the chosen sub-command's module
is imported, so ``catomenv analytic`` never compiles a Numba kernel.

User errors (:class:`catomenv.errors.CatomenvError`, and ``OSError`` from the file system,
e.g. an unwritable ``--out``) are printed as one line on stderr with exit status 2, never
as a Python traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys

COMMANDS = {
    "analytic": "rigid quasi-static force curves of the Appendix (CSV + PNG)",
    "reproduce": "reproduce one of the paper's figures (CSV + PNG + table)",
    "measure": "run a quasi-static DEM measurement program on a scene config",
    "sweep": "measure a parameter grid over a scene config (local pool or Ray)",
    "bench": "benchmarks (dem, env, accuracy): print a table and write JSON",
}


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="catomenv",
        description="Simulator and environments for catom actuators (Lengiewicz, Kursa, Holobut).",
    )
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    for name, help_ in COMMANDS.items():
        sub.add_parser(name, help=help_, add_help=False)
    return p


def main(argv: list[str] | None = None) -> int:
    from .errors import CatomenvError

    argv = list(sys.argv[1:] if argv is None else argv)
    top = _parser()
    if not argv or argv[0] in ("-h", "--help"):
        top.print_help()
        return 0
    name = argv[0]
    if name not in COMMANDS:
        top.error(f"unknown command {name!r}; choose one of {list(COMMANDS)}")
    module = importlib.import_module(f"catomenv.commands.{name}")
    parser = argparse.ArgumentParser(prog=f"catomenv {name}", description=COMMANDS[name])
    module.add_arguments(parser)
    args = parser.parse_args(argv[1:])
    try:
        return int(module.run(args) or 0)
    except CatomenvError as exc:
        print(f"catomenv {name}: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # unwritable --out, missing directory, full disk: user errors
        where = f" {exc.filename!r}" if exc.filename else ""
        print(f"catomenv {name}: error: cannot use{where}: {exc.strerror or exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
