"""Stable-Baselines3 ``VecEnv`` over a native catomenv vector env (analytic and DEM).

SB3's own vectorisation (``DummyVecEnv`` of single envs) steps the copies one by one in
Python; :class:`NativeVecEnv` hands SB3 the native vector env of
``gym.make_vec(..., vectorization_mode="vector_entry_point")``
(:class:`catomenv.envs.vector.CatomVectorEnv`, one kernel call per step at the analytic
fidelity; :class:`catomenv.envs.dem_vector.DEMVectorEnv` at the DEM fidelities).

Semantics are SB3's: a copy whose episode ends is reset in the same step (its reset
observation returned, the last one in ``infos[i]["terminal_observation"]``,
``infos[i]["TimeLimit.truncated"]`` = truncated and not terminated, every step as
SB3's ``DummyVecEnv``), through the vector
env's ``reset(options={"reset_mask": done})``. ``infos[i]`` holds every key the
Gymnasium sync vector env reports for copy ``i`` (the keys whose ``_key`` mask is set),
as Python scalars, the values a single env's ``info`` has. ``seed(s)`` seeds copy ``i``
with ``s + i`` at the next reset, as SB3's ``DummyVecEnv`` of seeded envs. Wrap it in
SB3's ``VecMonitor`` for episode statistics (``agents/train.py`` does).

Multi-agent (parameter sharing): :class:`NativeMultiAgentVecEnv` makes every agent
(active catom) of every copy one row of SB3's batch, the rows SuperSuit makes of the
PettingZoo env (:class:`catomenv.envs.parallel.CatomParallelEnv`, one per copy) but from
the native vector env's batched step (:func:`make_native_multiagent_vec_env`; the
default of ``agents/train.py`` with ``multiagent: true``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv


def make_native_vec_env(env_id: str, n_envs: int, **env_kwargs) -> NativeVecEnv:
    """:class:`NativeVecEnv` over ``gym.make_vec(env_id, n_envs, "vector_entry_point",
    **env_kwargs)``."""
    import gymnasium as gym

    import catomenv  # noqa: F401  (registers the ids)

    venv = gym.make_vec(env_id, num_envs=n_envs, vectorization_mode="vector_entry_point",
                        **env_kwargs)  # fmt: skip
    return NativeVecEnv(venv)


def split_infos(info: dict, n: int) -> list[dict[str, Any]]:
    """Per-copy info dicts of a batched vector-env info (the keys whose ``_key`` mask is
    set for the copy), with the types of a single env's info: a scalar key's numpy values
    as Python scalars, a per-module key ((N, n) array) as the copy's (n,) row, same dtype,
    a nested dict (``info["solver"]``) as the copy's dict."""
    full_keys, full_cols, partial = [], [], []
    for k, v in info.items():
        if k.startswith("_"):
            continue
        m = info.get("_" + k)
        if isinstance(v, dict):  # a nested info (Gymnasium's vector convention): split too
            vals = split_infos(v, n)
        elif isinstance(v, np.ndarray) and v.dtype != object:
            vals = list(v) if v.ndim > 1 else v.tolist()
        else:
            vals = list(v)
        if m is None or m.all():
            full_keys.append(k)
            full_cols.append(vals)
        else:
            partial.append((k, vals, np.flatnonzero(m).tolist()))
    # the keys every copy has in one C-level pass, the others copy by copy
    out = [dict(zip(full_keys, row)) for row in zip(*full_cols)] if full_keys else [
        {} for _ in range(n)]  # fmt: skip
    for k, vals, idx in partial:
        for i in idx:
            out[i][k] = vals[i]
    return out


