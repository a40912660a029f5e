"""Policies of the RL benchmark (``agents/benchmark.py``), as objects that produce actions.

Every policy has ``reset(env, seed)`` (called at the start of an episode with the env it
will act in) and ``act(obs) -> action`` (the env's flat Box action). The policies never
write an action value by hand: they say what they want per module -- a torque fraction
``tau_i / tau`` in [-1, 1] and a reconnection code (index rule / hold / release) -- and
:class:`Codec` turns that into the env's action encoding (read from
:mod:`catomenv.envs.spec`), so the harness survives a change of the encoding.

* :class:`Fixed` -- the paper's schedule (Sec. 3.2-3.3): +tau on every module, the
  highest-index reconnection rule.
* :class:`Random` -- uniform samples of the action space (own seeded generator).
* :class:`ReleasePulse` -- hand-coded: the fixed schedule, except that every module
  releases its weak connection for one step after each completed cycle of 2r (when the
  cycle phase wraps), which lets the DEM column leave a jammed equilibrium.
* :class:`MinTorque` -- hand-coded for ``lift``: each step the smallest uniform torque
  fraction that still carries the payload (bisection over one-step look-aheads on copies
  of the env; the fixed schedule where even +tau does not carry it).
* :class:`Greedy` -- one-step greedy look-ahead, an upper reference: each step, every
  candidate action of :meth:`Greedy.candidates` is tried on a copy of the env and the one
  with the largest one-step reward is taken (cost: one env step per candidate).
* :class:`Schedule` -- any object with SB3's ``predict`` (a YAML schedule of
  :mod:`catomenv.baselines`, a trained SB3 model): its deterministic action.
* :class:`SharedSchedule` -- a parameter-shared multi-agent SB3 model (one agent per
  catom, local observations) acting in the Gymnasium env.

Copies of the env: :func:`snapshot` / :func:`restore` save and restore the env state in
place (every array and scalar the env step reads; bit-identical, tested), with
``copy.deepcopy`` as the fallback for the DEM fidelities (:func:`clone`).
"""

from __future__ import annotations

import copy
import types

import numpy as np

INDEX, HOLD, RELEASE = 0, 1, 2  # reconnection codes (catomenv.physics.state.RECONNECT_*)


class Codec:
    """Per-module (torque fraction, reconnection code) -> the env's flat action.

    Reads the encoding from :mod:`catomenv.envs.spec`: ``RECONNECT_TO_U`` (u_rec of each
    code) and, if present, ``u_of_torque`` (the u_tau of a torque fraction; absent: the
    torque fraction is u_tau itself).
    """

    def __init__(self, env):
        from catomenv.envs import spec

        self.n = int(env.unwrapped.n_active)
        self.rec_u = np.asarray(spec.RECONNECT_TO_U, dtype=np.float64)
        self._u_of_torque = getattr(spec, "u_of_torque", None)

    def encode(self, torque, reconnect) -> np.ndarray:
        """``torque`` (fractions of tau, (n,) or scalar, in [-1, 1]) and ``reconnect``
        (codes, (n,) or scalar) -> the flat (2n,) float32 action."""
        t = np.broadcast_to(np.clip(np.asarray(torque, dtype=np.float64), -1.0, 1.0), (self.n,))
        c = np.broadcast_to(np.asarray(reconnect, dtype=np.int64), (self.n,))
        out = np.empty(2 * self.n, dtype=np.float32)
        out[0::2] = t if self._u_of_torque is None else self._u_of_torque(t)
        out[1::2] = self.rec_u[c]
        return out

    def fixed(self) -> np.ndarray:
        """The paper's rule: +tau, index rule, every module."""
        return self.encode(1.0, INDEX)


# --- copies of an env ---------------------------------------------------------------------
_SKIP = (types.ModuleType, types.FunctionType, types.BuiltinFunctionType, type)


def clone(env):
    """A deep copy of ``env.unwrapped`` (modules and functions shared, not copied)."""
    u = env.unwrapped
    memo = {}
    for o in (u, getattr(u, "backend", None), getattr(u, "_step", None)):
        for v in vars(o).values() if o is not None else ():
            if isinstance(v, types.ModuleType):
                memo[id(v)] = v
    return copy.deepcopy(u, memo)


