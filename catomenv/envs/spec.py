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
    ENV_PAYLOAD_FRACTION,
    ENV_STEPS_PER_CYCLE,
)
from ..errors import ConfigError
from ..validation import check_real

#: per-module features, in the order of a module row of the observation, and their meaning
MODULE_FEATURE_DOC = {
    "phase": "rolling angle alpha of Eq. (17) / phase_scale (square: pi/3, pump: "
    "arcsin(1/sqrt 3)); square: 0 when released; stuck: the reattachment angle",
    "attachment": "reattachments made / attachment_scale (square: last row's a_max, pump: "
    "n_cycles + 1), clipped to [0, 1]: which fixed module of its line the module is bonded "
    "to (its weak partner)",
    "contact_force": "force on the pushed frame (M-I) or on the next module / wall (M-III) "
    "/ force_scale (8 tau/r; pump 4 max(1, Nz/2) tau/r), clipped",
    "engaged": "1 if weakly attached and pressing on what it pushes",
    "stuck": "1 if holding past its reattachment point (blocked, no force)",
    "released": "1 if it has no weak connection",
    "deactivated": "1 if it reached the end of its path (final); the rest of the row is 0",
    "idle": "1 if weakly attached, not stuck, yet not pressing on what it pushes (DEM "
    "fidelities: a jammed module; the rigid model has no idle modules)",
    "touching": "1 if its contact force on what it pushes is compressive (> 0)",
    "sliding": "1 if that contact slides: |Fs| >= (1 - sliding_tol) mu Fn, the Coulomb limit "
    "(DEM; frictionless contacts always slide); 0 = stuck by friction or not touching. The "
    "rigid model's pushing contacts slide (Eqs. (30)-(32)): 1 for every touching module",
}
#: global features, after the module rows, and their meaning
GLOBAL_FEATURE_DOC = {
    "elongation": "Delta H / stroke, in [0, 1]",
    "cycle_phase": "(Delta H mod 2r) / 2r",
    "wall_force": "tanh(F / unit), unit = n_active tau / r (the force per module in tau/r, "
    "squashed: 0.76 at 1 tau/r per module, -1 .. 1 for tension .. compression)",
    "time": "step / max_steps (the env's own limit, also its TimeLimit)",
    "payload": "tanh(P / unit) for ``lift`` (the wall_force scale: the payload moves when "
    "wall_force >= payload), 0 for ``push``",
    "stall": "consecutive stalled (lift) or disengaged (push) steps / stall_limit",
    "jammed": "1 if the wall force per module is below JAM_FRACTION (0.5) of the rigid "
    "model's force of the paper's rule at this Delta H (catomenv.analytic; DEM fidelities "
    "only, 0 where that force is not positive and finite)",
    "wedged": "1 if the rigid model is wedged by friction here: no finite equilibrium of the "
    "rolling motion (a non-positive denominator of Eq. (25), the pump above mu-bar = 0.316; "
    "catomenv.analytic's inf). Analytic fidelity: in the current state (the column then "
    "locks: no force from the wedged module up); DEM fidelities: the paper's rule at this "
    "Delta H",
}
MODULE_FEATURES = tuple(MODULE_FEATURE_DOC)
GLOBAL_FEATURES = tuple(GLOBAL_FEATURE_DOC)
N_MODULE_FEATURES = len(MODULE_FEATURES)
N_GLOBAL_FEATURES = len(GLOBAL_FEATURES)
#: column of each feature within a module row / within the globals
(PHASE, ATTACHMENT, CONTACT_FORCE, ENGAGED, STUCK, RELEASED, DEACTIVATED, IDLE, TOUCHING,
 SLIDING) = (MODULE_FEATURES.index(k) for k in MODULE_FEATURES)  # fmt: skip
(ELONGATION, CYCLE_PHASE, WALL_FORCE, TIME, PAYLOAD, STALL, JAMMED,
 WEDGED) = (GLOBAL_FEATURES.index(k) for k in GLOBAL_FEATURES)  # fmt: skip
#: the status flags of a module row, one-hot (STATUS_* order of catomenv.fidelity.base)
STATUS_FEATURES = ("engaged", "stuck", "released", "deactivated", "idle")
#: jammed: wall force per module below this fraction of the rigid model's (paper's rule)
JAM_FRACTION = 0.5


def feature_table(doc: dict, head: str) -> str:
    """A markdown table of feature names and meanings (for the env docstrings)."""
    w = max(len(head), *map(len, doc))
    lines = [f"| {head:{w}s} | meaning |", f"|{'-' * (w + 2)}|---------|"]
    lines += [f"| {k:{w}s} | {v} |" for k, v in doc.items()]
    return "\n    ".join(lines)


def n_obs(n_active: int) -> int:
    """Length of the flat observation of a scene with ``n_active`` modules."""
    return N_MODULE_FEATURES * n_active + N_GLOBAL_FEATURES