class _OneVectorEnv:
    """What an SB3 VecEnv asks of its sub-envs, answered by the one native vector env
    ``self.venv`` behind every index (the copies are not separate objects at the analytic
    fidelity)."""

    def close(self) -> None:
        self.venv.close()

    def _targets(self, indices) -> list[int]:
        return list(range(self.num_envs)) if indices is None else (
            [indices] if isinstance(indices, int) else list(indices))  # fmt: skip

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        """The attribute of the native vector env (the same for every index)."""
        if attr_name == "render_mode":
            return [None for _ in self._targets(indices)]
        value = getattr(self.venv.unwrapped, attr_name)
        return [value for _ in self._targets(indices)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        setattr(self.venv.unwrapped, attr_name, value)

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs):
        """Calls the method of the native vector env once; its result for every index."""
        out = getattr(self.venv.unwrapped, method_name)(*method_args, **method_kwargs)
        return [out for _ in self._targets(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False for _ in self._targets(indices)]

    def get_images(self):
        return [None for _ in range(self.num_envs)]


class NativeVecEnv(_OneVectorEnv, VecEnv):
    """SB3 ``VecEnv`` of a Gymnasium native vector env ``venv`` (see module docstring)."""

    def __init__(self, venv):
        self.venv = venv
        self._actions = None
        u = venv.unwrapped
        self.render_mode = None
        super().__init__(venv.num_envs, u.single_observation_space, u.single_action_space)

    def reset(self):
        seeds = None if all(s is None for s in self._seeds) else list(self._seeds)
        obs, info = self.venv.reset(seed=seeds)
        self.reset_infos = split_infos(info, self.num_envs)
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self):
        obs, rew, term, trunc, info = self.venv.step(self._actions)
        done = term | trunc
        infos = split_infos(info, self.num_envs)
        for i, t in enumerate((trunc & ~term).tolist()):  # as DummyVecEnv: every step
            infos[i]["TimeLimit.truncated"] = t
        if done.any():
            idx = np.flatnonzero(done)
            for i in idx.tolist():
                infos[i]["terminal_observation"] = obs[i].copy()
            obs2, rinfo = self.venv.reset(options={"reset_mask": done.copy()})
            obs = np.array(obs)
            obs[idx] = obs2[idx]
            rs = split_infos(rinfo, self.num_envs)
            for i in idx.tolist():
                self.reset_infos[i] = rs[i]
        return obs, rew.astype(np.float32), done, infos


# --- multi-agent: every (copy, agent) one row -------------------------------------------
def make_native_multiagent_vec_env(scene: str, n_envs: int, **env_kwargs
                                   ) -> NativeMultiAgentVecEnv:  # fmt: skip
    """:class:`NativeMultiAgentVecEnv` over the native vector env of ``n_envs`` copies of
    ``scene`` ("square" | "pump" | "primitive"; :func:`catomenv.envs.vector.make_vector`:
    the analytic kernel or the DEM vector env by ``fidelity``) with the kwargs of
    :func:`catomenv.parallel_env` (the Gymnasium env's; a DEM vector env also takes
    ``threads``, the analytic one ``n_chunks``)."""
    from ..envs.vector import make_vector
    from ..validation import check_choice

    check_choice("scene", scene, ("square", "pump", "primitive"))
    return NativeMultiAgentVecEnv(make_vector(scene, n_envs, **env_kwargs))


