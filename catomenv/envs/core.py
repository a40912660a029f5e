"""Shared machinery of the catomenv Gymnasium environments (one actuator scene per env).

Every env wraps one :class:`~catomenv.fidelity.base.ActuatorBackend` and is fully
described by the docstrings of :mod:`catomenv.envs.square`, :mod:`catomenv.envs.pump` and
:mod:`catomenv.envs.primitive`; the common parts (action decoding, observation table,
reward, episode end, env kwargs) are documented here once, in :data:`COMMON_DOC`, and
appended to each env's docstring.
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..defaults import (
    ENV,
    ENV_MAX_STEPS_FACTOR,
    ENV_PAYLOAD_PER_MODULE,
    ENV_STEPS_PER_CYCLE,
    Param,
)
from ..errors import ConfigError
from ..fidelity import make_backend
from ..fidelity.base import (
    RECONNECT_HOLD,
    RECONNECT_INDEX_RULE,
    RECONNECT_RELEASE,
    STATUS_DEACTIVATED,
    STATUS_ENGAGED,
    STATUS_RELEASED,
    STATUS_STUCK,
)
from ..validation import check_choice, check_real

N_MODULE_FEATURES = 7
N_GLOBAL_FEATURES = 6
MODULE_FEATURES = (
    "phase",
    "attachment",
    "contact_force",
    "engaged",
    "stuck",
    "released",
    "deactivated",
)
GLOBAL_FEATURES = ("elongation", "cycle_phase", "wall_force", "time", "payload", "stall")

COMMON_DOC = """
    ## Action Space

    As made by ``gym.make``: ``Box(-1, 1, (2 * n_active,), float32)``, interleaved per
    active module ``i`` (the backend's fixed module order):

    | index      | name    | decoding                                                       |
    |------------|---------|----------------------------------------------------------------|
    | ``2i``     | u_tau   | torque ``tau_i = clip(u, -1, 1) * tau`` (N m), + = rolling     |
    |            |         | direction that elongates the actuator, - = resist              |
    | ``2i + 1`` | u_rec   | ``u < -1/3``: release the weak connection; ``-1/3 <= u < 1/3``: |
    |            |         | hold the current one (make no new one); ``u >= 1/3``: the      |
    |            |         | paper's highest-index rule (Sec. 3.3)                          |

    Out-of-range finite values are clipped (torque) or thresholded (reconnection); NaN or
    inf anywhere raises ConfigError. ``action_format="dict"`` gives the structured view
    ``Dict(torque=Box(-1, 1, (n,)), reconnect=MultiDiscrete([3] * n))`` with reconnect
    codes 0 = index rule, 1 = hold, 2 = release (catomenv.physics.state.RECONNECT_*).
    The paper's fixed schedule is the all-ones action. Deactivated modules ignore actions.

    ## Observation Space

    ``Box(-1, 1, (7 * n_active + 6,), float32)``: ``n_active`` rows of 7 module features
    followed by 6 globals. The size is fixed per scene; a deactivated module's row is all
    zeros except ``deactivated = 1`` (padding).

    | feature        | meaning (per module)                                            |
    |----------------|-----------------------------------------------------------------|
    | phase          | rolling angle alpha of Eq. (17) / phase_scale (square: pi/3,     |
    |                | pump: arcsin(1/sqrt 3)); square: 0 when released; stuck: the     |
    |                | reattachment angle                                              |
    | attachment     | reattachments made / attachment_scale (square: last row's a_max, |
    |                | pump: n_cycles + 1), clipped to [0, 1]                           |
    | contact_force  | force on the pushed frame (M-I) or on the next module / wall     |
    |                | (M-III) / force_scale (8 tau/r; pump 2 Nz tau/r), clipped        |
    | engaged        | 1 if attached and pushing                                        |
    | stuck          | 1 if holding past its reattachment point (blocked, no force)     |
    | released       | 1 if it has no weak connection                                   |
    | deactivated    | 1 if it reached the end of its path (final)                      |

    | global         | meaning                                                         |
    |----------------|-----------------------------------------------------------------|
    | elongation     | Delta H / stroke, in [0, 1]                                     |
    | cycle_phase    | (Delta H mod 2r) / 2r                                           |
    | wall_force     | F / (n_active force_scale), clipped to [-1, 1]                  |
    | time           | step / max_steps                                                |
    | payload        | P / (n_active force_scale) for ``lift``, 0 for ``push``         |
    | stall          | consecutive stalled (lift) or disengaged (push) steps / K        |

    ## Time

    ``time_mode="quasi_static"`` (default): one env step is one increment of the paper's
    loading program (Sec. 4.1, Fig. 7): the upper wall moves by ``dH``, the structure
    relaxes to equilibrium and the force is measured. ``time_mode="dynamic"``: one env
    step is ``control_interval`` DEM steps with the wall moving at ``wall_velocity``
    (DEM fidelities only; ``fidelity="analytic"`` refuses it).

    ## Starting State

    Elongation 0 (or, with ``random_start``, a multiple of ``dH`` within the first cycle
    drawn from the env's ``np_random``); every module attached as the paper's index rule
    has it there, zero forces in the first observation. The analytic fidelity has no other
    randomness: same seed and actions, same numbers.

    ## Rewards

    With ``unit = n_active * tau / r``:
    ``reward = reward_force + reward_energy`` where ``reward_force = F / unit`` for
    ``push`` (F = measured wall force after the increment, N; i.e. the lifting force per
    active module of Eq. (9) in units of tau/r) and ``P / unit`` if the payload moved, else
    0, for ``lift``; ``reward_energy = -w_energy * W / (unit * dH)`` with ``W`` the energy
    drawn by the torques in the step (J, sum |tau_i dphi_i|). Both are rewards per unit
    of elongation, so with ``w_energy = 1`` the return is (W_out - W_in) / (unit dH),
    i.e. the efficiency loss of Eq. (8); ``w_energy = 1`` would make doing nothing
    optimal, hence the default 0. ``info`` carries ``reward_force``, ``reward_energy``,
    ``force`` (N), ``force_per_module`` (N), ``torque_work`` (J, this step),
    ``elongation`` (m) and ``moved``.

    ## Episode End

    ``push``: the upper wall is displacement-controlled (the paper's measurement).
    ``lift``: a payload ``P`` (N) rests on the upper wall; each step the wall advances by
    ``dH`` only if the actuator's force at the current configuration (after this step's
    reconnection choices) is at least ``P``; otherwise it stays (stall). Terminated at full
    extension (Delta H reaches the stroke, or every module deactivated) or at collapse:
    ``stall_limit`` consecutive stalled steps (lift) or steps without any engaged module
    (push). Truncated when ``max_steps`` steps are reached.

    ## Arguments

    * ``fidelity``: "analytic" (rigid formulas, default), "elastic" (the DEM,
      :mod:`catomenv.fidelity.elastic`: its module docstring lists what each observation
      and control means there; the structure starts relaxed under the fixed schedule, so
      its first observation has the preloaded contact forces).
    * ``task``: "push" (default) or "lift"; ``payload`` (N, default
      ``0.5 * n_active * tau / r``).
    * ``dH``: wall increment per step (m, default 2r/32, allowed (0, r]).
    * ``w_energy``: energy-cost weight (>= 0, default 0).
    * ``time_mode``, ``control_interval`` (DEM steps per env step, default 1000),
      ``wall_velocity`` (m/s, default 1e-4; at 1e-3 the Cundall-damped DEM modules of the
      primitive and the pump cannot keep up with the wall and lose contact).
    * ``max_steps`` (default 2 * ceil(stroke / dH) + stall_limit), ``stall_limit`` K
      (default 8), ``random_start`` (start at a random multiple of dH within the first
      cycle, drawn from the env's ``np_random``; default False).
    * ``mu``, ``E``, ``r``, ``tau``, ``force_cap`` and the scene sizes: see the scene.
    * ``render_mode``: None, "rgb_array" (uint8 (H, W, 3) frames) or "human".
    * ``action_format``: "box" (default, SB3-ready) or "dict".
"""

ENV_KWARGS = (
    "fidelity",
    "task",
    "payload",
    "dH",
    "w_energy",
    "time_mode",
    "control_interval",
    "wall_velocity",
    "max_steps",
    "stall_limit",
    "random_start",
    "action_format",
    "fast",
)

_REC_TO_U = np.array([1.0, 0.0, -1.0])  # RECONNECT_INDEX_RULE, HOLD, RELEASE -> u_rec


def decode_actions(action: np.ndarray, tau: float) -> tuple[np.ndarray, np.ndarray]:
    """Flat action (2n,) -> torque (n,) N m and reconnection modes (n,) int8 (see COMMON_DOC)."""
    a = np.asarray(action, dtype=np.float64).reshape(-1, 2)
    torque = np.clip(a[:, 0], -1.0, 1.0) * tau
    mode = np.where(
        a[:, 1] < -1.0 / 3.0,
        RECONNECT_RELEASE,
        np.where(a[:, 1] < 1.0 / 3.0, RECONNECT_HOLD, RECONNECT_INDEX_RULE),
    )
    return torque, mode.astype(np.int8)


def dict_to_flat(action: dict, n: int) -> np.ndarray:
    """Structured action {torque (n,), reconnect (n,) in {0,1,2}} -> flat (2n,) float32."""
    if not isinstance(action, dict) or set(action) != {"torque", "reconnect"}:
        raise ConfigError("a dict action needs exactly the keys 'torque' and 'reconnect'")
    tq = np.asarray(action["torque"], dtype=np.float64).reshape(-1)
    rc = np.asarray(action["reconnect"]).reshape(-1)
    if tq.shape[0] != n or rc.shape[0] != n:
        raise ConfigError(f"dict action arrays need {n} entries each")
    if not np.all(np.isfinite(tq)):
        raise ConfigError("action contains NaN or inf")
    if not np.all(np.isin(rc, (0, 1, 2))):
        raise ConfigError("action['reconnect'] entries must be 0 (index), 1 (hold), 2 (release)")
    out = np.empty(2 * n, dtype=np.float32)
    out[0::2] = tq
    out[1::2] = _REC_TO_U[rc.astype(np.int64)]
    return out


def parse_env_kwargs(scene: str, kwargs: dict) -> tuple[dict, dict]:
    """Split kwargs into (env options, scene kwargs); validate env options by name.

    Defaults and ranges: :data:`catomenv.defaults.ENV`.
    """
    kw = dict(kwargs)
    env = {k: kw.pop(k) for k in list(kw) if k in ENV_KWARGS}
    o = {}
    o["fidelity"] = env.get("fidelity", "analytic")
    if not isinstance(o["fidelity"], str):
        raise ConfigError(f"fidelity must be a string, got {o['fidelity']!r}")
    for k in ("task", "time_mode", "control_interval", "wall_velocity", "w_energy",
              "stall_limit", "random_start", "action_format"):  # fmt: skip
        o[k] = ENV[k].get(env, k)
    o["fast"] = Param(True, kind="bool").get(env, "fast")
    o["_dH"] = env.get("dH")
    o["_payload"] = env.get("payload")
    o["_max_steps"] = env.get("max_steps")
    if o["time_mode"] == "dynamic" and o["fidelity"] == "analytic":
        raise ConfigError(
            "time_mode='dynamic' needs a DEM fidelity (e.g. 'elastic'); "
            "fidelity='analytic' has only time_mode='quasi_static'"
        )
    return o, kw


def finish_options(o: dict, backend) -> dict:
    """Options that depend on the scene's size: dH, payload, max_steps (catomenv.defaults)."""
    r, tau, n = backend.r, backend.tau, backend.n_active
    dH = o["_dH"]
    o["dH"] = backend.cycle / ENV_STEPS_PER_CYCLE if dH is None else check_real(
        "dH", dH, 0.0, r, lo_open=True, unit="m")  # fmt: skip
    p = o["_payload"]
    o["payload"] = (ENV_PAYLOAD_PER_MODULE * n * tau / r if p is None
                    else ENV["payload"].check("payload", p))  # fmt: skip
    steps = math.ceil(backend.stroke / o["dH"] - 1e-9)
    ms = o["_max_steps"]
    o["max_steps"] = (ENV_MAX_STEPS_FACTOR * steps + o["stall_limit"] if ms is None
                      else ENV["max_steps"].check("max_steps", ms))  # fmt: skip
    o["steps_per_cycle"] = max(1, int(round(backend.cycle / o["dH"])))
    return o


def observation_space(n_active: int) -> spaces.Box:
    n = N_MODULE_FEATURES * n_active + N_GLOBAL_FEATURES
    return spaces.Box(-1.0, 1.0, shape=(n,), dtype=np.float32)


def action_space(n_active: int, fmt: str = "box") -> spaces.Space:
    if fmt == "dict":
        return spaces.Dict(
            {
                "torque": spaces.Box(-1.0, 1.0, shape=(n_active,), dtype=np.float32),
                "reconnect": spaces.MultiDiscrete(np.full(n_active, 3, dtype=np.int64)),
            }
        )
    return spaces.Box(-1.0, 1.0, shape=(2 * n_active,), dtype=np.float32)


def build_obs(backend, F: float, t: int, stall: int, o: dict) -> np.ndarray:
    """Observation from the generic backend interface (same table as the fused kernels)."""
    ms = backend.module_state()
    st = ms["status"]
    n = backend.n_active
    rows = np.zeros((n, N_MODULE_FEATURES))
    rows[:, 0] = np.clip(ms["phase"] / backend.phase_scale, -1.0, 1.0)
    rows[:, 1] = np.clip(ms["attachment"] / backend.attachment_scale, 0.0, 1.0)
    rows[:, 2] = np.clip(ms["contact_force"] / backend.force_scale, -1.0, 1.0)
    rows[:, 3] = st == STATUS_ENGAGED
    rows[:, 4] = st == STATUS_STUCK
    rows[:, 5] = st == STATUS_RELEASED
    dead = st == STATUS_DEACTIVATED
    rows[dead] = 0.0
    rows[dead, 6] = 1.0
    H = backend.elongation
    g = np.array(
        [
            min(max(H / backend.stroke, 0.0), 1.0),
            (H - math.floor(H / backend.cycle) * backend.cycle) / backend.cycle,
            min(max(F / (n * backend.force_scale), -1.0), 1.0),
            min(t / o["max_steps"], 1.0),
            min(max(o["payload"] / (n * backend.force_scale), -1.0), 1.0)
            if o["task"] == "lift"
            else 0.0,
            min(stall / o["stall_limit"], 1.0),
        ]
    )
    return np.concatenate([rows.reshape(-1), g]).astype(np.float32)


class CatomEnv(gym.Env):
    """Base class: one actuator scene behind an ActuatorBackend (see COMMON_DOC)."""

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 30}
    scene = ""

    def __init__(self, render_mode: str | None = None, **kwargs):
        if render_mode is not None:
            check_choice("render_mode", render_mode, self.metadata["render_modes"])
        self.render_mode = render_mode
        o, scene_kw = parse_env_kwargs(self.scene, kwargs)
        self.backend = make_backend(self.scene, o["fidelity"], **scene_kw)
        self.opts = o = finish_options(o, self.backend)
        b = self.backend
        self.n_active = b.n_active
        self.observation_space = observation_space(b.n_active)
        self.action_space = action_space(b.n_active, o["action_format"])
        self._fast = o["fast"] and hasattr(b, "env_step") and getattr(b, "n_envs", 1) == 1
        if self._fast:
            b.configure_task(
                o["task"], o["dH"], o["payload"], o["w_energy"], o["max_steps"], o["stall_limit"]
            )
            self._act = np.zeros((1, 2 * b.n_active))
        self._unit = b.n_active * b.tau / b.r
        self._t = 0
        self._stall = 0
        self._F = 0.0
        self._done = True
        self._renderer = None

    # -- gym API ---------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        b, o = self.backend, self.opts
        H0 = 0.0
        if o["random_start"]:
            H0 = int(self.np_random.integers(0, o["steps_per_cycle"])) * o["dH"]
            H0 = min(H0, 0.999 * b.stroke)
        if self._fast:
            b.reset_copy(0, H0)
            obs = b.obs[0].copy()
        else:
            b.reset(seed=seed, elongation=H0)
            obs = build_obs(b, 0.0, 0, 0, o)
        self._t = 0
        self._stall = 0
        self._F = 0.0
        self._done = False
        return obs, {"elongation": float(b.elongation)}

    def _flat_action(self, action) -> np.ndarray:
        if self.opts["action_format"] == "dict":
            return dict_to_flat(action, self.n_active)
        a = np.asarray(action)
        if a.shape != (2 * self.n_active,):
            raise ConfigError(f"action must have shape ({2 * self.n_active},), got {a.shape}")
        return a

    def step(self, action):
        a = self._flat_action(action)
        if not np.isfinite(a).all():
            raise ConfigError("action contains NaN or inf; allowed: finite values in [-1, 1]")
        if self._fast:
            b = self.backend
            self._act[0] = a
            b.env_step(self._act)
            obs = b.obs[0].copy()
            rf, re = float(b.rforce[0]), float(b.renergy[0])
            F, W, mv = float(b.force[0]), float(b.work[0]), bool(b.moved[0])
            term, trunc = bool(b.term[0]), bool(b.trunc[0])
            H = float(b.H[0])
        else:
            obs, rf, re, F, W, mv, term, trunc, H = self._generic_step(a)
        self._F = F
        self._done = term or trunc
        info = {
            "reward_force": rf,
            "reward_energy": re,
            "force": F,
            "force_per_module": F / self.n_active,
            "torque_work": W,
            "elongation": H,
            "moved": mv,
        }
        if self.render_mode == "human":
            self.render()
        return obs, rf + re, term, trunc, info

    def _generic_step(self, a):
        """One step through the generic ActuatorBackend interface (any fidelity)."""
        b, o = self.backend, self.opts
        torque, mode = decode_actions(a, b.tau)
        b.set_controls(torque, mode)
        w0 = b.torque_work()
        H0 = b.elongation
        if o["time_mode"] == "dynamic":
            F = b.dynamic_steps(o["control_interval"], o["wall_velocity"])
            mv = True
        elif o["task"] == "lift":
            F, mv = b.lift_step(o["dH"], o["payload"])
        else:
            F, mv = b.quasi_static_step(o["dH"]), True
        W = b.torque_work() - w0
        dH = max(b.elongation - H0, 0.0) if o["time_mode"] == "dynamic" else o["dH"]
        st = b.module_state()["status"]
        self._t += 1
        if o["task"] == "lift":
            self._stall = 0 if mv else self._stall + 1
            rf = o["payload"] / self._unit if mv else 0.0
        else:
            self._stall = 0 if np.any(st == STATUS_ENGAGED) else self._stall + 1
            rf = F / self._unit
        re = -o["w_energy"] * W / (self._unit * max(dH, 1e-300)) if W != 0.0 else 0.0
        H = b.elongation
        term = bool(
            np.all(st == STATUS_DEACTIVATED)
            or H >= b.stroke * (1.0 - 1e-12)
            or self._stall >= o["stall_limit"]
        )
        trunc = (not term) and self._t >= o["max_steps"]
        obs = build_obs(b, F, self._t, self._stall, o)
        return obs, float(rf), float(re), float(F), float(W), bool(mv), term, trunc, float(H)

    def render(self):
        if self.render_mode is None:
            return None
        from .render import render_frame

        frame = render_frame(self.backend, self._F)
        if self.render_mode == "human":
            from .render import show

            self._renderer = show(frame, self._renderer)
            return None
        return frame

    def close(self):
        if self._renderer is not None:
            from .render import close

            close(self._renderer)
            self._renderer = None