def batch_observations(obs, n: int) -> np.ndarray:
    """``obs`` as a (N, n_obs(n)) float32 array of N flat observations of a scene with
    ``n`` modules; a ConfigError naming the expected shape otherwise."""
    obs = np.asarray(obs, dtype=np.float32)
    want = n_obs(n)
    if obs.ndim != 2 or obs.shape[1] != want:
        raise ConfigError(f"obs must have shape (N, {want}) for n = {n} modules, "
                          f"got {obs.shape}")  # fmt: skip
    return obs


def observation_structure(n_active: int) -> dict[str, np.ndarray]:
    """Named indices into the flat observation: each module feature -> (n_active,) indices
    (module order), each global -> a (1,) index. ``obs[s["contact_force"]]`` is the
    contact-force column of every module."""
    out = {k: N_MODULE_FEATURES * np.arange(n_active) + j for j, k in enumerate(MODULE_FEATURES)}
    base = N_MODULE_FEATURES * n_active
    out.update({k: np.array([base + j]) for j, k in enumerate(GLOBAL_FEATURES)})
    return out


# --- actions ------------------------------------------------------------------------------
#: The action encoding, one table (the zero action is the paper's rule, Sec. 3.2-3.3):
#: per module (u_tau, u_rec) in [-1, 1]; finite values outside are clipped.
ACTION_DOC = {
    "u_tau": "torque tau_i = clip(1 + 2 u_tau, -1, 1) tau (N m): u_tau >= 0 is the paper's "
    "+tau (its rolling direction, elongating); u_tau = -1/2 no torque; u_tau = -1 -tau "
    "(resisting)",
    "u_rec": "u_rec < -1/3: release the weak connection; -1/3 <= u_rec < 1/3: the paper's "
    "highest-index rule (Sec. 3.3); u_rec >= 1/3: hold the current connection (make no "
    "new one)",
}
#: u_rec below this: release; from U_HOLD_FROM on: hold; in between: the index rule
U_RELEASE_BELOW = -1.0 / 3.0
U_HOLD_FROM = 1.0 / 3.0
#: u_rec of each reconnection code (RECONNECT_INDEX_RULE, HOLD, RELEASE), for the dict
#: view and the baselines
RECONNECT_TO_U = (0.0, 1.0, -1.0)


def torque_fraction(u_tau):
    """tau_i / tau of an action's u_tau (the table above): clip(1 + 2 u, -1, 1)."""
    return np.clip(1.0 + 2.0 * np.asarray(u_tau, dtype=np.float64), -1.0, 1.0)


def u_of_torque(fraction):
    """The u_tau in [-1, 0] that gives the torque ``fraction`` (tau_i / tau in [-1, 1]):
    (fraction - 1) / 2 (the inverse of :func:`torque_fraction` on that interval)."""
    return (np.clip(np.asarray(fraction, dtype=np.float64), -1.0, 1.0) - 1.0) / 2.0


def paper_rule_action(n_active: int) -> np.ndarray:
    """The flat action of the paper's fixed schedule: all zeros (+tau, index rule)."""
    return np.zeros(2 * n_active, dtype=np.float32)


#: per-module keys of ``info`` (arrays of n_active, the backend's module order), the same
#: for every fidelity
MODULE_INFO = {
    "module_status": "int8 status code (catomenv.fidelity.base.STATUS_*: 0 engaged, 1 stuck, "
    "2 released, 3 deactivated, 4 idle)",
    "module_contact_force": "N, force on what the module pushes",
    "module_touching": "bool, that force is compressive",
    "module_sliding": "bool, that contact slides (Coulomb limit)",
    "module_partner": "int64, the fixed module of its line it is weakly bonded to, counted "
    "from its first (reattachments made); -1 (DEM) without a weak partner",
}


# --- episode end ----------------------------------------------------------------------------
#: why an episode ended (StepResult.cause, info["episode_end"]): not ended, full extension
#: (Delta H reached the stroke), every module deactivated, collapse (stall_limit stalled /
#: disengaged steps), the time limit (max_steps, truncation), a DEM instability
END_CAUSES = ("", "full_extension", "all_deactivated", "collapse", "time_limit", "instability")
(END_NONE, END_STROKE, END_DEACTIVATED, END_COLLAPSE, END_TIME,
 END_INSTABILITY) = range(len(END_CAUSES))  # fmt: skip

# --- tasks ----------------------------------------------------------------------------------
TASKS = ("push", "lift")
TASK_PUSH, TASK_LIFT = (TASKS.index(k) for k in TASKS)

_OPTIONAL = ("dH", "payload", "max_steps", "failed_modules")
#: fields resolve() sets (not keyword arguments)
_RESOLVED = ("steps_per_cycle", "n_stroke", "capacity")


