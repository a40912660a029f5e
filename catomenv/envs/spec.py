"""What an env step means, as data: observation columns, action encoding, tasks, options.

Light (no Numba, no Gymnasium): read by the Numba env step (:mod:`catomenv.envs.step`,
which writes every column named here), the envs, the baselines and the agents.

Observation of a scene with ``n`` active modules: ``n`` rows of
:data:`MODULE_FEATURES` (row ``i`` = module ``i`` in the backend's order) followed by
:data:`GLOBAL_FEATURES`, flat, float32, every entry in [-1, 1]. Adding a feature is one
entry here (name and meaning) and one line in :func:`catomenv.envs.step.write_module_obs`
(or ``write_global_obs``): sizes, indices, spaces, the baselines and the env docstrings
follow from these tables.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

import numpy as np

from ..defaults import (
    ENV,
    ENV_MAX_STEPS_FACTOR,
    ENV_PAYLOAD_PER_MODULE,
    ENV_STEPS_PER_CYCLE,
)
from ..errors import ConfigError
from ..validation import check_real

#: per-module features, in the order of a module row of the observation, and their meaning
MODULE_FEATURE_DOC = {
    "phase": "rolling angle alpha of Eq. (17) / phase_scale (square: pi/3, pump: "
    "arcsin(1/sqrt 3)); square: 0 when released; stuck: the reattachment angle",
    "attachment": "reattachments made / attachment_scale (square: last row's a_max, pump: "
    "n_cycles + 1), clipped to [0, 1]",
    "contact_force": "force on the pushed frame (M-I) or on the next module / wall (M-III) "
    "/ force_scale (8 tau/r; pump 2 Nz tau/r), clipped",
    "engaged": "1 if attached and pushing",
    "stuck": "1 if holding past its reattachment point (blocked, no force)",
    "released": "1 if it has no weak connection",
    "deactivated": "1 if it reached the end of its path (final); the rest of the row is 0",
}
#: global features, after the module rows, and their meaning
GLOBAL_FEATURE_DOC = {
    "elongation": "Delta H / stroke, in [0, 1]",
    "cycle_phase": "(Delta H mod 2r) / 2r",
    "wall_force": "F / (n_active force_scale), clipped to [-1, 1]",
    "time": "step / max_steps",
    "payload": "P / (n_active force_scale) for ``lift``, 0 for ``push``",
    "stall": "consecutive stalled (lift) or disengaged (push) steps / stall_limit",
}
MODULE_FEATURES = tuple(MODULE_FEATURE_DOC)
GLOBAL_FEATURES = tuple(GLOBAL_FEATURE_DOC)
N_MODULE_FEATURES = len(MODULE_FEATURES)
N_GLOBAL_FEATURES = len(GLOBAL_FEATURES)
#: column of each feature within a module row / within the globals
(PHASE, ATTACHMENT, CONTACT_FORCE, ENGAGED, STUCK, RELEASED,
 DEACTIVATED) = (MODULE_FEATURES.index(k) for k in MODULE_FEATURES)  # fmt: skip
(ELONGATION, CYCLE_PHASE, WALL_FORCE, TIME, PAYLOAD,
 STALL) = (GLOBAL_FEATURES.index(k) for k in GLOBAL_FEATURES)  # fmt: skip


def feature_table(doc: dict, head: str) -> str:
    """A markdown table of feature names and meanings (for the env docstrings)."""
    w = max(len(head), *map(len, doc))
    lines = [f"| {head:{w}s} | meaning |", f"|{'-' * (w + 2)}|---------|"]
    lines += [f"| {k:{w}s} | {v} |" for k, v in doc.items()]
    return "\n    ".join(lines)


def n_obs(n_active: int) -> int:
    """Length of the flat observation of a scene with ``n_active`` modules."""
    return N_MODULE_FEATURES * n_active + N_GLOBAL_FEATURES


def observation_structure(n_active: int) -> dict[str, np.ndarray]:
    """Named indices into the flat observation: each module feature -> (n_active,) indices
    (module order), each global -> a (1,) index. ``obs[s["contact_force"]]`` is the
    contact-force column of every module."""
    out = {k: N_MODULE_FEATURES * np.arange(n_active) + j for j, k in enumerate(MODULE_FEATURES)}
    base = N_MODULE_FEATURES * n_active
    out.update({k: np.array([base + j]) for j, k in enumerate(GLOBAL_FEATURES)})
    return out


# --- actions ------------------------------------------------------------------------------
#: u_rec below this: release the weak connection; below U_HOLD_BELOW: hold; else the index
#: rule (Sec. 3.3). The torque is clip(u_tau, -1, 1) * tau.
U_RELEASE_BELOW = -1.0 / 3.0
U_HOLD_BELOW = 1.0 / 3.0
#: u_rec of each reconnection code (RECONNECT_INDEX_RULE, HOLD, RELEASE) in the dict view
RECONNECT_TO_U = (1.0, 0.0, -1.0)

# --- tasks ----------------------------------------------------------------------------------
TASKS = ("push", "lift")
TASK_PUSH, TASK_LIFT = (TASKS.index(k) for k in TASKS)

_OPTIONAL = ("dH", "payload", "max_steps")


@dataclass(frozen=True)
class EnvOptions:
    """Options of a catomenv env (every default and range: :data:`catomenv.defaults.ENV`).

    ``dH`` (m), ``payload`` (N) and ``max_steps`` None mean "the scene's default", fixed
    by :meth:`resolve` once the backend is known (``2r/32``, ``0.5 n_active tau/r``,
    ``2 ceil(stroke/dH) + stall_limit``); ``steps_per_cycle`` is set there too.
    """

    fidelity: str = "analytic"
    task: str = ENV["task"].default
    dH: float | None = None
    payload: float | None = None
    w_energy: float = ENV["w_energy"].default
    time_mode: str = ENV["time_mode"].default
    control_interval: int = ENV["control_interval"].default
    wall_velocity: float = ENV["wall_velocity"].default
    max_steps: int | None = None
    stall_limit: int = ENV["stall_limit"].default
    random_start: bool = ENV["random_start"].default
    action_format: str = ENV["action_format"].default
    steps_per_cycle: int | None = None

    def __post_init__(self):
        if not isinstance(self.fidelity, str):
            raise ConfigError(f"fidelity must be a string, got {self.fidelity!r}")
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name in ENV and not (f.name in _OPTIONAL and v is None):
                object.__setattr__(self, f.name, ENV[f.name].check(f.name, v))
        if self.time_mode == "dynamic" and self.fidelity == "analytic":
            raise ConfigError(
                "time_mode='dynamic' needs a DEM fidelity (e.g. 'elastic'); "
                "fidelity='analytic' has only time_mode='quasi_static'"
            )

    @classmethod
    def from_kwargs(cls, kwargs: dict) -> tuple[EnvOptions, dict]:
        """(options, scene kwargs): the env's keyword arguments split and validated."""
        names = {f.name for f in fields(cls)} - {"steps_per_cycle"}
        opts = cls(**{k: v for k, v in kwargs.items() if k in names})
        return opts, {k: v for k, v in kwargs.items() if k not in names}

    def resolve(self, backend) -> EnvOptions:
        """The options with the scene's defaults filled in (``backend``: r, tau, n_active,
        stroke and cycle of an ActuatorBackend)."""
        r, tau, n = backend.r, backend.tau, backend.n_active
        dH = backend.cycle / ENV_STEPS_PER_CYCLE if self.dH is None else check_real(
            "dH", self.dH, 0.0, r, lo_open=True, unit="m")  # fmt: skip
        payload = ENV_PAYLOAD_PER_MODULE * n * tau / r if self.payload is None else self.payload
        steps = math.ceil(backend.stroke / dH - 1e-9)
        ms = self.max_steps
        ms = ENV_MAX_STEPS_FACTOR * steps + self.stall_limit if ms is None else ms
        return replace(self, dH=dH, payload=payload, max_steps=ms,
                       steps_per_cycle=max(1, int(round(backend.cycle / dH))))  # fmt: skip

    @property
    def task_code(self) -> int:
        """TASK_PUSH or TASK_LIFT."""
        return TASKS.index(self.task)


__all__ = [
    "MODULE_FEATURES",
    "GLOBAL_FEATURES",
    "N_MODULE_FEATURES",
    "N_GLOBAL_FEATURES",
    "n_obs",
    "observation_structure",
    "U_RELEASE_BELOW",
    "U_HOLD_BELOW",
    "RECONNECT_TO_U",
    "TASKS",
    "TASK_PUSH",
    "TASK_LIFT",
    "EnvOptions",
]
