"""What a sweep worker does: measure one config, compile ahead, say who it is.

The contract with :mod:`catomenv.measure` is one function,
``measure_curve(cfg, progress=False) -> (columns, info)``: ``columns`` maps a name to a
1-D array (all of one length, one entry per measured point; float, int, bool or str), and
``info`` is a flat mapping of scalars. A worker passes both through unchanged; it knows no
column names, so a measurement that gains columns (estimates, settings, a per-point status)
needs no change here or in the driver.

A worker never raises for a failed run: :func:`run_point` returns a result record with
``status = "failed"`` and the error, and the driver records it and carries on.
"""

from __future__ import annotations

import hashlib
import os
import platform
import socket
import time
import traceback
from functools import lru_cache
from pathlib import Path

import numpy as np

#: result statuses of one run
OK, FAILED = "ok", "failed"


def measure(cfg):
    """The default task: :func:`catomenv.measure.measure_curve` without a progress bar."""
    from ..measure import measure_curve

    return measure_curve(cfg, progress=False)


def run_point(cfg, task=None) -> dict:
    """Run ``task(cfg)`` (default :func:`measure`) and return a result record.

    ``{"status": "ok", "columns": {...}, "info": {...}, "wall_s": s, "worker": {...}}`` or
    ``{"status": "failed", "error": "Type: message", "traceback": "...", ...}``. Only
    ``Exception`` is caught: an interrupt or a lost process is the engine's business.
    """
    task = task or measure
    t0 = time.perf_counter()
    try:
        columns, info = task(cfg)
    except Exception as exc:  # noqa: BLE001 - recorded, the sweep goes on
        return failure(exc, wall_s=time.perf_counter() - t0, tb=traceback.format_exc())
    return {
        "status": OK,
        "columns": dict(columns),
        "info": dict(info),
        "wall_s": time.perf_counter() - t0,
        "worker": identity(),
    }


def failure(exc: BaseException | str, wall_s: float = float("nan"), tb: str = "") -> dict:
    """A failed-run record for ``exc`` (an exception, or a message from the engine)."""
    msg = exc if isinstance(exc, str) else f"{type(exc).__name__}: {exc}"
    return {
        "status": FAILED,
        "error": " ".join(str(msg).split()),
        "traceback": tb,
        "wall_s": wall_s,
        "worker": identity(),
    }


def _warm_config(cfg):
    """The cheapest config that calls the same kernels as ``cfg``: the same scene, fidelity
    and program kind, one measured point at the start elongation, a short relaxation."""
    p = cfg.program
    return cfg.with_overrides(
        {
            "program.n_points": 1,
            "program.dH_end_r": p.dH_start_r,
            "program.creep_steps": min(p.creep_steps, 20),
            "program.check_every": min(p.check_every, 20),
            "program.average_steps": min(p.average_steps, 10),
            "program.max_relax_steps": min(p.max_relax_steps, 40),
        }
    )


def warm_up(cfgs, done: set | None = None) -> set:
    """Compile (or load from Numba's cache) the kernels that ``cfgs`` use, in this process.

    One cheap run per distinct (fidelity, scene kind, program kind); ``done`` holds the
    kinds already warmed (returned updated). A forked pool then inherits compiled code
    instead of loading the cache in every child (1-2 s each on this machine), and a Ray
    actor pays for it once in its constructor. Failures are ignored here (the real run
    reports them).
    """
    done = set() if done is None else done
    for cfg in cfgs:
        key = (cfg.fidelity, cfg.scene.kind, cfg.program.kind)
        if key in done:
            continue
        done.add(key)
        try:
            measure(_warm_config(cfg))
        except Exception:  # noqa: BLE001, S110 - the real run reports it
            pass
    return done


def cpu_budget() -> int:
    """CPUs this process may use: its CPU affinity, bounded by ``OMP_NUM_THREADS`` when set
    (Ray sets it to a task's or actor's CPU count, so a pool or a Numba thread team inside
    a Ray worker stays inside its allocation instead of using every core of the node)."""
    try:
        n = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        n = os.cpu_count() or 1
    omp = os.environ.get("OMP_NUM_THREADS", "")
    if omp.isdigit() and int(omp) > 0:
        n = min(n, int(omp))
    return max(1, n)


def limit_numba_threads(n: int | None = None) -> int:
    """Set Numba's thread count to ``n`` (default :func:`cpu_budget`), within what Numba was
    started with; return the count now in force. Numba reads only ``NUMBA_NUM_THREADS``
    (not ``OMP_NUM_THREADS``), so a Ray worker must call this."""
    import numba

    n = cpu_budget() if n is None else int(n)
    n = max(1, min(n, numba.config.NUMBA_NUM_THREADS))
    numba.set_num_threads(n)
    return n


@lru_cache(maxsize=1)
def source_hash() -> str:
    """SHA-256 (first 12 hex digits) of every ``*.py`` file of the installed catomenv: two
    processes with the same hash run the same code (the version string alone does not
    change between commits)."""
    root = Path(__file__).resolve().parents[1]
    h = hashlib.sha256()
    for p in sorted(root.rglob("*.py")):
        if "__pycache__" in p.parts:
            continue
        h.update(p.relative_to(root).as_posix().encode())
        h.update(b"\0")
        h.update(p.read_bytes())
    return h.hexdigest()[:12]


def identity() -> dict:
    """Who runs a result: catomenv version and source hash, Python/NumPy/Numba, host, pid."""
    import numba
    import numpy

    from .. import __version__

    return {
        "catomenv": __version__,
        "source": source_hash(),
        "python": platform.python_version(),
        "numpy": numpy.__version__,
        "numba": numba.__version__,
        "host": socket.gethostname(),
        "pid": os.getpid(),
    }


def same_code(a: dict, b: dict) -> bool:
    """True if identities ``a`` and ``b`` run the same catomenv (version and source)."""
    return (a["catomenv"], a["source"]) == (b["catomenv"], b["source"])


__all__ = [
    "FAILED",
    "OK",
    "cpu_budget",
    "failure",
    "identity",
    "limit_numba_threads",
    "measure",
    "run_point",
    "same_code",
    "source_hash",
    "warm_up",
]


def same_columns(a: dict, b: dict) -> bool:
    """True if two result-column dicts are identical: numeric columns bit for bit
    (NaN included), text columns (dtype object, e.g. ``lifting_status``) value for value."""
    if a.keys() != b.keys():
        return False
    for k in a:
        x, y = np.asarray(a[k]), np.asarray(b[k])
        if x.dtype != y.dtype or x.shape != y.shape:
            return False
        if x.dtype == object:
            if x.tolist() != y.tolist():
                return False
        elif x.tobytes() != y.tobytes():
            return False
    return True

