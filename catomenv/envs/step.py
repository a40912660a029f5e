"""The env step, once for every fidelity: action decoding, reward and termination, observation.

Numba functions on one copy (``e``) of a batch of envs; the batched analytic driver
(:mod:`catomenv.envs.batched`) calls them inside its kernel, the DEM fidelities' env path
(:class:`catomenv.envs.core.InterfaceStep`) through :func:`observe_copies` and
:func:`finish_copies` after the backend's step. A batched DEM env calls the same two
functions on all its copies at once. The semantics are documented for users in
:data:`catomenv.envs.core.COMMON_DOC`; the columns are named in :mod:`catomenv.envs.spec`.

State in named groups (shape, unit; ``N`` copies):

* :class:`EnvParams` -- the task and the normalisation, the same for every copy;
* :class:`Counters` -- per-copy episode counters;
* :class:`StepResult` -- per-copy outcome of the last step (reward, episode end);
* :class:`Outcome`, :class:`ModuleView` -- what a backend without a fused kernel reports
  of a step and of its modules (the inputs of :func:`finish_copies`);
* the observation, ``obs`` (N, n_obs) float32, a separate argument (the vector env hands a
  fresh buffer to the caller every step).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from .._numba import INLINE, KERNEL, invalidate_stale_kernels
from ..fidelity import base as B
from .spec import (
    ATTACHMENT,
    CONTACT_FORCE,
    CYCLE_PHASE,
    DEACTIVATED,
    ELONGATION,
    ENGAGED,
    N_MODULE_FEATURES,
    PAYLOAD,
    PHASE,
    RELEASED,
    STALL,
    STUCK,
    TASK_LIFT,
    TIME,
    U_HOLD_BELOW,
    U_RELEASE_BELOW,
    WALL_FORCE,
)

invalidate_stale_kernels()

#: smallest wall increment (m) in the energy reward's denominator (a dynamic step that
#: did not move the wall)
DH_FLOOR = 1e-300


class EnvParams(NamedTuple):
    """Task and normalisation of one env (every copy), SI."""

    task: int  # TASK_PUSH | TASK_LIFT
    dH: float  # m, wall increment of a quasi-static step
    payload: float  # N, lift task
    w_energy: float  # -, weight of the energy cost
    max_steps: int  # steps before truncation
    stall_limit: int  # consecutive stalled steps before termination
    n_active: int  # active modules
    tau: float  # N m, torque of u_tau = 1
    unit: float  # N, reward unit n_active tau / r
    stroke: float  # m, elongation at full extension
    cycle: float  # m, elongation of one cycle (2r)
    phase_scale: float  # rad
    attachment_scale: float  # -
    force_scale: float  # N, one module's force scale


def env_params(opts, backend) -> EnvParams:
    """:class:`EnvParams` of resolved :class:`~catomenv.envs.spec.EnvOptions` on a backend."""
    b = backend
    return EnvParams(opts.task_code, opts.dH, opts.payload, opts.w_energy, opts.max_steps,
                     opts.stall_limit, b.n_active, b.tau, b.n_active * b.tau / b.r,
                     b.stroke, b.cycle, b.phase_scale, b.attachment_scale,
                     b.force_scale)  # fmt: skip


class Counters(NamedTuple):
    """Per-copy episode counters."""

    t: np.ndarray  # (N,) int64, steps since reset
    stall: np.ndarray  # (N,) int64, consecutive stalled (lift) / disengaged (push) steps


class StepResult(NamedTuple):
    """Per-copy outcome of the last step."""

    rew: np.ndarray  # (N,) reward = rforce + renergy
    rforce: np.ndarray  # (N,) force term, units of unit
    renergy: np.ndarray  # (N,) energy term (<= 0)
    force: np.ndarray  # (N,) N, wall force at the end of the step
    work: np.ndarray  # (N,) J, torque work of the step
    moved: np.ndarray  # (N,) bool, the wall advanced
    term: np.ndarray  # (N,) bool, terminated
    trunc: np.ndarray  # (N,) bool, truncated


def new_counters(n_envs: int) -> Counters:
    return Counters(np.zeros(n_envs, np.int64), np.zeros(n_envs, np.int64))


def new_result(n_envs: int) -> StepResult:
    f, b = (lambda: np.zeros(n_envs)), (lambda: np.zeros(n_envs, np.bool_))
    return StepResult(f(), f(), f(), f(), f(), b(), b(), b())


# --- actions -----------------------------------------------------------------------------
@njit(**INLINE)
def decode_module(u_tau, u_rec, tau):
    """(torque N m, reconnection mode int8) of one module's (u_tau, u_rec) (spec.U_*)."""
    if u_tau > 1.0:
        u_tau = 1.0
    elif u_tau < -1.0:
        u_tau = -1.0
    if u_rec < U_RELEASE_BELOW:
        mode = B.RECONNECT_RELEASE
    elif u_rec < U_HOLD_BELOW:
        mode = B.RECONNECT_HOLD
    else:
        mode = B.RECONNECT_INDEX_RULE
    return u_tau * tau, mode


