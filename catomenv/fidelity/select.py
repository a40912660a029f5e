"""Pick the cheapest fidelity level and setting that meets a requested force tolerance.

The table is the one ``catomenv bench accuracy`` writes (``docs/speed-vs-error.json``):
rows of ``scene``, ``level`` (elastic / rigid-frames / analytic), ``setting``, ``overrides``
(dotted config keys), ``time_s`` (s, CPU time of the bench curve; ``wall_s`` if absent) and
``error`` (relative L2 norm of the force curve against the converged elastic reference, -).
The selector returns the cheapest row among those with ``error <= tolerance``; the reference
row itself (``elastic/ref``) qualifies for any tolerance >= 0, with its own cost. ``yade``
rows are never chosen (not a catomenv fidelity).

``catomenv measure CONFIG --tolerance TOL`` uses :func:`config_for_tolerance` to run the
config at the chosen level and setting. The errors are those of the bench curve of the
scene kind (M-I at E = 100 MPa, the Fig. 8 square at 200 MPa, the Fig. 17 pump at
100 MPa); a config far from it (other E, mu or size) may see other errors.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from ..config import LINKAGE_KINDS
from ..errors import ConfigError
from ..validation import check_real

#: fidelity levels the selector may choose
LEVELS = ("elastic", "rigid-frames", "analytic")

#: config scene.kind -> scene name of the accuracy bench
BENCH_SCENE = {"primitive_m1": "mi", "square": "square", "pump": "pump"}


def default_table_path() -> Path:
    """The shipped ``docs/speed-vs-error.json`` (checkout or installed wheel,
    :func:`catomenv.resources.fidelity_table_path`)."""
    from ..resources import fidelity_table_path

    return fidelity_table_path()


def load_table(path: str | Path | None = None) -> list[dict]:
    """Rows of a speed-vs-error JSON file (default :func:`default_table_path`)."""
    p = Path(path) if path is not None else default_table_path()
    if not p.is_file():
        raise ConfigError(
            f"speed-vs-error table {str(p)!r} does not exist; run `catomenv bench accuracy`"
        )
    try:
        data = json.loads(p.read_text())
    except json.JSONDecodeError as exc:
        raise ConfigError(f"speed-vs-error table {str(p)!r} is not valid JSON: {exc}") from None
    rows = data.get("rows") if isinstance(data, dict) else data
    if not isinstance(rows, list):
        raise ConfigError(f"speed-vs-error table {str(p)!r} has no list of rows")
    return rows


def select_setting(rows: list[dict], tolerance: float, scene: str | None = None) -> dict:
    """The cheapest row (least ``time_s``, else ``wall_s``) with ``error <= tolerance`` (-).

    Parameters
    ----------
    rows : list of dict
        Rows with at least ``level``, ``setting``, ``wall_s`` (s) and ``error`` (-); rows of
        other scenes than ``scene`` (if given) and rows of unknown levels are ignored.
    tolerance : float in [0, 10]
        Largest acceptable relative L2 force error.
    scene : str or None
        Bench scene name (``mi``, ``square``, ``pump``).

    Raises
    ------
    ConfigError
        If no row meets the tolerance; the message names the tolerance and the best
        (smallest) error available with its level and setting.
    """
    tolerance = check_real("tolerance", tolerance, 0.0, 10.0)
    cand = []
    for r in rows:
        if scene is not None and r.get("scene") != scene:
            continue
        if r.get("level") not in LEVELS:
            continue
        for key in ("setting", "wall_s", "error"):
            if key not in r:
                raise ConfigError(f"speed-vs-error row {r!r} has no {key!r}")
        err = float(r["error"])
        cost = float(r.get("time_s", r["wall_s"]))
        cand.append((cost, err if math.isfinite(err) else math.inf, r))
    where = f" for scene {scene!r}" if scene is not None else ""
    if not cand:
        raise ConfigError(f"no speed-vs-error rows{where}; run `catomenv bench accuracy`")
    ok = [c for c in cand if c[1] <= tolerance]
    if not ok:
        best = min(cand, key=lambda c: (c[1], c[0]))
        raise ConfigError(
            f"tolerance = {tolerance:g} cannot be met{where}: the best available error is "
            f"{best[1]:.3g} ({best[2]['level']}/{best[2]['setting']}); allowed tolerance "
            f">= {best[1]:.3g}"
        )
    return min(ok, key=lambda c: (c[0], c[1]))[2]


def config_for_tolerance(cfg, tolerance: float, table: str | Path | list | None = None):
    """(config, fidelity, row): ``cfg`` with the chosen setting's overrides applied.

    ``table`` is a path to the JSON, a list of rows, or None for the repository's table.
    The scene is matched by ``cfg.scene.kind`` (M-I -> ``mi``, square, pump).
    """
    rows = table if isinstance(table, list) else load_table(table)
    kind = cfg.scene.kind
    if kind not in BENCH_SCENE:
        raise ConfigError(f"no accuracy table for scene.kind = {kind!r}")
    row = select_setting(rows, tolerance, BENCH_SCENE[kind])
    ov = dict(row.get("overrides") or {})
    return (cfg.with_overrides(ov) if ov else cfg), row["level"], row


#: scene kinds whose rigid reference is frictionless only (:data:`catomenv.config.LINKAGE_KINDS`)
FRICTIONLESS_ONLY = LINKAGE_KINDS


def run_at_fidelity(cfg, fidelity: str = "elastic", progress: bool = False, scene=None,
                    on_point=None):  # fmt: skip
    """The config's loading program (Sec. 4.1, Fig. 7) at ``fidelity``; a ForceCurve (SI).

    ``elastic``: :func:`catomenv.measure.quasistatic.run_program`; ``rigid-frames``:
    :func:`catomenv.fidelity.rigid_frames.run_program` (``scene``, if given, must be a
    rigid-frames scene); ``analytic``: the rigid formulas (Eqs. (1)-(7), (16)) at the
    program's points, 0 DEM steps. ``on_point(drv, point, kind, k)`` is called after each
    DEM point (refused at ``analytic``, which has no state).
    """
    from ..validation import check_choice

    check_choice("fidelity", fidelity, LEVELS)
    if fidelity == "elastic":
        from ..measure.quasistatic import run_program

        return run_program(cfg, progress=progress, scene=scene, on_point=on_point)
    if fidelity == "rigid-frames":
        from .rigid_frames import run_program

        return run_program(cfg, progress=progress, scene=scene, on_point=on_point)
    if on_point is not None:
        from ..measure.snapshot import require_dem

        require_dem(fidelity)
    import numpy as np

    from ..measure.quasistatic import ForceCurve, Point, analytic_columns

    p, r = cfg.program, cfg.scene.r
    if cfg.module.mu > 0 and cfg.scene.kind in FRICTIONLESS_ONLY:
        from ..errors import ConfigError

        raise ConfigError(
            f"fidelity = analytic: scene.kind = {cfg.scene.kind!r} has only a frictionless "
            f"rigid reference (catomenv.linkage), so module.mu must be 0, got {cfg.module.mu:g}; "
            "use fidelity elastic or rigid-frames for friction"
        )
    dH = np.linspace(p.dH_start_r * r, p.dH_end_r * r, p.n_points)
    dHy = dH - p.back_r * r if p.kind == "lifting_yield" else None
    an = analytic_columns(cfg, dH, dHy)
    curve = ForceCurve(dt=0.0)
    curve.lifting = [Point(float(d), float(f), 0, True, 0.0)
                     for d, f in zip(dH, an["analytic_lifting_N"])]  # fmt: skip
    if dHy is not None:
        curve.yielding = [Point(float(d), float(f), 0, True, 0.0)
                          for d, f in zip(dHy, an["analytic_yield_N"])]  # fmt: skip
    return curve


__all__ = [
    "run_at_fidelity",
    "LEVELS",
    "BENCH_SCENE",
    "default_table_path",
    "load_table",
    "select_setting",
    "config_for_tolerance",
]