class NativeMultiAgentVecEnv(_OneVectorEnv, VecEnv):
    """Parameter-shared multi-agent SB3 ``VecEnv`` over a native vector env ``venv`` of N
    copies with n active modules: row ``c * n + i`` is agent ``catom_i`` of copy ``c``.

    Each copy is a :class:`catomenv.envs.parallel.CatomParallelEnv` (the per-copy
    definition), and a row is what SuperSuit's ``pettingzoo_env_to_vec_env_v1`` ->
    ``concat_vec_envs_v1(..., base_class="stable_baselines3")`` makes of it
    (``agents/train.py``'s ``vec_env: supersuit``), stepped without a Python env per copy:

    * observation: the agent's observation by the env's ``observation`` option
      (:func:`catomenv.envs.neighbourhood.agent_observer` of the copies' flat
      observations: ``"global"`` 19 entries, ``"local"`` 39, ``"local_progress"`` 40);
      action ``Box(-1, 1, (2,), float32)`` = its module's (u_tau, u_rec) (rounded to
      float32, as the parallel env does);
    * reward: the copy's reward (float32), the same on its n rows; done: the copy's
      terminated or truncated;
    * info: the copy's step info (the single env's keys and types, one dict per row),
      ``"TimeLimit.truncated"`` (truncated and not terminated) on every row and step, as
      SB3's ``DummyVecEnv``; when the copy's episode ends, ``"terminal_observation"``
      (the row's last local observation) and the copy is reset in the same step (its
      reset observation returned, its reset info in :attr:`reset_infos`, rows as above).

    One difference from the SuperSuit rows (tests/integrations/test_sb3_multiagent.py):
    SuperSuit's ``MarkovVectorEnv`` merges the reset info into the last step's info, so
    its ``info["elongation"]`` at an episode end is the next episode's start; here it is
    the elongation the episode ended at (m), as every SB3 VecEnv has it, and the start is
    in ``reset_infos``. ``seed(s)``: copy ``c`` is seeded ``s + c`` at the next reset (as
    SuperSuit's concatenated copies and SB3's VecEnvs). SB3's ``VecMonitor`` and
    ``VecNormalize`` wrap it as any VecEnv (VecMonitor counts each row's episode: n per
    copy episode, with the shared return).
    """

    def __init__(self, venv):
        from gymnasium import spaces

        from ..envs.neighbourhood import agent_observer, obs_size

        self.venv = venv
        u = venv.unwrapped
        self.n_copies = int(venv.num_envs)
        self.n_agents = int(u.n_active)
        self.possible_agents = [f"catom_{i}" for i in range(self.n_agents)]
        self.render_mode = None
        self._actions = None
        self._seed: int | None = None
        self._observe = agent_observer(u)
        obs_space = spaces.Box(-1.0, 1.0, shape=(obs_size(u.opts.observation),),
                               dtype=np.float32)  # fmt: skip
        act_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        super().__init__(self.n_copies * self.n_agents, obs_space, act_space)

    def _rows(self, obs: np.ndarray) -> np.ndarray:
        return self._observe(obs).reshape(self.num_envs, -1)

    def _row_infos(self, copy_infos: list[dict]) -> list[dict]:
        n = self.n_agents
        return [dict(ci) for ci in copy_infos for _ in range(n)]

    def seed(self, seed: int | None = None) -> list[int | None]:
        """Copy ``c`` is seeded ``seed + c`` at the next :meth:`reset` (None: unseeded);
        returns the seed of every row."""
        self._seed = None if seed is None else int(seed)
        n = self.n_agents
        return [None if seed is None else self._seed + c
                for c in range(self.n_copies) for _ in range(n)]  # fmt: skip

    def reset(self):
        """Reset every copy (seeded per :meth:`seed`; ``set_options({"elongation": x})``
        starts them at x m, one dict for every row)."""
        opts = self._options[0]
        if any(o != opts for o in self._options):
            from ..errors import ConfigError

            raise ConfigError("set_options: every row must get the same reset options (the "
                              "rows of a copy reset together)")  # fmt: skip
        obs, info = self.venv.reset(seed=self._seed, options=opts or None)
        self._seed = None
        self._reset_options()
        self.reset_infos = self._row_infos(split_infos(info, self.n_copies))
        return self._rows(obs)

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self):
        N, n = self.n_copies, self.n_agents
        a = np.asarray(self._actions, dtype=np.float32)
        if a.shape != (self.num_envs, 2):
            from ..errors import ConfigError

            raise ConfigError(f"actions must have shape ({self.num_envs}, 2) (one (u_tau, "
                              f"u_rec) row per copy and agent), got {a.shape}")  # fmt: skip
        a = a.reshape(N, 2 * n)
        obs, rew, term, trunc, info = self.venv.step(a)
        done = term | trunc
        cinfos = split_infos(info, N)
        for ci, t in zip(cinfos, (trunc & ~term).tolist()):
            ci["TimeLimit.truncated"] = t
        infos = self._row_infos(cinfos)
        rows = self._rows(obs)
        if done.any():
            obs2, rinfo = self.venv.reset(options={"reset_mask": done.copy()})
            rows2 = self._rows(obs2)
            rs = split_infos(rinfo, N)
            for c in np.flatnonzero(done).tolist():
                for r in range(c * n, (c + 1) * n):
                    infos[r]["terminal_observation"] = rows[r].copy()
                    self.reset_infos[r] = dict(rs[c])
                rows[c * n : (c + 1) * n] = rows2[c * n : (c + 1) * n]
        return (rows, np.repeat(rew.astype(np.float32), n), np.repeat(done, n), infos)


