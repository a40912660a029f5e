"""PettingZoo ``ParallelEnv``: one permanent agent per active catom, shared reward.

``catomenv.parallel_env(scene="square" | "pump" | "primitive", **kwargs)`` takes the same
kwargs as the Gymnasium envs (``action_format`` must stay "box").

* Agents ``"catom_0" .. "catom_{n-1}"`` in the backend's module order; all present from
  reset to the end of the episode, then removed together (they never come back before the
  next reset). A deactivated module's agent stays and its action is a no-op.
* Action of each agent: ``Box(-1, 1, (2,), float32)`` = (u_tau, u_rec) of its module,
  decoded as in the Gymnasium env (``(0, 0)`` is the paper's rule; an agent missing from
  the actions dict follows it).
* Local observation (``observation="global"``, default): ``Box(-1, 1, (N_LOCAL,),
  float32)`` = the agent's module features, the globals (:mod:`catomenv.envs.spec`: 10
  and 8, N_LOCAL = 19), and its position in the module order ``i / max(n - 1, 1)`` (so
  that a parameter-shared policy can tell modules apart). ``observation="local"``:
  ``Box(-1, 1, (39,), float32)``, the module's and its neighbours' features, no index
  (size-independent; :mod:`catomenv.envs.neighbourhood`); ``"local_progress"``: the same
  and the stroke's progress, ``Box(-1, 1, (40,), float32)``.
* ``step()`` after the episode ended raises :class:`catomenv.errors.ResetNeeded`.
* Reward: the env's reward, shared by every agent; ``infos[agent]`` carries the env's info.
"""

from __future__ import annotations

import functools
import warnings

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from ..errors import ConfigError, InvalidActionError, ResetNeeded
from .core import RESET_OPTIONS, CatomEnv
from .spec import N_GLOBAL_FEATURES, N_MODULE_FEATURES, batch_observations

N_LOCAL = N_MODULE_FEATURES + N_GLOBAL_FEATURES + 1


def local_observations(obs: np.ndarray, n: int) -> np.ndarray:
    """The (n, N_LOCAL) float32 local observations of the n agents from the Gymnasium
    env's flat observation ``obs``: per agent its module row, the globals and its position
    ``i / max(n - 1, 1)`` (what :meth:`CatomParallelEnv.step` hands each agent; a
    parameter-shared policy run on the Gymnasium env sees exactly this)."""
    obs = np.asarray(obs)
    if obs.shape != (N_MODULE_FEATURES * n + N_GLOBAL_FEATURES,):
        raise ConfigError(
            f"obs must have shape ({N_MODULE_FEATURES * n + N_GLOBAL_FEATURES},) for n = {n} "
            f"modules, got {obs.shape}"
        )
    return local_observations_batch(obs[None], n)[0]


def local_observations_batch(obs: np.ndarray, n: int) -> np.ndarray:
    """:func:`local_observations` of every copy of a vector env at once: ``obs`` (N,
    n_obs) -> (N, n, N_LOCAL) float32, ``out[c, i]`` the local observation of agent ``i``
    of copy ``c`` (the rows :class:`catomenv.integrations.sb3.NativeMultiAgentVecEnv`
    hands SB3, ``out.reshape(N * n, N_LOCAL)``)."""
    obs = batch_observations(obs, n)
    N = obs.shape[0]
    out = np.empty((N, n, N_LOCAL), dtype=np.float32)
    out[:, :, :N_MODULE_FEATURES] = obs[:, : N_MODULE_FEATURES * n].reshape(
        N, n, N_MODULE_FEATURES
    )
    out[:, :, N_MODULE_FEATURES:-1] = obs[:, None, N_MODULE_FEATURES * n :]
    out[:, :, -1] = np.arange(n) / max(n - 1, 1)
    return out


def _env_class(scene: str) -> type[CatomEnv]:
    from .primitive import PrimitiveMIEnv
    from .pump import PumpActuatorEnv
    from .square import SquareActuatorEnv

    classes = {"square": SquareActuatorEnv, "pump": PumpActuatorEnv, "primitive": PrimitiveMIEnv}
    if scene not in classes:
        raise ConfigError(f"scene = {scene!r} is not allowed; choose one of {list(classes)}")
    return classes[scene]