def _walk(obj, path, out, seen, depth=0):
    """Collect (owner, key, value) of every ndarray / Python scalar reachable from ``obj``
    through instance dicts, dataclass-like slots and named tuples."""
    if id(obj) in seen or depth > 6:
        return
    seen.add(id(obj))
    if isinstance(obj, tuple) and hasattr(obj, "_fields"):  # named tuple of arrays
        for f in obj._fields:
            v = getattr(obj, f)
            if isinstance(v, np.ndarray):
                out.append(("array", v, v.copy()))
            else:
                _walk(v, f"{path}.{f}", out, seen, depth + 1)
        return
    d = getattr(obj, "__dict__", None)
    if d is None or isinstance(obj, _SKIP):
        return
    for k, v in list(d.items()):
        if isinstance(v, np.ndarray):
            out.append(("array", v, v.copy()))
        elif isinstance(v, (bool, int, float, str, np.generic)) or v is None:
            out.append(("attr", (obj, k), v))  # immutable: saved as is
        elif isinstance(v, np.random.Generator):
            out.append(("rng", v, copy.deepcopy(v.bit_generator.state)))
        elif isinstance(v, (list, dict, set, bytes)):
            continue  # configuration and caches (bound kernels), not step state
        elif not isinstance(v, _SKIP) and not callable(v):
            _walk(v, f"{path}.{k}", out, seen, depth + 1)


def snapshot(env):
    """The state of ``env`` (analytic fidelity) for :func:`restore` (in place)."""
    out = []
    _walk(env.unwrapped, "env", out, set())
    return out


def restore(snap) -> None:
    """Write a :func:`snapshot` back into the env it was taken from (in place)."""
    for kind, where, val in snap:
        if kind == "array":
            where[...] = val
        elif kind == "rng":
            where.bit_generator.state = copy.deepcopy(val)
        else:
            obj, key = where
            if getattr(obj, key) != val:
                object.__setattr__(obj, key, val)  # frozen dataclasses too


class Lookahead:
    """One-step look-ahead on ``env``: ``try_action(a) -> (reward, info)`` leaves the env
    unchanged. Analytic: snapshot / restore in place; DEM: a deep copy per candidate."""

    def __init__(self, env):
        self.env = env.unwrapped
        self.inplace = self.env.opts.fidelity == "analytic"
        self.evals = 0

    def begin(self):
        self._snap = snapshot(self.env) if self.inplace else None

    def try_action(self, a):
        self.evals += 1
        if self.inplace:
            _, r, term, trunc, info = self.env.step(a)
            restore(self._snap)
        else:
            _, r, term, trunc, info = clone(self.env).step(a)
        return float(r), info


# --- policies -----------------------------------------------------------------------------
class BenchPolicy:
    """Base: ``reset(env, seed)`` then ``act(obs)`` per step."""

    name = "policy"
    deterministic = True  # same episode for every seed (without random_start)

    def reset(self, env, seed: int) -> None:
        self.env = env
        self.codec = Codec(env)

    def act(self, obs) -> np.ndarray:
        raise NotImplementedError


class Fixed(BenchPolicy):
    name = "fixed"

    def act(self, obs):
        return self.codec.fixed()


class Random(BenchPolicy):
    name = "random"
    deterministic = False

    def reset(self, env, seed):
        super().reset(env, seed)
        self.rng = np.random.default_rng(seed)
        sp = env.action_space
        self.lo, self.hi = np.asarray(sp.low), np.asarray(sp.high)

    def act(self, obs):
        return self.rng.uniform(self.lo, self.hi).astype(np.float32)


def _cycle_phase(obs, n):
    from catomenv.envs import spec

    return float(obs[spec.N_MODULE_FEATURES * n + spec.CYCLE_PHASE])


class ReleasePulse(BenchPolicy):
    """Fixed schedule; after each completed cycle of 2r every module releases for
    ``width`` steps (the cycle phase of the observation wrapped)."""

    name = "release-pulse"

    def __init__(self, width: int = 1):
        self.width = int(width)

    def reset(self, env, seed):
        super().reset(env, seed)
        self._prev = None
        self._left = 0

    def act(self, obs):
        c = _cycle_phase(obs, self.codec.n)
        if self._prev is not None and c < self._prev - 0.5:
            self._left = self.width
        self._prev = c
        if self._left > 0:
            self._left -= 1
            return self.codec.encode(1.0, RELEASE)
        return self.codec.fixed()


class MinTorque(BenchPolicy):
    """Lift: the smallest uniform torque fraction (index rule) with which the payload
    moves this step, by ``iters`` bisection look-aheads; +tau when even that stalls."""

    name = "min-torque"

    def __init__(self, iters: int = 7, margin: float = 0.0):
        self.iters, self.margin = int(iters), float(margin)

    def reset(self, env, seed):
        super().reset(env, seed)
        self.look = Lookahead(env)

    def act(self, obs):
        enc = self.codec.encode
        self.look.begin()
        if not self.look.try_action(enc(1.0, INDEX))[1]["moved"]:
            return enc(1.0, INDEX)
        lo, hi = 0.0, 1.0
        for _ in range(self.iters):
            mid = 0.5 * (lo + hi)
            if self.look.try_action(enc(mid, INDEX))[1]["moved"]:
                hi = mid
            else:
                lo = mid
        return enc(min(1.0, hi * (1.0 + self.margin)), INDEX)