@dataclass(frozen=True)
class EnvOptions:
    """Options of a catomenv env (every default and range: :data:`catomenv.defaults.ENV`).

    ``dH`` (m), ``payload`` (N) and ``max_steps`` None mean "the scene's default", fixed
    by :meth:`resolve` once the backend is known (``2r/32``; ENV_PAYLOAD_FRACTION of the
    lift capacity, :func:`catomenv.envs.reference.lift_capacity`;
    ``ceil(ENV_MAX_STEPS_FACTOR[task] n_stroke) + stall_limit``); ``steps_per_cycle``,
    ``n_stroke`` (steps that cover the stroke) and ``capacity`` (N) are set there too.

    ``observation`` ("global" | "local" | "local_progress") selects the per-catom observation of the
    multi-agent views (:mod:`catomenv.envs.neighbourhood`); ``failed_modules`` (None, a
    fraction in [0, 1) of the modules drawn at every reset, or a list of module indices,
    checked against ``n_active`` in :meth:`resolve`) and ``failed_bond`` ("hold" |
    "release") the modules that fail (:mod:`catomenv.envs.failures`).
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
    observation: str = ENV["observation"].default
    failed_modules: float | tuple | None = ENV["failed_modules"].default
    failed_bond: str = ENV["failed_bond"].default
    steps_per_cycle: int | None = None
    n_stroke: int | None = None
    capacity: float | None = None

    def __post_init__(self):
        if not isinstance(self.fidelity, str):
            raise ConfigError(f"fidelity must be a string, got {self.fidelity!r}")
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "failed_modules" and v is not None and not _is_real(v):
                from .failures import check_indices

                object.__setattr__(self, f.name, check_indices(v))
                continue
            if f.name in ENV and not (f.name in _OPTIONAL and v is None):
                object.__setattr__(self, f.name, ENV[f.name].check(f.name, v))
        if self.time_mode == "dynamic" and self.fidelity == "analytic":
            raise ConfigError(
                "time_mode='dynamic' needs a DEM fidelity (e.g. 'elastic'); "
                "fidelity='analytic' has only time_mode='quasi_static'"
            )
        if self.time_mode == "dynamic" and self.task == "lift":
            raise ConfigError(
                "task='lift' needs time_mode='quasi_static' (the dynamic mode moves the wall "
                "at wall_velocity, displacement-controlled: the push task)"
            )

    @classmethod
    def from_kwargs(cls, kwargs: dict) -> tuple[EnvOptions, dict]:
        """(options, scene kwargs): the env's keyword arguments split and validated."""
        names = {f.name for f in fields(cls)} - set(_RESOLVED)
        opts = cls(**{k: v for k, v in kwargs.items() if k in names})
        return opts, {k: v for k, v in kwargs.items() if k not in names}

    def resolve(self, backend) -> EnvOptions:
        """The options with the scene's defaults filled in (``backend``: an ActuatorBackend
        with r, tau, n_active, stroke, cycle, ``scene_name`` and ``scene_params``; the
        dynamic time mode also needs its ``dynamic_step_length``)."""
        from .reference import lift_capacity

        r = backend.r
        dH = backend.cycle / ENV_STEPS_PER_CYCLE if self.dH is None else check_real(
            "dH", self.dH, 0.0, r, lo_open=True, unit="m")  # fmt: skip
        step = (backend.dynamic_step_length(self.control_interval, self.wall_velocity)
                if self.time_mode == "dynamic" else dH)  # fmt: skip
        n_stroke = max(1, math.ceil(backend.stroke / step - 1e-9))
        capacity, payload = None, self.payload
        if self.task == "lift":  # the lift task only (a long stroke costs one vector call)
            capacity = lift_capacity(backend.scene_name, backend.scene_params,
                                     backend.stroke, dH)  # fmt: skip
            payload = ENV_PAYLOAD_FRACTION * capacity if payload is None else payload
        payload = 0.0 if payload is None else payload
        if isinstance(self.failed_modules, tuple):
            from .failures import check_indices

            check_indices(self.failed_modules, backend.n_active)
        ms = self.max_steps
        if ms is None:
            ms = math.ceil(ENV_MAX_STEPS_FACTOR[self.task] * n_stroke) + self.stall_limit
        return replace(self, dH=dH, payload=payload, max_steps=ms, n_stroke=n_stroke,
                       capacity=capacity,
                       steps_per_cycle=max(1, int(round(backend.cycle / dH))))  # fmt: skip

    @property
    def task_code(self) -> int:
        """TASK_PUSH or TASK_LIFT."""
        return TASKS.index(self.task)


def _is_real(v) -> bool:
    """A scalar number (a failure fraction), not a list of module indices."""
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool)


__all__ = [
    "MODULE_FEATURES",
    "GLOBAL_FEATURES",
    "N_MODULE_FEATURES",
    "N_GLOBAL_FEATURES",
    "n_obs",
    "observation_structure",
    "STATUS_FEATURES",
    "JAM_FRACTION",
    "ACTION_DOC",
    "U_RELEASE_BELOW",
    "U_HOLD_FROM",
    "RECONNECT_TO_U",
    "torque_fraction",
    "u_of_torque",
    "paper_rule_action",
    "END_CAUSES",
    "MODULE_INFO",
    "TASKS",
    "TASK_PUSH",
    "TASK_LIFT",
    "EnvOptions",
]
