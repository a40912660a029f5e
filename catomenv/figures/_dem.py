"""Shared machinery of the DEM figure reproductions: sweeps, tables, plots.

The DEM runs of a figure go through :func:`run_many` and so through a sweep engine
(:mod:`catomenv.sweep`): the one ``catomenv reproduce --engine local|ray`` made current,
else a local engine (``CATOMENV_WORKERS`` workers, default the usable cores). Each job is
one config measured by :func:`catomenv.measure.measure_curve`; the numbers do not depend on
the engine.
"""

from __future__ import annotations

import numpy as np

from ..config import Config, configs_dir, load_config
from ..errors import CatomenvError


def base_config(name: str) -> Config:
    """Load the shipped ``configs/<name>.yaml``."""
    return load_config(configs_dir() / f"{name}.yaml")


def run_many(cfgs: list[Config], workers: int | None = None) -> list[tuple[dict, dict]]:
    """Measure every config on the current sweep engine; (columns, info) in input order.

    A failed run stops the figure with its error (a figure needs every run).
    """
    from ..sweep import LocalEngine, current_engine

    engine = current_engine() if workers is None else None
    own = engine is None
    engine = engine or LocalEngine(workers)
    from tqdm import tqdm

    results: list = [None] * len(cfgs)
    try:
        engine.prepare(cfgs)
        bar = tqdm(total=len(cfgs), desc="DEM runs", unit="run", leave=False,
                   disable=len(cfgs) < 2)  # fmt: skip
        with bar:
            for i, res in engine.imap(cfgs):
                results[i] = res
                bar.update(1)
    finally:
        if own:
            engine.close()
    for cfg, res in zip(cfgs, results):
        if res["status"] != "ok":
            raise CatomenvError(f"DEM run {cfg.name} failed on the {engine.name} engine: "
                                f"{res['error']}")  # fmt: skip
    return [(res["columns"], res["info"]) for res in results]


def long_table(runs: list[tuple[str, Config, dict]]) -> dict[str, np.ndarray]:
    """Concatenate measured curves into one long CSV table with run labels."""
    cols: dict[str, list] = {}
    for label, cfg, c in runs:
        n = len(c["dH_m"])
        extra = {"run": [label] * n, "E_Pa": [cfg.module.E] * n, "mu": [cfg.module.mu] * n}
        for k, v in {**extra, **{k: list(v) for k, v in c.items()}}.items():
            cols.setdefault(k, []).extend(v)
    keys = set(cols)
    total = max(len(v) for v in cols.values())
    text = {k for k, v in cols.items() if any(isinstance(x, str) for x in v)}
    for k in keys:
        if len(cols[k]) != total:
            cols[k] += ([""] if k in text else [np.nan]) * (total - len(cols[k]))
    return {k: np.array(v, dtype=object if k in text else float) for k, v in cols.items()}


def add_status_column(rows: list[dict], runs: list[tuple[str, object, dict]]) -> None:
    """Give every row of a per-run table a ``status`` cell: the points per status of the
    run whose label is the row's ``run`` (:func:`status_summary` of that run)."""
    by_label = {label: status_summary([(label, cfg, c)]).split(": ", 1)[-1]
                for label, cfg, c in runs}  # fmt: skip
    for row in rows:
        row["status"] = by_label.get(row.get("run"), "")


def status_summary(runs: list[tuple[str, object, dict]]) -> str:
    """Points per status of every run (catomenv.measure.adaptive), e.g.
    ``E200: lifting 38 converged, 3 refined; yield ...`` for a figure table."""
    from ..measure import status_counts

    parts = []
    for label, _, c in runs:
        counts = status_counts(c)
        if counts:
            txt = ", ".join(f"{v} {k.split('_', 1)[1]}" for k, v in counts.items()
                            if k.startswith("lifting_"))  # fmt: skip
            ytxt = ", ".join(f"{v} {k.split('_', 1)[1]}" for k, v in counts.items()
                             if k.startswith("yield_"))  # fmt: skip
            parts.append(f"{label}: lifting {txt}" + (f"; yield {ytxt}" if ytxt else ""))
    return " // ".join(parts)


def rel_dev(a, b) -> np.ndarray:
    """a/b - 1 where both are finite and b != 0, NaN elsewhere."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    ok = np.isfinite(a) & np.isfinite(b) & (b != 0)
    out = np.full(a.shape, np.nan)
    out[ok] = a[ok] / b[ok] - 1.0
    return out


def near_multiples(dH, r, half_width_r=0.3) -> np.ndarray:
    """Mask of elongations within +-half_width_r * r of a positive multiple of 2r."""
    u = np.asarray(dH) / (2 * r)
    d = np.abs(u - np.round(u)) * 2.0  # distance in units of r
    return (d <= half_width_r) & (np.round(u) >= 1)


def plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as p

    return p