class Greedy(BenchPolicy):
    """One-step greedy look-ahead over :meth:`candidates` (an upper reference).

    Candidates: the fixed action; uniform torque fractions ``levels`` with the index
    rule; every module releasing; every module holding; and, per group of modules (at
    most ``max_groups`` contiguous groups of the backend's module order), that group with
    zero torque or releasing while the others follow the fixed rule. Ties keep the
    earlier candidate (the fixed action first).
    """

    name = "greedy"

    def __init__(self, levels=(0.5, 0.0), max_groups: int = 16, per_group: bool = True):
        self.levels = tuple(float(x) for x in levels)
        self.max_groups = int(max_groups)
        self.per_group = bool(per_group)

    def reset(self, env, seed):
        super().reset(env, seed)
        self.look = Lookahead(env)
        self._cands = self.candidates()

    def candidates(self) -> list[np.ndarray]:
        enc, n = self.codec.encode, self.codec.n
        c = [enc(1.0, INDEX)] + [enc(x, INDEX) for x in self.levels]
        c += [enc(1.0, RELEASE), enc(1.0, HOLD)]
        if self.per_group:
            for g in np.array_split(np.arange(n), min(n, self.max_groups)):
                t = np.ones(n)
                t[g] = 0.0
                c.append(enc(t, INDEX))
                rc = np.full(n, INDEX)
                rc[g] = RELEASE
                c.append(enc(1.0, rc))
        return c

    def act(self, obs):
        self.look.begin()
        best, best_r = self._cands[0], -np.inf
        for a in self._cands:
            r, _ = self.look.try_action(a)
            if r > best_r:
                best, best_r = a, r
        return best


class Schedule(BenchPolicy):
    """An object with SB3's ``predict(obs, deterministic=True)`` (a trained model, a
    :mod:`catomenv.baselines` schedule)."""

    def __init__(self, model, name: str):
        self.model, self.name = model, name

    def act(self, obs):
        a, _ = self.model.predict(obs, deterministic=True)
        return np.asarray(a, dtype=np.float32)


class SharedSchedule(BenchPolicy):
    """A parameter-shared multi-agent model (trained on the PettingZoo view,
    :func:`catomenv.parallel_env`) acting in the Gymnasium env: each step every module's
    agent gets its local observation (:func:`catomenv.envs.parallel.local_observations`,
    the parallel env's own) and the model's deterministic (u_tau, u_rec) for it are
    interleaved into the flat action -- the same episode as in the parallel env, so the
    return (the shared reward summed over the episode) is the single-agent env's."""

    def __init__(self, model, name: str):
        self.model, self.name = model, name

    def act(self, obs):
        from catomenv.envs.parallel import local_observations

        a, _ = self.model.predict(local_observations(obs, self.codec.n), deterministic=True)
        return np.asarray(a, dtype=np.float32).reshape(-1)


#: scripted policy name -> factory
SCRIPTED = {
    "fixed": Fixed,
    "random": Random,
    "release-pulse": ReleasePulse,
    "min-torque": MinTorque,
    "greedy": Greedy,
}


def shipped_schedule(name: str):
    """Path of the shipped YAML schedule ``configs/schedules/<name>.yaml`` or None."""
    from catomenv.resources import configs_dir

    p = configs_dir() / "schedules" / f"{name}.yaml"
    return p if p.exists() else None


def is_scripted(name: str) -> bool:
    return name in SCRIPTED or str(name).endswith((".yaml", ".yml")) or bool(
        shipped_schedule(str(name)))  # fmt: skip


def make_scripted(name: str, **kw) -> BenchPolicy:
    """A scripted policy by name: :data:`SCRIPTED`, a shipped schedule name
    (``configs/schedules/<name>.yaml``) or a YAML schedule path."""
    from catomenv.errors import ConfigError

    if name in SCRIPTED:
        return SCRIPTED[name](**kw)
    path = shipped_schedule(str(name)) or (name if str(name).endswith((".yaml", ".yml")) else None)
    if path is not None:
        from catomenv.baselines import load_schedule

        return Schedule(load_schedule(path), name=str(name))
    raise ConfigError(
        f"policy {name!r} unknown; allowed {sorted(SCRIPTED)}, a shipped schedule name or a "
        "YAML schedule path"
    )


__all__ = [
    "Codec",
    "clone",
    "snapshot",
    "restore",
    "Lookahead",
    "BenchPolicy",
    "Fixed",
    "Random",
    "ReleasePulse",
    "MinTorque",
    "Greedy",
    "Schedule",
    "SharedSchedule",
    "SCRIPTED",
    "make_scripted",
    "is_scripted",
]
