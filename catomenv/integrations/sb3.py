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
    set for the copy; numpy scalars as Python scalars)."""
    out: list[dict[str, Any]] = [{} for _ in range(n)]
    for k, v in info.items():
        if k.startswith("_"):
            continue
        m = info.get("_" + k)
        vals = v.tolist() if isinstance(v, np.ndarray) and v.dtype != object else list(v)
        if m is None:
            for i in range(n):
                out[i][k] = vals[i]
        else:
            for i in np.flatnonzero(m).tolist():
                out[i][k] = vals[i]
    return out


class NativeVecEnv(VecEnv):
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

    def close(self) -> None:
        self.venv.close()

    # -- attribute access (the copies are not separate objects at the analytic fidelity)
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


__all__ = ["NativeVecEnv", "make_native_vec_env", "split_infos"]
