"""Per-catom observations of the multi-agent views: ``observation="global"``, ``"local"``
or ``"local_progress"``.

Both are rows of the Gymnasium env's flat observation rearranged per agent (module ``i``
in the backend's order), so every fidelity gives them; the multi-agent views
(:class:`catomenv.envs.parallel.CatomParallelEnv`,
:class:`catomenv.integrations.sb3.NativeMultiAgentVecEnv`) and
:class:`agents.policies.SharedSchedule` call :func:`agent_observer`.

``"global"`` (default, :data:`GLOBAL_LAYOUT`, 19 entries): the module's row of the flat
observation, the globals and its position ``i / max(n - 1, 1)``
(:func:`catomenv.envs.parallel.local_observations_batch`). Not size-independent: the
position, the pump's contact-force scale ``4 max(1, Nz/2) tau/r`` and ``time`` (``step /
max_steps``, the square's stroke grows with Nz) change meaning with the size.

``"local"`` (:data:`LOCAL_LAYOUT`, :data:`N_LOCAL_NB` = 39 entries): what the module and
its neighbours in the structure know, no global index, every force in units of one
module (size-independent):

* three blocks of :data:`BLOCK_FEATURES` (11): the module's own, the neighbour "below"
  and the neighbour "above" (pump: modules i - 1 and i + 1 of the column, index 0 the
  bottom; square: the modules at the same place of the previous and next row of active
  modules, i -+ 2 Nx (Nx + 1), the next modules along its rolling line; primitive: none);
  a missing neighbour's block is 0 and its ``present`` flag (after the block) 0; a block's
  ``force_gain`` is the module's contact force minus the one it receives from its own
  neighbour below (a contact it senses itself), so the entries of module j depend on
  modules j - 2 .. j + 1 of the pump (j -+ 2 rows of the square) and on no other;
* ``wall_contact`` (1 if the module touches the moving wall: the pump's top module, the
  square's last row of active modules), ``wall_force`` (the wall force per module,
  ``tanh(F / (n tau / r))``, only where ``wall_contact``, else 0; a module next to one that
  touches the wall reads it in that neighbour's block: received through its neighbours),
  ``cycle_phase`` and ``payload`` (the globals of :data:`catomenv.envs.spec.GLOBAL_FEATURES`:
  the wall's position within the cycle and the task's payload per module).

:data:`LOCAL_FEATURE_DOC` says per entry what a real catom needs to sense or communicate.

``"local_progress"`` (:data:`LOCAL_PROGRESS_LAYOUT`, :data:`N_LOCAL_PROGRESS` = 40
entries): the ``"local"`` layout, unchanged, followed by one entry, ``elongation`` (Delta
H / stroke in [0, 1], the global of the same name): the progress of the stroke, which the
wall (or a step counter) broadcasts; size-independent in the pump (stroke 2 r n_cycles,
whatever Nz); the square's stroke grows with its size, so there it is the fraction of a
longer stroke. ``"local"`` models keep their 39 entries (:func:`check_layout` refuses a
model in a mode of another length, naming the mode it was trained with).
"""

from __future__ import annotations

import numpy as np

from ..errors import ConfigError
from .spec import (
    CONTACT_FORCE,
    CYCLE_PHASE,
    ELONGATION,
    MODULE_FEATURES,
    N_MODULE_FEATURES,
    PAYLOAD,
    WALL_FORCE,
    batch_observations,
)

OBSERVATIONS = ("global", "local", "local_progress")

#: the per-module block of the local observation: the module row with the contact force
#: in units of one module, and the force the module adds to what it receives
BLOCK_FEATURES = MODULE_FEATURES + ("force_gain",)
N_BLOCK = len(BLOCK_FEATURES)
#: entries after the three blocks (and the two presence flags)
TAIL_FEATURES = ("wall_contact", "wall_force", "cycle_phase", "payload")
N_LOCAL_NB = 3 * N_BLOCK + 2 + len(TAIL_FEATURES)