class CatomParallelEnv(ParallelEnv):
    """Multi-agent view of one actuator env (see module docstring)."""

    metadata = {
        "name": "catomenv_parallel_v1",
        "render_modes": ["rgb_array"],
        "is_parallelizable": True,
    }

    def __init__(self, scene: str = "square", render_mode: str | None = None, **kwargs):
        if kwargs.get("action_format", "box") != "box":
            raise ConfigError("parallel_env needs action_format='box'")
        self.env = _env_class(scene)(render_mode=render_mode, **kwargs)
        self.render_mode = render_mode
        n = self.env.n_active
        self.possible_agents = [f"catom_{i}" for i in range(n)]
        self.agents: list[str] = []
        from .neighbourhood import agent_observer, obs_size

        self._observe = agent_observer(self.env)
        self._obs_space = spaces.Box(-1.0, 1.0, shape=(obs_size(self.env.opts.observation),),
                                     dtype=np.float32)  # fmt: skip
        self._act_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self._action = np.zeros(2 * n, dtype=np.float32)
        self._last_obs = np.zeros(self.env.observation_space.shape, dtype=np.float32)

    @functools.cache  # noqa: B019 - same space object on every call
    def observation_space(self, agent):
        return self._obs_space

    @functools.cache  # noqa: B019
    def action_space(self, agent):
        return self._act_space

    def _split(self, obs: np.ndarray) -> dict:
        local = self._observe(np.asarray(obs)[None])[0]
        return {a: local[i] for i, a in enumerate(self.possible_agents)}

    def reset(self, seed: int | None = None, options: dict | None = None):
        """Start an episode; ``options`` as the Gymnasium env's (``{"elongation": m}``).
        Other keys are ignored with a warning (PettingZoo's API test passes arbitrary ones;
        the Gymnasium env refuses them)."""
        if options:
            extra = sorted(set(options) - set(RESET_OPTIONS))
            if extra:
                warnings.warn(f"reset options {extra} ignored; known: {list(RESET_OPTIONS)}",
                              stacklevel=2)  # fmt: skip
                options = {k: v for k, v in options.items() if k in RESET_OPTIONS}
        obs, info = self.env.reset(seed=seed, options=options)
        self._last_obs = obs
        self.agents = list(self.possible_agents)
        return self._split(obs), {a: dict(info) for a in self.agents}

    def step(self, actions: dict):
        if not self.agents:
            raise ResetNeeded("step() called after the episode ended; call reset()")
        if not isinstance(actions, dict):
            raise InvalidActionError(
                f"actions must be a dict {{agent: (2,) array}}, got {type(actions)}"
            )
        unknown = sorted(set(actions) - set(self.possible_agents))
        if unknown:
            raise InvalidActionError(
                f"unknown agent(s) {unknown}; agents are catom_0 .. catom_{self.env.n_active - 1}"
            )
        self._action[:] = 0.0
        for i, a in enumerate(self.possible_agents):
            if a in actions:
                try:
                    u = np.asarray(actions[a], dtype=np.float64)
                except (TypeError, ValueError):
                    raise InvalidActionError(
                        f"action of {a} must be numeric, got {actions[a]!r}"
                    ) from None
                if u.shape != (2,):
                    raise InvalidActionError(f"action of {a} must have shape (2,), got {u.shape}")
                if not np.all(np.isfinite(u)):
                    raise InvalidActionError(
                        f"action of {a} contains NaN or inf; allowed: finite values in [-1, 1]"
                    )
                self._action[2 * i : 2 * i + 2] = u
        obs, rew, term, trunc, info = self.env.step(self._action)
        self._last_obs = obs
        agents = self.agents
        observations = self._split(obs)
        rewards = {a: rew for a in agents}
        terminations = {a: term for a in agents}
        truncations = {a: trunc for a in agents}
        infos = {a: dict(info) for a in agents}
        if term or trunc:
            self.agents = []
        return observations, rewards, terminations, truncations, infos

    def render(self):
        return self.env.render()

    def close(self):
        self.env.close()

    def state(self) -> np.ndarray:
        """The full Gymnasium observation of the scene (for centralised critics)."""
        return self._last_obs.copy()


def parallel_env(scene: str = "square", **kwargs) -> CatomParallelEnv:
    """``ParallelEnv`` of ``scene`` with the Gymnasium env's kwargs (see module docstring)."""
    return CatomParallelEnv(scene=scene, **kwargs)
