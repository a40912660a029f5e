"""Native vector env of the DEM fidelities (``elastic``, ``rigid-frames``).

``gym.make_vec(id, n, vectorization_mode="vector_entry_point", fidelity="elastic")``
returns a :class:`DEMVectorEnv`: ``num_envs`` copies of the single env
(:class:`catomenv.envs.core.CatomEnv`), built once and copied (the scene is built and
relaxed once, not ``num_envs`` times), each with its own DEM state, actions, quasi-static
convergence test, episode counters and autoreset. A vector step steps every copy with the
single env's own code (:class:`catomenv.envs.core.InterfaceStep`: the backend's loading
increment, then the Numba env step of :mod:`catomenv.envs.step`), so copy ``i`` is
bit-identical to a single env made with the same kwargs and seeded ``seed + i``
(tests/envs/test_dem_vector.py). Semantics are those of Gymnasium's
``SyncVectorEnv`` with the default ``AutoresetMode.NEXT_STEP``: the step after an
episode ends resets that copy (its action ignored, reward 0, terminated/truncated False,
its info the reset info), and ``info`` holds every key of the copies' infos as an array
with the ``_key`` mask of the copies that have it (:meth:`VectorEnv._add_info`).

Parallel across copies: the copies are split into ``threads`` contiguous chunks stepped on
Python threads; the DEM step loop (:func:`catomenv.physics.step.run_steps`) releases the
GIL, the driver's Python bookkeeping between its calls does not. Measured (README,
``catomenv bench env``): ``run_steps`` is 60-85 % of a DEM env step (pump Nz = 4, square
4x1), which bounds the gain of two threads on two cores below 2x, and to nothing on a
machine whose cores are busy. ``threads`` (default :func:`default_threads`: the
environment variable ``CATOMENV_DEM_THREADS`` or Numba's thread count, at most
``num_envs``; 1: every copy in the caller's thread) does not change any number.

What is not batched: the copies are not stepped in one kernel call (the loading program
of :class:`catomenv.measure.quasistatic.QuasiStaticDriver` runs per copy in Python; a
Numba port of it was prototyped on branch ``i14-vecenv-port-wip``, see its docstring).
"""

from __future__ import annotations

import copy
import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ..errors import ConfigError
from ..validation import check_int

#: the DEM fidelities this vector env serves
DEM_FIDELITIES = ("elastic", "rigid-frames")


def default_threads() -> int:
    """Threads of a DEM vector env made now: ``CATOMENV_DEM_THREADS`` if set (>= 1), else
    Numba's thread count (``numba.get_num_threads()``: the CPU count, ``NUMBA_NUM_THREADS``
    or what ``numba.set_num_threads`` set, e.g. the RLlib recipe's per-runner limit)."""
    v = os.environ.get("CATOMENV_DEM_THREADS")
    if v is not None:
        return check_int("CATOMENV_DEM_THREADS", int(v), 1, 1024)
    import numba

    return max(1, int(numba.get_num_threads()))


def _env_class(scene: str):
    from .primitive import PrimitiveMIEnv
    from .pump import PumpActuatorEnv
    from .square import SquareActuatorEnv

    return {"square": SquareActuatorEnv, "pump": PumpActuatorEnv,
            "primitive": PrimitiveMIEnv}[scene]  # fmt: skip


