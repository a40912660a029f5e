"""Baseline policies with SB3's interface ``predict(obs, deterministic=True) -> (action, state)``.

So one evaluation loop (``agents/evaluate.py``) runs all of them and trained SB3 models.
All work on the flat Box observation / action of the Gymnasium envs (single or batched:
an obs of shape ``(n_obs,)`` gives an action ``(2 n,)``, an obs ``(k, n_obs)`` gives
``(k, 2 n)``); the number of active modules is read from the obs length
(``n_obs = N_MOD n + N_GLOB``, the columns of :mod:`catomenv.envs.spec`).

* :class:`FixedSchedule`: the paper's schedule (Sec. 3.2-3.3): every active module at
  +tau in its rolling direction, highest-index reconnection (the all-zeros action).
* :class:`RandomPolicy`: uniform actions in [-1, 1] from its own seeded generator.
* :class:`CallableSchedule`: your own hand-coded schedule as a Python callable
  ``fn(modules, globals) -> (u_tau, u_rec)`` where ``modules`` is the (n, N_MOD) feature
  table and ``globals`` the N_GLOB globals (both documented in catomenv.envs.spec), and
  ``u_tau``, ``u_rec`` are arrays (n,) or scalars in [-1, 1] in the action encoding
  (:data:`catomenv.envs.spec.ACTION_DOC`: 0, 0 is the paper's rule).
* :class:`RuleSchedule`: a schedule of per-module rules (torque and reconnection by phase
  and status), usually loaded from YAML with :func:`load_schedule`. Format::

      name: my-schedule
      rules:                    # first matching rule wins, per module
        - when:                 # all conditions optional
            status: [engaged]   # any of engaged, stuck, released, deactivated, idle
            phase: [0.8, 1.0]   # normalised phase interval [lo, hi)
            attachment: [0, 1]  # normalised attachment interval [lo, hi]
            cycle_phase: [0, 1] # global (dH mod 2r)/2r interval [lo, hi)
          torque: 0.0           # tau_i / tau in [-1, 1] (1: the paper's +tau)
          reconnect: index      # index | hold | release
        - torque: 1.0           # a rule without 'when' matches everything
          reconnect: index

  A module no rule matches gets no torque and holds. ``torque`` is the physical torque
  fraction, not the action's u_tau (the rules are converted with
  :func:`catomenv.envs.spec.u_of_torque`).

  ``configs/schedules/paper_positive_work.yaml`` ships a variant of the paper's rule for
  mechanism M-I (the square actuator and the M-I primitive): no torque close to the
  alignment point, where a module's local efficiency f_I(h, mu) / f_I(h, 0) is low, so the
  torque acts only where it does net positive work for the design energy weight
  :data:`POSITIVE_WORK_W_ENERGY` (the one place it is stated; the file's comment derives
  it). **It is a schedule for mechanism M-I in the rigid model only**: the pump's phase is
  another angle (there it is worse than the fixed schedule), and in the DEM square the
  modules do not reach that phase under load, so it never fires there.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .envs import spec
from .envs.spec import u_of_torque
from .errors import ConfigError
from .validation import check_keys, check_real

N_MOD = spec.N_MODULE_FEATURES
N_GLOB = spec.N_GLOBAL_FEATURES
STATUS_NAMES = {k: spec.MODULE_FEATURES.index(k) for k in ("engaged", "stuck", "released",
                                                           "deactivated")}  # fmt: skip
STATUS_NAMES["idle"] = spec.MODULE_FEATURES.index("idle")
#: u_rec of each reconnection name (spec.ACTION_DOC)
RECONNECT_U = {"index": spec.RECONNECT_TO_U[0], "hold": spec.RECONNECT_TO_U[1],
               "release": spec.RECONNECT_TO_U[2]}  # fmt: skip
#: the design energy weight of configs/schedules/paper_positive_work.yaml: a module's torque
#: pays off (force reward above w_energy times its work, per unit elongation) where the
#: local efficiency f_I(h, mu) / f_I(h, 0) of M-I exceeds w_energy; at mu = 0.1 it falls
#: to 0.735 at the schedule's threshold (normalised phase 0.75)
POSITIVE_WORK_W_ENERGY = 0.75


def _n_active(n_obs: int) -> int:
    n, rem = divmod(n_obs - N_GLOB, N_MOD)
    if rem or n < 1:
        raise ConfigError(
            f"observation length {n_obs} is not {N_MOD} n + {N_GLOB} for any n >= 1"
        )
    return n


class Policy:
    """Base: ``predict`` maps one obs (n_obs,) or a batch (k, n_obs) to actions."""

    name = "policy"

    def act(self, obs: np.ndarray) -> np.ndarray:  # one obs -> (2n,)
        raise NotImplementedError

    def predict(self, obs, state=None, episode_start=None, deterministic: bool = True):
        o = np.asarray(obs, dtype=np.float32)
        if o.ndim == 1:
            return self.act(o).astype(np.float32), state
        return np.stack([self.act(row) for row in o]).astype(np.float32), state


class FixedSchedule(Policy):
    """The paper's fixed schedule: the zero action (torque +tau, the index rule)."""

    name = "fixed"

    def act(self, obs):
        return np.zeros(2 * _n_active(obs.shape[-1]), dtype=np.float32)

    def predict(self, obs, state=None, episode_start=None, deterministic: bool = True):
        o = np.asarray(obs)
        n = _n_active(o.shape[-1])
        return np.zeros(o.shape[:-1] + (2 * n,), dtype=np.float32), state