#: sensing / communication each local entry needs on a real catom
SENSING = {
    "phase": "own rolling angle: a joint encoder or the angle between its bonded neighbours",
    "attachment": "own count of reattachments (a counter in the module)",
    "contact_force": "force sensor at its pushing contact, tanh(F / (f1 tau / r)), f1 the "
    "module force unit (pump 4, square 8)",
    "engaged": "own bond and contact state (bond actuator state + contact sensor)",
    "stuck": "own state: holding past its reattachment point",
    "released": "own bond state",
    "deactivated": "own state: end of its path",
    "idle": "own state: bonded but not pressing (contact sensor)",
    "touching": "contact sensor",
    "sliding": "tangential / normal force at the contact (a 2-axis force sensor)",
    "force_gain": "force on its pushing contact minus the force it receives from the "
    "neighbour below (two contact sensors; square: difference to the module below in its "
    "line, communicated), in f1 tau / r, clipped to [-1, 1]",
}
LOCAL_FEATURE_DOC = {
    **{f"self.{k}": v for k, v in SENSING.items()},
    **{f"below.{k}": "the neighbour below's own value, one message per step"
       for k in BLOCK_FEATURES},  # fmt: skip
    "below.present": "1 if there is a neighbour below (bond / contact sensor)",
    **{f"above.{k}": "the neighbour above's own value, one message per step"
       for k in BLOCK_FEATURES},  # fmt: skip
    "above.present": "1 if there is a neighbour above",
    "wall_contact": "1 if it touches the moving wall (a contact sensor on that side)",
    "wall_force": "tanh(wall force per module / (tau / r)) where it touches the wall: its "
    "own contact force with the wall divided by n (n broadcast once at deployment)",
    "cycle_phase": "(Delta H mod 2r) / 2r: a step counter modulo the steps per cycle (the "
    "wall moves dH per step), or broadcast by the wall",
    "payload": "tanh(P / (n tau / r)) for lift: the task's payload per module, broadcast "
    "once at deployment; 0 for push",
}
assert len(LOCAL_FEATURE_DOC) == N_LOCAL_NB
LOCAL_LAYOUT = tuple(LOCAL_FEATURE_DOC)
#: entries ``"local_progress"`` appends to the local layout
PROGRESS_FEATURE_DOC = {
    "elongation": "Delta H / stroke in [0, 1]: the progress of the stroke, broadcast by the "
    "wall (its displacement over the stroke) or a step counter (steps x dH / stroke, the "
    "stroke known at deployment)",
}
LOCAL_PROGRESS_LAYOUT = LOCAL_LAYOUT + tuple(PROGRESS_FEATURE_DOC)
N_LOCAL_PROGRESS = len(LOCAL_PROGRESS_LAYOUT)
#: entries after the three blocks and the two presence flags, by local mode
N_TAIL = {"local": len(TAIL_FEATURES), "local_progress": len(TAIL_FEATURES) + 1}
GLOBAL_LAYOUT = tuple(f"self.{k}" for k in MODULE_FEATURES) + tuple(
    f"global.{k}" for k in ("elongation", "cycle_phase", "wall_force", "time", "payload",
                            "stall", "jammed", "wedged")) + ("position",)  # fmt: skip

#: one module's force unit (tau / r) of each scene for the local contact force
MODULE_FORCE_UNIT = {"pump": 4.0, "square": 8.0, "primitive": 8.0}


def layout(observation: str) -> tuple[str, ...]:
    """Entry names of one agent's observation in mode ``observation``."""
    if observation not in OBSERVATIONS:
        raise ConfigError(f"observation = {observation!r} is not allowed; choose one of "
                          f"{list(OBSERVATIONS)}")  # fmt: skip
    return {"local": LOCAL_LAYOUT, "local_progress": LOCAL_PROGRESS_LAYOUT,
            "global": GLOBAL_LAYOUT}[observation]


def obs_size(observation: str) -> int:
    """Length of one agent's observation in mode ``observation``."""
    return len(layout(observation))


def neighbours(scene: str, scene_params: dict, n: int) -> tuple[np.ndarray, np.ndarray,
                                                                 np.ndarray]:  # fmt: skip
    """(below, above, wall_contact) of the n modules of ``scene``: neighbour indices
    (int64, -1: none) and the (n,) bool modules touching the moving wall."""
    i = np.arange(n)
    if scene == "pump":
        below, above = i - 1, np.where(i + 1 < n, i + 1, -1)
        wall = i == n - 1
    elif scene == "square":
        nx = 2 * scene_params["Nx"] * (scene_params["Nx"] + 1)
        below = np.where(i - nx >= 0, i - nx, -1)
        above = np.where(i + nx < n, i + nx, -1)
        wall = i >= n - nx
    else:
        below, above, wall = np.full(n, -1), np.full(n, -1), np.ones(n, dtype=np.bool_)
    return below.astype(np.int64), above.astype(np.int64), wall


