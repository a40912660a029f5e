"""The sweep driver: expand a grid, run it on an engine, write one directory of results.

Output directory (no shared filesystem needed: workers return columns, the driver writes):

* ``manifest.json`` -- versions (catomenv and its source hash, Python, NumPy, Numba, Ray),
  the engine, the base config and its hash, the ``--set`` overrides, the grid and every
  run (index, grid values, config hash, status);
* ``runs/<config hash>/force.csv`` -- the run's measured columns, as ``catomenv measure``
  writes them, and ``runs/<config hash>/result.json`` -- its status (``ok`` | ``failed``),
  error and traceback, the measurement's info, wall time, the worker that ran it and the
  full config. Each run directory appears atomically (written aside, then renamed), so a
  killed sweep leaves finished runs and nothing half-written;
* ``sweep.csv`` -- one tidy table, one row per run and measured point: ``run`` (grid
  index), ``config_hash``, one column per grid key, ``run_status``, ``error``, ``point``
  (index of the point in its run), then every column the measurement returned (the union
  over runs, in first-seen order; empty where a run has no such column; a measurement
  column named like one of these gets the prefix ``measure.``). A failed run has
  one row with its error and empty measurement columns. It is assembled from the run
  files, so a resumed sweep gives the same file as an uninterrupted one.

``run_status`` is the status of the run; a measurement's own per-point columns (a
per-point ``status``, for instance) keep their names.
"""

from __future__ import annotations

import csv
import json
import os
import platform
import shutil
import sys
import time
from pathlib import Path

import numpy as np

from ..errors import ConfigError
from .grid import Run, config_hash, expand
from .worker import FAILED, OK, identity, run_point

MANIFEST = "manifest.json"
SWEEP_CSV = "sweep.csv"
RUNS = "runs"
#: columns of sweep.csv before the grid keys and before the measurement's columns
LEAD = ("run", "config_hash")
STATUS = ("run_status", "error", "point")


def _jsonable(v):
    if isinstance(v, dict):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    if isinstance(v, np.ndarray):
        return _jsonable(v.tolist())
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, float) and not np.isfinite(v):
        return str(v)
    if v is None or isinstance(v, (bool, int, float, str)):
        return v
    return str(v)


def _write_json(path: Path, data) -> None:
    tmp = path.with_name(path.name + f".tmp-{os.getpid()}")
    tmp.write_text(json.dumps(_jsonable(data), indent=2) + "\n")
    os.replace(tmp, path)


def _cell(v) -> str:
    return f"{v:.10g}" if isinstance(v, (float, np.floating)) else str(v)


def versions() -> dict:
    """Versions of everything that decides the numbers (for the manifest)."""
    from importlib.metadata import PackageNotFoundError, version

    out = dict(identity())
    out.pop("pid", None)
    out["platform"] = platform.platform()
    try:
        out["ray"] = version("ray")
    except PackageNotFoundError:
        out["ray"] = None
    return out


def write_run(out: Path, run: Run, result: dict) -> None:
    """Write one run's ``force.csv`` and ``result.json`` atomically into ``runs/<hash>``."""
    from ..measure import write_csv

    final = out / RUNS / run.hash
    tmp = out / RUNS / f".tmp-{run.hash}-{os.getpid()}"
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    if result["status"] == OK:
        write_csv(tmp / "force.csv", result["columns"])
    record = {k: v for k, v in result.items() if k != "columns"}
    record.update({"run": run.index, "config_hash": run.hash, "grid": run.values,
                   "config": run.cfg.to_dict()})  # fmt: skip
    _write_json(tmp / "result.json", record)
    if final.exists():  # a failed run being redone
        shutil.rmtree(final)
    os.replace(tmp, final)


def read_status(out: Path, run: Run) -> str | None:
    """Status recorded for ``run`` in ``out`` (``ok`` | ``failed``), None if not run yet."""
    p = out / RUNS / run.hash / "result.json"
    try:
        return json.loads(p.read_text()).get("status")
    except (OSError, ValueError):
        return None