class RandomPolicy(Policy):
    """Uniform random actions in [-1, 1] (own generator, seeded by ``seed``)."""

    name = "random"

    def __init__(self, seed: int | None = 0):
        self.rng = np.random.default_rng(seed)

    def act(self, obs):
        n = _n_active(obs.shape[-1])
        return self.rng.uniform(-1.0, 1.0, size=2 * n).astype(np.float32)


class CallableSchedule(Policy):
    """A user schedule ``fn(modules (n, N_MOD), globals (N_GLOB,)) -> (u_tau, u_rec)``."""

    def __init__(self, fn: Callable, name: str = "callable"):
        if not callable(fn):
            raise ConfigError("CallableSchedule needs a callable fn(modules, globals)")
        self.fn = fn
        self.name = name

    def act(self, obs):
        n = _n_active(obs.shape[-1])
        modules = obs[: N_MOD * n].reshape(n, N_MOD)
        glob = obs[N_MOD * n :]
        u_tau, u_rec = self.fn(modules, glob)
        out = np.empty(2 * n, dtype=np.float32)
        out[0::2] = np.broadcast_to(np.asarray(u_tau, dtype=np.float32), (n,))
        out[1::2] = np.broadcast_to(np.asarray(u_rec, dtype=np.float32), (n,))
        if not np.all(np.isfinite(out)):
            raise ConfigError(f"schedule {self.name!r} returned NaN or inf")
        return out


def _interval(where: str, v) -> tuple[float, float]:
    if not isinstance(v, (list, tuple)) or len(v) != 2:
        raise ConfigError(f"{where} must be a [lo, hi] pair, got {v!r}")
    lo, hi = check_real(f"{where}[0]", v[0]), check_real(f"{where}[1]", v[1])
    if hi < lo:
        raise ConfigError(f"{where} = {v!r} needs lo <= hi")
    return lo, hi


