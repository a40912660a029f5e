"""Engines that run many configs: in process, on a local process pool, or on Ray.

Every engine has the same small interface, so the sweep driver and the figure sweeps of
``catomenv reproduce`` do not know which one runs them:

* ``prepare(cfgs)`` compiles what those configs need where it pays (the local engine in
  the parent before forking; the Ray engine in each actor's constructor);
* ``imap(items, fn=run_point)`` yields ``(index, result)`` as runs finish, where
  ``result`` is ``fn(item)`` (a :func:`~catomenv.sweep.worker.run_point` record) or, if the
  worker process was lost more often than ``max_retries`` allows, a failed-run record;
* ``map(items)`` is the same in input order; ``close()`` (or ``with``) frees the workers.

Choose one with :func:`make_engine`; make one current for the figure sweeps with
:func:`use_engine`. The Ray engine lives in :mod:`catomenv.sweep.ray_engine` and is the
only code here that imports Ray.
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import os
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool

from ..errors import ConfigError, EngineError
from ..validation import check_int
from .worker import cpu_budget, failure, identity, limit_numba_threads, run_point, warm_up

ENGINES = ("local", "ray")


class Engine:
    """Base class (see the module docstring). Subclasses implement :meth:`imap`."""

    name = "engine"
    workers = 1

    def prepare(self, cfgs: Sequence) -> None:
        """Compile what ``cfgs`` need, where it pays for this engine (default: nothing)."""

    def imap(self, items: Sequence, fn: Callable = run_point) -> Iterator[tuple[int, dict]]:
        raise NotImplementedError

    def map(self, items: Sequence, fn: Callable = run_point) -> list:
        """``fn`` over ``items``; results in input order."""
        out: list = [None] * len(items)
        for i, res in self.imap(items, fn):
            out[i] = res
        return out

    def identities(self) -> list[dict]:
        """The :func:`~catomenv.sweep.worker.identity` of every worker."""
        return [identity()]

    def describe(self) -> dict:
        """Engine name and worker count (for the sweep manifest)."""
        return {"engine": self.name, "workers": self.workers}

    def close(self) -> None:
        """Free the workers (idempotent)."""

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _child_init() -> None:
    """In a pool child: one Numba thread (the pool already uses every core)."""
    limit_numba_threads(1)


def default_workers() -> int:
    """``CATOMENV_WORKERS`` if set, else :func:`~catomenv.sweep.worker.cpu_budget`."""
    env = os.environ.get("CATOMENV_WORKERS")
    if env:
        return check_int("CATOMENV_WORKERS", int(env) if env.isdigit() else env, 1, 4096)
    return cpu_budget()


class LocalEngine(Engine):
    """This machine: in process for one worker, else a pool of ``workers`` child processes.

    The kernels are compiled in the parent before the children are forked (the children
    inherit compiled code; where ``fork`` is unavailable they load Numba's cache). Each
    child runs one run at a time with one Numba thread; a child that dies (killed, out of
    memory) loses only its own run, which is retried on a fresh child up to
    ``max_retries`` times and then recorded as failed.
    """

    name = "local"

    def __init__(
        self, workers: int | None = None, max_retries: int = 2, start_method: str | None = None
    ):
        from ..validation import check_choice

        self.workers = check_int("workers", workers or default_workers(), 1, 4096)
        self.max_retries = check_int("max_retries", max_retries, 0, 100)
        self._warmed: set = set()
        methods = mp.get_all_start_methods()
        if start_method is None:
            start_method = "fork" if "fork" in methods else "spawn"
        self.start_method = check_choice("start_method", start_method, methods)
        self._ctx = mp.get_context(self.start_method)

    def describe(self) -> dict:
        return {**super().describe(), "start_method": self.start_method}

    def prepare(self, cfgs: Sequence) -> None:
        # compiled code survives a fork only; spawned children load Numba's cache anyway
        if self.workers > 1 and len(cfgs) > 1 and self.start_method == "fork":
            self._warmed = warm_up(cfgs, self._warmed)

    def _pool(self) -> ProcessPoolExecutor:
        return ProcessPoolExecutor(1, mp_context=self._ctx, initializer=_child_init)

    def imap(self, items: Sequence, fn: Callable = run_point) -> Iterator[tuple[int, dict]]:
        n = min(self.workers, len(items))
        if n <= 1:
            for i, item in enumerate(items):
                yield i, fn(item)
            return
        # n single-process pools with one run in flight each: a dead child is attributed
        # to exactly the run it was doing
        queue = list(range(len(items)))[::-1]
        tries = [0] * len(items)
        slots = [self._pool() for _ in range(n)]
        running: dict = {}  # future -> (slot, index)
        try:
            while queue or running:
                for s, pool in enumerate(slots):
                    if queue and all(s != v[0] for v in running.values()):
                        i = queue.pop()
                        running[pool.submit(fn, items[i])] = (s, i)
                done, _ = wait(list(running), return_when=FIRST_COMPLETED)
                for fut in done:
                    s, i = running.pop(fut)
                    try:
                        res = fut.result()
                    except BrokenProcessPool:
                        slots[s].shutdown(wait=False, cancel_futures=True)
                        slots[s] = self._pool()
                        tries[i] += 1
                        if tries[i] <= self.max_retries:
                            queue.append(i)
                            continue
                        res = failure(
                            f"WorkerLost: the worker process died {tries[i]} times running "
                            "this config (killed, out of memory or a crash in native code)"
                        )
                    except Exception as exc:  # noqa: BLE001 - e.g. an unpicklable item
                        res = failure(exc)
                    yield i, res
        finally:
            for pool in slots:
                pool.shutdown(wait=False, cancel_futures=True)


def make_engine(
    name: str = "local",
    workers: int | None = None,
    address: str | None = None,
    max_retries: int = 2,
) -> Engine:
    """An engine by name: ``local`` (:class:`LocalEngine`) or ``ray``
    (:class:`~catomenv.sweep.ray_engine.RayEngine`; ``address`` or ``RAY_ADDRESS`` picks an
    existing cluster, else a local Ray is started)."""
    from ..validation import check_choice

    check_choice("engine", name, ENGINES)
    if name == "local":
        if address:
            raise ConfigError("--address needs --engine ray (the local engine uses this machine)")
        return LocalEngine(workers, max_retries=max_retries)
    try:
        from .ray_engine import RayEngine
    except ImportError as exc:
        if not (exc.name or "").startswith("ray"):
            raise
        raise EngineError(
            "the ray engine needs Ray, which is not installed: pip install 'catomenv[ray]'"
        ) from None
    return RayEngine(workers, address=address, max_restarts=max_retries)


class LazyEngine(Engine):
    """An engine made by ``factory()`` on first use (``catomenv reproduce --engine ray`` of
    a figure without DEM sweeps then never starts Ray)."""

    def __init__(self, factory: Callable[[], Engine], name: str = "engine"):
        self._factory = factory
        self._engine: Engine | None = None
        self.name = name

    @property
    def engine(self) -> Engine:
        if self._engine is None:
            self._engine = self._factory()
            self.name, self.workers = self._engine.name, self._engine.workers
        return self._engine

    def prepare(self, cfgs: Sequence) -> None:
        self.engine.prepare(cfgs)

    def imap(self, items: Sequence, fn: Callable = run_point) -> Iterator[tuple[int, dict]]:
        return self.engine.imap(items, fn)

    def identities(self) -> list[dict]:
        return self.engine.identities()

    def describe(self) -> dict:
        return self.engine.describe()

    def close(self) -> None:
        if self._engine is not None:
            self._engine.close()


_CURRENT: list[Engine] = []


@contextlib.contextmanager
def use_engine(engine: Engine):
    """Make ``engine`` the one :func:`current_engine` returns inside the ``with`` block
    (how ``catomenv reproduce --engine`` reaches the figure modules' sweeps)."""
    _CURRENT.append(engine)
    try:
        yield engine
    finally:
        _CURRENT.remove(engine)


def current_engine() -> Engine | None:
    """The innermost engine made current by :func:`use_engine`, or None."""
    return _CURRENT[-1] if _CURRENT else None


__all__ = [
    "ENGINES",
    "Engine",
    "LazyEngine",
    "LocalEngine",
    "current_engine",
    "default_workers",
    "make_engine",
    "use_engine",
]