def assemble(out: Path, runs: list[Run]) -> Path:
    """Write ``sweep.csv`` from the run files in ``out`` (see the module docstring)."""
    keys = list(runs[0].values) if runs else []
    tables = []
    columns: list[str] = []
    for run in runs:
        d = out / RUNS / run.hash
        rec = json.loads((d / "result.json").read_text())
        header, rows = [], []
        if rec["status"] == OK:
            with open(d / "force.csv", newline="") as fh:
                header, *rows = list(csv.reader(fh))
            columns += [c for c in header if c not in columns]
        tables.append((run, rec, header, rows))
    own = {*LEAD, *STATUS, *keys}
    names = [f"measure.{c}" if c in own else c for c in columns]  # never shadow our own
    path = out / SWEEP_CSV
    tmp = path.with_name(path.name + f".tmp-{os.getpid()}")
    with open(tmp, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow([*LEAD, *keys, *STATUS, *names])
        for run, rec, header, rows in tables:
            lead = [str(run.index), run.hash, *(_cell(run.values[k]) for k in keys)]
            if rec["status"] != OK:
                w.writerow([*lead, rec["status"], rec.get("error", ""), "", *[""] * len(columns)])
                continue
            at = [header.index(c) if c in header else -1 for c in columns]
            for p, row in enumerate(rows):
                w.writerow([*lead, OK, "", str(p), *(row[j] if j >= 0 else "" for j in at)])
    os.replace(tmp, path)
    return path


def run_sweep(
    base,
    grid: dict[str, list],
    out: str | Path,
    engine=None,
    resume: bool = False,
    progress: bool = True,
    overrides: dict | None = None,
    fn=run_point,
) -> dict:
    """Run every grid point of ``base`` on ``engine`` (default: a local engine) into ``out``.

    ``resume`` skips runs whose config hash already has an ``ok`` result in ``out`` (failed
    runs are redone); without it, a directory that already holds a sweep is refused. A run
    that fails is recorded with its error and the others go on. Returns a summary: counts
    of ``runs``, ``ok``, ``failed``, ``skipped`` and the paths written.
    """
    from tqdm import tqdm

    from .engines import LocalEngine

    out = Path(out)
    runs = expand(base, grid)
    man_path = out / MANIFEST
    ver = versions()
    if man_path.exists():
        if not resume:
            raise ConfigError(
                f"{str(out)!r} already holds a sweep ({MANIFEST}); pass --resume to finish it "
                "or choose another --out"
            )
        old = json.loads(man_path.read_text())
        was = old.get("versions", {})
        if (was.get("catomenv"), was.get("source")) != (ver["catomenv"], ver["source"]):
            raise ConfigError(
                f"{str(out)!r} was written by catomenv {was.get('catomenv')} (source "
                f"{was.get('source')}), this is {ver['catomenv']} (source {ver['source']}); "
                "resuming would mix results of two versions: choose another --out"
            )
    (out / RUNS).mkdir(parents=True, exist_ok=True)
    for stale in (out / RUNS).glob(".tmp-*"):  # left by a killed driver
        shutil.rmtree(stale, ignore_errors=True)
    done = {r.hash for r in runs if resume and read_status(out, r) == OK}
    todo = [r for r in runs if r.hash not in done]
    own = engine is None
    engine = engine or LocalEngine()
    manifest = {
        "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "command": sys.argv,
        "versions": ver,
        "engine": engine.describe(),
        "base_config": base.to_dict(),
        "base_hash": config_hash(base),
        "overrides": overrides or {},
        "grid": grid,
        "runs": [{"run": r.index, "config_hash": r.hash, "grid": r.values,
                  "status": OK if r.hash in done else "pending"} for r in runs],  # fmt: skip
    }
    _write_json(man_path, manifest)
    status = {r.hash: OK for r in runs if r.hash in done}
    t0 = time.perf_counter()
    try:
        engine.prepare([r.cfg for r in todo])
        bar = tqdm(total=len(todo), desc="sweep", unit="run", disable=not progress)
        with bar:
            for k, res in engine.imap([r.cfg for r in todo], fn):
                run = todo[k]
                write_run(out, run, res)
                status[run.hash] = res["status"]
                if res["status"] == FAILED:
                    bar.write(f"run {run.index} {run.values} failed: {res['error']}")
                bar.update(1)
    finally:
        if own:
            engine.close()
        for entry in manifest["runs"]:
            entry["status"] = status.get(entry["config_hash"], "pending")
        manifest["wall_s"] = time.perf_counter() - t0
        _write_json(man_path, manifest)
    path = assemble(out, runs)
    failed = sum(1 for s in status.values() if s == FAILED)
    return {
        "runs": len(runs),
        "ok": len(runs) - failed,
        "failed": failed,
        "skipped": len(done),
        "sweep_csv": str(path),
        "manifest": str(man_path),
        "wall_s": manifest["wall_s"],
    }


__all__ = ["assemble", "read_status", "run_sweep", "versions", "write_run"]
