"""Shared machinery of the DEM figure reproductions: parallel runs, tables, plots.

Sweeps run on a local process pool (``CATOMENV_WORKERS`` workers, default all cores);
each job is one config measured by :func:`catomenv.measure.measure_curve`.
"""

from __future__ import annotations

import os
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from ..config import Config, configs_dir, load_config


def base_config(name: str) -> Config:
    """Load ``configs/<name>.yaml``."""
    return load_config(configs_dir() / f"{name}.yaml")


def _job(cfg: Config):
    from ..measure import measure_curve

    return measure_curve(cfg, progress=False)


def run_many(cfgs: list[Config], workers: int | None = None) -> list[tuple[dict, dict]]:
    """Measure every config (in parallel on a process pool); results in input order."""
    n = workers or int(os.environ.get("CATOMENV_WORKERS", os.cpu_count() or 1))
    n = max(1, min(n, len(cfgs)))
    if n == 1:
        return [_job(c) for c in cfgs]
    from tqdm import tqdm

    with ProcessPoolExecutor(max_workers=n) as ex:
        futs = [ex.submit(_job, c) for c in cfgs]
        out = []
        for f in tqdm(futs, desc="DEM runs", unit="run", leave=False):
            out.append(f.result())
    return out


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
    for k in keys:
        if len(cols[k]) != total:
            cols[k] += [np.nan] * (total - len(cols[k]))
    return {k: np.array(v, dtype=object if k == "run" else float) for k, v in cols.items()}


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