__all__ = ["NativeVecEnv", "NativeMultiAgentVecEnv", "make_native_vec_env",
           "make_native_multiagent_vec_env", "split_infos"]  # fmt: skip


class ConcatRowsVecEnv(VecEnv):
    """SB3 VecEnv of the rows of several vec envs side by side (e.g. per-catom vec envs of
    several sizes): every step steps all of them, rows in order. All must have the same
    observation shape and action space (any per-catom local mode does, whatever the
    size). ``seed(s)``: sub env ``k`` seeded ``s + 1000 k`` (its copies ``s + 1000 k + c``)."""

    def __init__(self, venvs):
        from ..errors import ConfigError

        self.venvs = list(venvs)
        if not self.venvs:
            raise ConfigError("ConcatRowsVecEnv: venvs must hold at least one vec env")
        sp = self.venvs[0].observation_space
        for v in self.venvs[1:]:
            if v.observation_space.shape != sp.shape:
                raise ConfigError("ConcatRowsVecEnv: per-agent observation shapes differ "
                                  f"({sp.shape} vs {v.observation_space.shape})")  # fmt: skip
        self.counts = [v.num_envs for v in self.venvs]
        self.cuts = np.cumsum(self.counts)[:-1]
        super().__init__(sum(self.counts), sp, self.venvs[0].action_space)

    def reset(self):
        obs = [v.reset() for v in self.venvs]
        self.reset_infos = [i for v in self.venvs for i in v.reset_infos]
        return np.concatenate(obs)

    def seed(self, seed=None):
        return [x for k, v in enumerate(self.venvs)
                for x in v.seed(None if seed is None else seed + 1000 * k)]  # fmt: skip

    def step_async(self, actions):
        for v, a in zip(self.venvs, np.split(np.asarray(actions), self.cuts)):
            v.step_async(a)

    def step_wait(self):
        out = [v.step_wait() for v in self.venvs]
        self.reset_infos = [i for v in self.venvs for i in v.reset_infos]
        return (np.concatenate([o[0] for o in out]), np.concatenate([o[1] for o in out]),
                np.concatenate([o[2] for o in out]), [i for o in out for i in o[3]])

    def close(self):
        for v in self.venvs:
            v.close()

    def _gather(self, vals, indices):
        return vals if indices is None else [vals[i] for i in self._get_indices(indices)]

    def get_attr(self, name, indices=None):
        return self._gather([x for v in self.venvs for x in v.get_attr(name)], indices)

    def set_attr(self, name, value, indices=None):
        for v in self.venvs:
            v.set_attr(name, value)

    def env_method(self, name, *args, indices=None, **kwargs):
        return self._gather([x for v in self.venvs for x in v.env_method(name, *args, **kwargs)],
                            indices)  # fmt: skip

    def env_is_wrapped(self, wrapper_class, indices=None):
        return self._gather([x for v in self.venvs for x in v.env_is_wrapped(wrapper_class)],
                            indices)  # fmt: skip

    def get_images(self):
        return []
