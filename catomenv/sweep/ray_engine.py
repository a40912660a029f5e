"""The Ray engine: warm actors on a local Ray or on a cluster (``pip install catomenv[ray]``).

* One actor per CPU of the cluster (or ``workers``), each asking Ray for one CPU, with one
  Numba thread (Numba ignores the ``OMP_NUM_THREADS=1`` that Ray sets), compiled once in
  its constructor: kernels load from Numba's cache of the installed package (~0.3 s), then
  every run is a method call on a warm process (a fresh Ray task would pay the import and
  the cache load every time, 1.5-2 s here).
* ``max_restarts``: an actor whose process dies is restarted (its constructor runs again)
  and its runs are retried on it; a run lost more often than that is recorded as failed.
* The driver refuses to start if any actor runs another catomenv (version or source hash,
  :func:`~catomenv.sweep.worker.identity`) than the driver: results would silently mix.
* ``address`` (or ``RAY_ADDRESS``) connects to an existing cluster; without it, a new local
  Ray is started (even if a cluster runs on this machine) and shut down with the engine.
  A Ray session that is already initialised (e.g. by the caller) is used as it is and left
  running.

Install catomenv on every node (the same wheel); shipping it with ``runtime_env``
``py_modules`` works but makes Numba recompile in every job, because Numba keys its cache
on the source path (33 s instead of 0.3 s per worker here). No shared filesystem is needed:
configs go to the actors as objects and result columns come back.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator, Sequence

import ray

from ..errors import EngineError
from ..validation import check_int
from .engines import Engine
from .worker import failure, identity, run_point, same_code

#: runs queued on each actor at a time (the second hides the driver round trip)
IN_FLIGHT = 2


@ray.remote(num_cpus=1)
class SweepWorker:
    """A warm Ray actor: compiled in ``__init__``, then runs ``fn(cfg)`` per call.

    Ray ships this class by value; its methods import what they run from the catomenv
    installed on the worker's node, so :meth:`identity` reports that installation.
    """

    def __init__(self, warm_cfgs: list):
        from catomenv.sweep import worker

        worker.limit_numba_threads(1)
        self._warmed = worker.warm_up(warm_cfgs)

    def identity(self) -> dict:
        from catomenv.sweep import worker

        return worker.identity()

    def numba_threads(self) -> int:
        import numba

        return numba.get_num_threads()

    def prepare(self, cfgs: list) -> None:
        from catomenv.sweep import worker

        self._warmed = worker.warm_up(cfgs, self._warmed)

    def run(self, fn: Callable, item):
        return fn(item)


def _kinds(cfgs: Sequence, known: set) -> list:
    """One config per (fidelity, scene kind, program kind) not in ``known`` (updated)."""
    out = []
    for c in cfgs:
        key = (c.fidelity, c.scene.kind, c.program.kind)
        if key not in known:
            known.add(key)
            out.append(c)
    return out


class RayEngine(Engine):
    """Warm actors on Ray (see the module docstring)."""

    name = "ray"

    def __init__(
        self,
        workers: int | None = None,
        address: str | None = None,
        max_restarts: int = 2,
        init_kwargs: dict | None = None,
    ):
        self.max_restarts = check_int("max_restarts", max_restarts, 0, 100)
        self.address = address or os.environ.get("RAY_ADDRESS") or None
        self._owns = False
        if not ray.is_initialized():
            kw = {"include_dashboard": False, "logging_level": "warning", **(init_kwargs or {})}
            try:
                # "local": always a new local Ray, never a cluster that happens to run here
                ray.init(address=self.address or "local", **kw)
            except (ConnectionError, RuntimeError, ValueError) as exc:
                raise EngineError(
                    f"cannot connect to the Ray cluster at {self.address!r}: {exc}"
                ) from None
            self._owns = True
        cpus = int(ray.cluster_resources().get("CPU", 0))
        if cpus < 1:
            raise EngineError("the Ray cluster has no CPUs to run sweep workers on")
        self.workers = check_int("workers", workers or cpus, 1, cpus)
        self._actors: list = []
        self._known: set = set()

    def describe(self) -> dict:
        return {**super().describe(), "address": self.address or "local"}

    def prepare(self, cfgs: Sequence) -> None:
        new = _kinds(cfgs, self._known)
        if not self._actors:
            opts = {"max_restarts": self.max_restarts, "max_task_retries": self.max_restarts}
            self._actors = [SweepWorker.options(**opts).remote(new) for _ in range(self.workers)]
            self._check_versions()
        elif new:
            ray.get([a.prepare.remote(new) for a in self._actors])

    def _check_versions(self) -> None:
        try:
            ids = ray.get([a.identity.remote() for a in self._actors])
        except ray.exceptions.RayError as exc:
            self.close()
            raise EngineError(
                "a Ray worker could not start catomenv; install the same catomenv on every "
                f"node (pip install 'catomenv[ray]'): {exc}"
            ) from None
        me = identity()
        bad = [w for w in ids if not same_code(w, me)]
        if bad:
            self.close()
            w = bad[0]
            raise EngineError(
                f"{len(bad)} of {len(ids)} Ray workers run another catomenv than this driver "
                f"(worker on {w['host']}: {w['catomenv']} source {w['source']}; driver: "
                f"{me['catomenv']} source {me['source']}); install the same version everywhere"
            )

    def identities(self) -> list[dict]:
        return ray.get([a.identity.remote() for a in self._actors]) if self._actors else []

    def imap(self, items: Sequence, fn: Callable = run_point) -> Iterator[tuple[int, dict]]:
        if not items:
            return
        self.prepare(items)
        actors = list(self._actors)
        queue = list(range(len(items)))[::-1]
        tries = [0] * len(items)
        running: dict = {}  # ObjectRef -> (actor, index)
        while queue or running:
            for a in actors:
                load = sum(1 for v in running.values() if v[0] is a)
                while queue and load < IN_FLIGHT:
                    i = queue.pop()
                    running[a.run.remote(fn, items[i])] = (a, i)
                    load += 1
            if not running:  # every actor is gone
                for i in reversed(queue):
                    yield i, failure("WorkerLost: no Ray worker left (all restarts used)")
                return
            (ref,), _ = ray.wait(list(running), num_returns=1)
            a, i = running.pop(ref)
            try:
                res = ray.get(ref)
            except ray.exceptions.RayActorError as exc:
                # restarts used up: the actor is dead; its runs go to the others
                if a in actors:
                    actors.remove(a)
                tries[i] += 1
                if tries[i] <= self.max_restarts and actors:
                    queue.append(i)
                    continue
                res = failure(f"WorkerLost: {type(exc).__name__}: {exc}")
            except ray.exceptions.RayTaskError as exc:
                res = failure(exc.cause if exc.cause is not None else exc)
            yield i, res

    def close(self) -> None:
        for a in self._actors:
            try:
                ray.kill(a)
            except Exception:  # noqa: BLE001, S110 - already gone
                pass
        self._actors = []
        if self._owns and ray.is_initialized():
            ray.shutdown()
        self._owns = False


__all__ = ["RayEngine", "SweepWorker"]