@njit(**INLINE)
def decode_actions(act, tau, torque, mode):
    """Flat action row (2n,), interleaved (u_tau, u_rec) per module -> torque, mode (n,)."""
    for i in range(torque.shape[0]):
        torque[i], mode[i] = decode_module(act[2 * i], act[2 * i + 1], tau)


@njit(**KERNEL)
def decode_batch(actions, tau, torque, mode):
    """:func:`decode_actions` of every row of actions (N, 2n) into torque, mode (N, n)."""
    for e in range(actions.shape[0]):
        decode_actions(actions[e], tau, torque[e], mode[e])


# --- observation -------------------------------------------------------------------------
@njit(**INLINE)
def _clip1(x):
    if x > 1.0:
        return 1.0
    if x < -1.0:
        return -1.0
    return x


@njit(**INLINE)
def write_module_obs(row, i, phase, attachment, force, status, ep):
    """Module row i of the observation from its phase (rad), attachment (count), contact
    force (N) and status (spec.MODULE_FEATURES)."""
    j = N_MODULE_FEATURES * i
    if status == B.STATUS_DEACTIVATED:
        for q in range(N_MODULE_FEATURES):
            row[j + q] = 0.0
        row[j + DEACTIVATED] = 1.0
        return
    row[j + PHASE] = _clip1(phase / ep.phase_scale)
    a = attachment / ep.attachment_scale
    row[j + ATTACHMENT] = 0.0 if a < 0.0 else (1.0 if a > 1.0 else a)
    row[j + CONTACT_FORCE] = _clip1(force / ep.force_scale)
    row[j + ENGAGED] = 1.0 if status == B.STATUS_ENGAGED else 0.0
    row[j + STUCK] = 1.0 if status == B.STATUS_STUCK else 0.0
    row[j + RELEASED] = 1.0 if status == B.STATUS_RELEASED else 0.0
    row[j + DEACTIVATED] = 0.0


@njit(**INLINE)
def write_global_obs(row, H, F, t, stall, ep):
    """The globals of the observation (spec.GLOBAL_FEATURES) at elongation H (m), wall
    force F (N), step t and stall counter."""
    j = N_MODULE_FEATURES * ep.n_active
    row[j + ELONGATION] = min(max(H / ep.stroke, 0.0), 1.0)
    row[j + CYCLE_PHASE] = (H - math.floor(H / ep.cycle) * ep.cycle) / ep.cycle
    row[j + WALL_FORCE] = _clip1(F / (ep.n_active * ep.force_scale))
    row[j + TIME] = min(t / ep.max_steps, 1.0)
    row[j + PAYLOAD] = (
        _clip1(ep.payload / (ep.n_active * ep.force_scale)) if ep.task == TASK_LIFT else 0.0
    )
    row[j + STALL] = min(stall / ep.stall_limit, 1.0)


