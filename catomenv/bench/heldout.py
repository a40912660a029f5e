"""The held-out cross-checks of issue 15: catomenv against Yade 2023.02a on two scenes
outside the tuned ones (docs/reproduction.md, "Held-out cross-checks against Yade").

``catomenv bench heldout yade 4|10|square [--out DIR]`` runs Yade on the scene
(``yade_scripts/scene_points.py``: the same bodies, bonds, indexes and torques as ours;
40 000- and 160 000-step moves; writes ``DIR/yade_<scene>.json``; minutes to an hour);
``catomenv bench heldout compare 4|10|square [--out DIR]`` measures ours (the fixed
program, a slow one for the square, and the self-checking program) on the same points and
prints the Markdown table of the docs. Scenes: the pump column Nz = 4 or 10 at mu = 0.1,
E = 50 MPa (11 points, dH = 0..2r); the 4x2 single-window square at mu = 0.3, E = 100 MPa
(dH = 0.3..3.6 r). SI units; forces printed in nN.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

TITLE = "Held-out cross-checks of issue 15: pump mu = 0.1 / 50 MPa, 4x2 square mu = 0.3 vs Yade"

R = 65e-6
TAU = 16e-12


def _cfg(which: str):
    from ..config import configs_dir, load_config

    if which == "square":
        return load_config(configs_dir() / "square_4x1_single.yaml").with_overrides(
            {"scene.Nx": 2, "module.mu": 0.3, "module.E": 100e6, "program.kind": "lifting",
             "program.dH_end_r": 3.6, "program.n_points": 13})  # fmt: skip
    return load_config(configs_dir() / f"pump_nz{int(which)}.yaml").with_overrides(
        {"module.mu": 0.1, "module.E": 50e6, "program.n_points": 11})


def _points(which: str) -> list[float]:
    if which == "square":
        return [x * R for x in np.round(np.arange(0.3, 3.61, 0.3), 6)]
    return [x * R for x in np.round(np.linspace(0.0, 2.0, 11), 6)]


def run_yade(which: str, out: Path) -> dict:
    """Yade on the held-out scene at 40 000- and 160 000-step moves (JSON in ``out``)."""
    from ..scenes import build_scene
    from . import _yade

    res = {}
    for lab, steps in (("default", 40000), ("slow", 160000)):
        res[lab] = _yade.scene_points(build_scene(_cfg(which)), _points(which), move_steps=steps,
                                      dump_contacts=which != "square", timeout=20000)  # fmt: skip
        (out / f"yade_{which}.json").write_text(json.dumps(res))
    return res


def _analytic(which: str, dH: float) -> float:
    from .. import analytic as an

    if which == "square":
        return float(an.square_force(dH, R, TAU, 4, 2, 0.3, 1, 1))
    return float(an.pump_force(dH, R, TAU, int(which), 0.1, 1))


def compare(which: str, out: Path) -> str:
    """Markdown table: Eq. (1)/(6), Yade 40k / 160k, ours fixed (/ slow) / self-checking."""
    from ..measure.quasistatic import run_program

    d = json.loads((out / f"yade_{which}.json").read_text())
    cfg = _cfg(which)
    skip = 1 if which == "square" else 0  # the square's program starts at dH = 0
    runs = {"fixed": run_program(cfg.with_overrides({"program.tolerance": 0.0})).lifting[skip:]}
    if which == "square":
        runs["slow"] = run_program(cfg.with_overrides(
            {"program.tolerance": 0.0, "program.speed": 0.0016, "program.creep_s0": 50}
        )).lifting[skip:]  # fmt: skip
    runs["checked"] = run_program(cfg).lifting[skip:]
    head = ["dH/r", "analytic nN", "Yade 40k", "Yade 160k", *[f"ours {k}" for k in runs]]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for k, (yd, ys) in enumerate(zip(d["default"]["points"], d["slow"]["points"])):
        a = _analytic(which, yd["dH_m"])

        def cell(x, a=a):
            return f"{x * 1e9:.1f} ({x / a - 1:+.2%})"

        ours = []
        for key, pts in runs.items():
            p = pts[k]
            ours.append(cell(p.measured) + (f" {p.status}, {p.steps} steps" if key == "checked"
                                            else ""))  # fmt: skip
        lines.append(f"| {yd['dH_m'] / R:.1f} | {a * 1e9:.1f} | {cell(yd['lifting_N'])} | "
                     f"{cell(ys['lifting_N'])} | " + " | ".join(ours) + " |")  # fmt: skip
    lines.append("")
    lines.append(f"Yade s per point: {d['default']['wall_s_per_point']:.1f} (40k), "
                 f"{d['slow']['wall_s_per_point']:.1f} (160k)")  # fmt: skip
    return "\n".join(lines)


def add_arguments(p):
    p.add_argument("action", choices=("yade", "compare"), help="run Yade, or compare with ours")
    p.add_argument("scene", choices=("4", "10", "square"), help="pump Nz = 4 / 10, or the square")
    p.add_argument("--out", default="out/heldout", help="directory of the Yade JSON")


def run(args) -> dict:
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if args.action == "yade":
        res = run_yade(args.scene, out)
        print(f"wrote {out / f'yade_{args.scene}.json'}")
        return res
    table = compare(args.scene, out)
    print(table)
    return {"table": table}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="catomenv bench heldout", description=TITLE)
    add_arguments(p)
    run(p.parse_args(argv))
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