class DEMVectorEnv(VectorEnv):
    """``num_envs`` copies of one DEM scene env stepped together (see module docstring).

    ``threads``: Python threads the copies are split over (None: :func:`default_threads`,
    at most ``num_envs``; 1: serial); the results do not depend on it. Every other kwarg is
    the single env's (``fidelity`` must be "elastic" or "rigid-frames"). The copies are
    :attr:`envs` (unwrapped :class:`~catomenv.envs.core.CatomEnv`).
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(self, scene: str, num_envs: int = 1, max_episode_steps: int | None = None,
                 render_mode: str | None = None, threads: int | None = None,
                 **kwargs):  # fmt: skip
        if render_mode is not None:
            raise ConfigError("render_mode is not supported by the native vector env; use None")
        self.num_envs = check_int("num_envs", num_envs, 1, 1 << 16)
        fid = kwargs.get("fidelity", "analytic")
        if fid not in DEM_FIDELITIES:
            raise ConfigError(f"DEMVectorEnv serves fidelity in {DEM_FIDELITIES}, got {fid!r}")
        if kwargs.get("action_format", "box") != "box":
            raise ConfigError("the native vector env supports action_format='box' only")
        if max_episode_steps is not None:
            kwargs = {**kwargs, "max_steps": max_episode_steps}
        t = default_threads() if threads is None else check_int("threads", threads, 1, 1024)
        self.threads = min(t, self.num_envs)
        first = _env_class(scene)(**kwargs)
        # the template is built and relaxed once; the copies share none of its arrays
        self.envs = [first] + [copy.deepcopy(first) for _ in range(self.num_envs - 1)]
        self.scene = scene
        self.n_active = first.n_active
        self.opts = first.opts
        self.single_observation_space = first.observation_space
        self.single_action_space = first.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.render_mode = None
        N, n_obs = self.num_envs, first.observation_space.shape[0]
        self._obs = np.zeros((N, n_obs), dtype=np.float32)
        self._rew = np.zeros(N)
        self._term = np.zeros(N, dtype=np.bool_)
        self._trunc = np.zeros(N, dtype=np.bool_)
        self._infos: list[dict] = [{} for _ in range(N)]
        self._autoreset = np.zeros(N, dtype=np.bool_)
        self._chunks = [range(k * N // self.threads, (k + 1) * N // self.threads)
                        for k in range(self.threads)]  # fmt: skip
        self._pool = None

    def __getstate__(self) -> dict:
        return {**self.__dict__, "_pool": None}

    # -- running the copies --------------------------------------------------------------
    def _run(self, fn) -> None:
        """``fn(i)`` for every copy, chunks of copies on the threads (in copy order within a
        chunk); an exception of any copy is raised here."""
        if self.threads == 1:
            for i in range(self.num_envs):
                fn(i)
            return
        if self._pool is None:
            self._pool = ThreadPoolExecutor(self.threads, thread_name_prefix="catomenv-dem")

        def chunk(r):
            for i in r:
                fn(i)

        for f in [self._pool.submit(chunk, r) for r in self._chunks]:
            f.result()

    def _batch_infos(self, mask=None) -> dict:
        infos: dict = {}
        for i, info in enumerate(self._infos):
            if mask is None or mask[i]:
                infos = self._add_info(infos, info, i)
        return infos

    # -- gym vector API ------------------------------------------------------------------
    def reset(self, *, seed: int | list[int | None] | None = None, options: dict | None = None):
        """Reset the copies (seeds as Gymnasium's sync vector env: int -> seed + i, or a
        list); ``options={"elongation": x}`` (m) starts them there, ``options["reset_mask"]``
        ((N,) bool) resets only those copies."""
        N = self.num_envs
        if seed is None:
            seeds = [None] * N
        elif isinstance(seed, (int, np.integer)):
            seeds = [int(seed) + i for i in range(N)]
        else:
            seeds = list(seed)
            if len(seeds) != N:
                raise ConfigError(f"seed list needs {N} entries, got {len(seeds)}")
        options = dict(options) if options else {}
        mask = options.pop("reset_mask", None)
        if mask is None:
            mask = np.ones(N, dtype=np.bool_)
        else:
            mask = np.asarray(mask)
            if mask.shape != (N,) or mask.dtype != np.bool_ or not mask.any():
                raise ConfigError(f"options['reset_mask'] must be a ({N},) bool array with a "
                                  "True entry")  # fmt: skip
        opts = options or None

        def one(i):
            if mask[i]:
                self._obs[i], self._infos[i] = self.envs[i].reset(seed=seeds[i], options=opts)

        self._run(one)
        self._term[mask] = False
        self._trunc[mask] = False
        self._autoreset[mask] = False
        if seeds[0] is not None:
            self._np_random_seed = seeds[0]
        return self._obs.copy(), self._batch_infos(mask)

    def step(self, actions):
        a = np.asarray(actions)
        if a.shape != self.action_space.shape:
            raise ConfigError(f"actions must have shape {self.action_space.shape}, got {a.shape}")
        if not np.isfinite(a).all():
            raise ConfigError("actions contain NaN or inf; allowed: finite values in [-1, 1]")
        auto = self._autoreset.copy()

        def one(i):
            env = self.envs[i]
            if auto[i]:
                self._obs[i], self._infos[i] = env.reset()
                self._rew[i], self._term[i], self._trunc[i] = 0.0, False, False
            else:
                (self._obs[i], self._rew[i], self._term[i], self._trunc[i],
                 self._infos[i]) = env.step(a[i])  # fmt: skip

        self._run(one)
        self._autoreset = self._term | self._trunc
        return (self._obs.copy(), self._rew.copy(), self._term.copy(), self._trunc.copy(),
                self._batch_infos())  # fmt: skip

    def close_extras(self, **kwargs) -> None:
        if getattr(self, "_pool", None) is not None:  # (also after a failed __init__)
            self._pool.shutdown()
            self._pool = None
        for env in getattr(self, "envs", ()):
            env.close()


__all__ = ["DEMVectorEnv", "DEM_FIDELITIES", "default_threads"]