class LocalView:
    """The ``"local"`` observation of the n modules of one scene (see module docstring):
    :meth:`__call__` maps flat observations (N, n_obs) to (N, n, N_LOCAL_NB) float32;
    with ``progress=True`` the ``"local_progress"`` one, (N, n, N_LOCAL_PROGRESS)."""

    def __init__(self, scene: str, scene_params: dict, n: int, force_scale: float,
                 tau: float, r: float, progress: bool = False):  # fmt: skip
        self.n, self.progress = n, bool(progress)
        self.below, self.above, self.wall = neighbours(scene, scene_params, n)
        # flat contact force x to_unit = F in module units (F = x force_scale)
        self.to_unit = force_scale / (MODULE_FORCE_UNIT.get(scene, 8.0) * tau / r)
        self._b = np.where(self.below >= 0, self.below, n)  # n: the zero row
        self._a = np.where(self.above >= 0, self.above, n)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        n = self.n
        obs = batch_observations(obs, n)
        N = obs.shape[0]
        blk = np.zeros((N, n + 1, N_BLOCK), dtype=np.float32)  # row n: a missing module
        rows = obs[:, : N_MODULE_FEATURES * n].reshape(N, n, N_MODULE_FEATURES)
        blk[:, :n, :N_MODULE_FEATURES] = rows
        F = rows[:, :, CONTACT_FORCE].astype(np.float64) * self.to_unit
        blk[:, :n, CONTACT_FORCE] = np.tanh(F)
        Fb = np.concatenate([F, np.zeros((N, 1))], axis=1)[:, self._b]
        blk[:, :n, -1] = np.clip(F - Fb, -1.0, 1.0)
        out = np.empty((N, n, N_LOCAL_PROGRESS if self.progress else N_LOCAL_NB),
                       dtype=np.float32)  # fmt: skip
        k = N_BLOCK
        out[:, :, :k] = blk[:, :n]
        out[:, :, k : 2 * k] = blk[:, self._b]
        out[:, :, 2 * k] = self.below >= 0
        out[:, :, 2 * k + 1 : 3 * k + 1] = blk[:, self._a]
        out[:, :, 3 * k + 1] = self.above >= 0
        g = obs[:, N_MODULE_FEATURES * n :]
        t = 3 * k + 2
        out[:, :, t] = self.wall
        out[:, :, t + 1] = np.where(self.wall[None, :], g[:, WALL_FORCE, None], 0.0)
        out[:, :, t + 2] = g[:, CYCLE_PHASE, None]
        out[:, :, t + 3] = g[:, PAYLOAD, None]
        if self.progress:
            out[:, :, t + 4] = g[:, ELONGATION, None]
        return out


def agent_observer(env):
    """The per-agent observation map of an env (a :class:`~catomenv.envs.core.CatomEnv`,
    a native vector env or a DEM vector env, wrapped or not): a callable flat (N, n_obs)
    -> (N, n, d), by the env's ``observation`` option."""
    from .parallel import local_observations_batch

    u = getattr(env, "unwrapped", env)
    mode = u.opts.observation
    n = int(u.n_active)
    if mode == "global":
        return lambda obs: local_observations_batch(obs, n)
    b = getattr(u, "backend", None)
    if b is None:  # a DEM vector env: its template copy's backend
        b = u._template.backend
    return LocalView(b.scene_name, b.scene_params, n, b.force_scale, b.tau, b.r,
                     progress=mode == "local_progress")


def check_layout(model_obs_shape, observation: str, what: str = "the model") -> None:
    """ConfigError if a policy's per-agent observation shape does not match mode
    ``observation`` (a policy loaded for the wrong observation layout)."""
    want = obs_size(observation)
    got = tuple(model_obs_shape)
    if got != (want,):
        other = [m for m in OBSERVATIONS if (obs_size(m),) == got]
        hint = (f"; it was trained with observation={other[0]!r}: make the env with it"
                if other else "")  # fmt: skip
        raise ConfigError(f"{what} expects per-agent observations of shape {got}, but the "
                          f"env's observation={observation!r} gives ({want},){hint}")


__all__ = ["OBSERVATIONS", "BLOCK_FEATURES", "N_LOCAL_NB", "LOCAL_FEATURE_DOC",
           "LOCAL_LAYOUT", "PROGRESS_FEATURE_DOC", "LOCAL_PROGRESS_LAYOUT",
           "N_LOCAL_PROGRESS", "N_TAIL", "GLOBAL_LAYOUT", "layout", "obs_size", "neighbours",
           "LocalView", "agent_observer", "check_layout"]  # fmt: skip