# --- reward and termination ----------------------------------------------------------------
@njit(**INLINE)
def end_step(e, F, W, dH, moved, n_engaged, all_deactivated, H, ep, cnt, res):
    """Counters, reward terms and episode end of copy e after a step (COMMON_DOC).

    F: wall force (N) at the end of the step, W: torque work (J), dH: the step's wall
    increment (m), moved: the wall advanced, n_engaged: engaged modules, H: elongation (m).
    """
    cnt.t[e] += 1
    if ep.task == TASK_LIFT:
        cnt.stall[e] = 0 if moved else cnt.stall[e] + 1
        rf = ep.payload / ep.unit if moved else 0.0
    else:
        cnt.stall[e] = 0 if n_engaged > 0 else cnt.stall[e] + 1
        rf = F / ep.unit
    re = -ep.w_energy * W / (ep.unit * max(dH, DH_FLOOR))
    res.rforce[e] = rf
    res.renergy[e] = re
    res.rew[e] = rf + re
    res.force[e] = F
    res.work[e] = W
    res.moved[e] = moved
    done = all_deactivated or H >= ep.stroke * (1.0 - 1e-12) or cnt.stall[e] >= ep.stall_limit
    res.term[e] = done
    res.trunc[e] = (not done) and cnt.t[e] >= ep.max_steps


@njit(**INLINE)
def count_status(status):
    """(engaged modules, every module deactivated) of one copy's status row."""
    n_eng = 0
    dead = True
    for i in range(status.shape[0]):
        n_eng += status[i] == B.STATUS_ENGAGED
        dead = dead and status[i] == B.STATUS_DEACTIVATED
    return n_eng, dead


# --- batched entry points for backends without a fused kernel (the DEM fidelities) ---------
class ModuleView(NamedTuple):
    """What a backend reports of each module (``ActuatorBackend.module_state`` keys), for
    N copies of n modules."""

    phase: np.ndarray  # (N, n) rad, rolling angle
    attachment: np.ndarray  # (N, n) int64, reattachments made (-1: no partner)
    contact_force: np.ndarray  # (N, n) N, force on what the module pushes
    status: np.ndarray  # (N, n) int8, STATUS_*


class Outcome(NamedTuple):
    """What a backend reports of a step, for N copies."""

    force: np.ndarray  # (N,) N, wall force at the end of the step
    work: np.ndarray  # (N,) J, torque work of the step
    dH: np.ndarray  # (N,) m, wall increment of the step (for the energy reward)
    moved: np.ndarray  # (N,) bool, the wall advanced
    H: np.ndarray  # (N,) m, elongation at the end of the step


def new_module_view(n_envs: int, n: int) -> ModuleView:
    return ModuleView(np.zeros((n_envs, n)), np.zeros((n_envs, n), np.int64),
                      np.zeros((n_envs, n)), np.zeros((n_envs, n), np.int8))  # fmt: skip


def new_outcome(n_envs: int) -> Outcome:
    f = lambda: np.zeros(n_envs)
    return Outcome(f(), f(), f(), np.zeros(n_envs, np.bool_), f())


@njit(**INLINE)
def write_modules(e, mv, ep, obs):
    """Every module row of copy e's observation from the module view."""
    for i in range(mv.status.shape[1]):
        write_module_obs(obs[e], i, mv.phase[e, i], mv.attachment[e, i],
                         mv.contact_force[e, i], mv.status[e, i], ep)  # fmt: skip


@njit(**KERNEL)
def observe_copies(mask, H, mv, ep, cnt, obs):
    """Reset the counters of every copy e with mask[e] and write its first observation
    from its module view at elongation H[e] (m)."""
    for e in range(H.shape[0]):
        if mask[e]:
            cnt.t[e] = 0
            cnt.stall[e] = 0
            write_modules(e, mv, ep, obs)
            write_global_obs(obs[e], H[e], 0.0, 0, 0, ep)


@njit(**KERNEL)
def finish_copies(mask, out, mv, ep, cnt, res, obs):
    """End the step of every copy e with mask[e] from the backend's :class:`Outcome` and
    :class:`ModuleView`: :func:`end_step` (reward, counters, episode end) and the
    observation."""
    for e in range(out.H.shape[0]):
        if mask[e]:
            n_eng, dead = count_status(mv.status[e])
            end_step(e, out.force[e], out.work[e], out.dH[e], out.moved[e], n_eng, dead,
                     out.H[e], ep, cnt, res)  # fmt: skip
            write_modules(e, mv, ep, obs)
            write_global_obs(obs[e], out.H[e], out.force[e], cnt.t[e], cnt.stall[e], ep)