class RuleSchedule(Policy):
    """Per-module rules by status and phase (see the module docstring for the format)."""

    def __init__(self, spec: dict):
        if not isinstance(spec, dict):
            raise ConfigError("a schedule spec must be a mapping with 'rules'")
        check_keys("schedule", spec, ("name", "rules", "description"))
        self.name = str(spec.get("name", "rules"))
        rules = spec.get("rules")
        if not isinstance(rules, list) or not rules:
            raise ConfigError("schedule 'rules' must be a non-empty list")
        self.rules = []
        for j, rule in enumerate(rules):
            where = f"schedule rules[{j}]"
            if not isinstance(rule, dict):
                raise ConfigError(f"{where} must be a mapping")
            check_keys(where, rule, ("when", "torque", "reconnect"))
            when = rule.get("when", {}) or {}
            check_keys(f"{where}.when", when, ("status", "phase", "attachment", "cycle_phase"))
            status = when.get("status")
            if status is not None:
                status = [status] if isinstance(status, str) else list(status)
                bad = [s for s in status if s not in STATUS_NAMES]
                if bad:
                    raise ConfigError(
                        f"{where}.when.status {bad} unknown; allowed {sorted(STATUS_NAMES)}"
                    )
            cond = {
                "status": None if status is None else [STATUS_NAMES[s] for s in status],
                "phase": _interval(f"{where}.when.phase", when["phase"])
                if "phase" in when
                else None,
                "attachment": _interval(f"{where}.when.attachment", when["attachment"])
                if "attachment" in when
                else None,
                "cycle_phase": _interval(f"{where}.when.cycle_phase", when["cycle_phase"])
                if "cycle_phase" in when
                else None,
            }
            torque = check_real(f"{where}.torque", rule.get("torque", 1.0), -1.0, 1.0)
            torque = float(u_of_torque(torque))
            rec = rule.get("reconnect", "index")
            if rec not in RECONNECT_U:
                raise ConfigError(
                    f"{where}.reconnect = {rec!r} not allowed; choose one of {list(RECONNECT_U)}"
                )
            self.rules.append((cond, torque, RECONNECT_U[rec]))

    def act(self, obs):
        n = _n_active(obs.shape[-1])
        m = obs[: N_MOD * n].reshape(n, N_MOD)
        cyc = float(obs[N_MOD * n + spec.CYCLE_PHASE])
        # default when no rule matches: no torque, hold
        u_tau = np.full(n, u_of_torque(0.0), dtype=np.float32)
        u_rec = np.full(n, RECONNECT_U["hold"], dtype=np.float32)
        done = np.zeros(n, dtype=bool)
        for cond, torque, rec in self.rules:
            ok = ~done
            if cond["status"] is not None:
                ok &= np.any(m[:, cond["status"]] > 0.5, axis=1)
            if cond["phase"] is not None:
                lo, hi = cond["phase"]
                ok &= (m[:, spec.PHASE] >= lo) & (m[:, spec.PHASE] < hi)
            if cond["attachment"] is not None:
                lo, hi = cond["attachment"]
                ok &= (m[:, spec.ATTACHMENT] >= lo) & (m[:, spec.ATTACHMENT] <= hi)
            if cond["cycle_phase"] is not None:
                lo, hi = cond["cycle_phase"]
                ok &= lo <= cyc < hi
            u_tau[ok] = torque
            u_rec[ok] = rec
            done |= ok
        out = np.empty(2 * n, dtype=np.float32)
        out[0::2] = u_tau
        out[1::2] = u_rec
        return out


def load_schedule(path) -> RuleSchedule:
    """A :class:`RuleSchedule` from a YAML file (format in the module docstring)."""
    import yaml

    try:
        with open(path) as fh:
            spec = yaml.safe_load(fh)
    except OSError as exc:
        raise ConfigError(f"cannot read schedule {path!r}: {exc}") from None
    return RuleSchedule(spec)


def make_policy(name: str, seed: int | None = 0) -> Policy:
    """``"fixed"``, ``"random"`` or a path to a YAML schedule."""
    if name == "fixed":
        return FixedSchedule()
    if name == "random":
        return RandomPolicy(seed)
    if str(name).endswith((".yaml", ".yml")):
        return load_schedule(name)
    raise ConfigError(f"policy {name!r} unknown; use 'fixed', 'random' or a YAML schedule path")
