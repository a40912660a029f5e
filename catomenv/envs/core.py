"""Shared machinery of the catomenv Gymnasium environments (one actuator scene per env).

Every env wraps one :class:`~catomenv.fidelity.base.ActuatorBackend` and is fully
described by the docstrings of :mod:`catomenv.envs.square`, :mod:`catomenv.envs.pump` and
:mod:`catomenv.envs.primitive`; the common parts (action decoding, observation table,
reward, episode end, env kwargs) are documented here once, in :data:`COMMON_DOC`, and
appended to each env's docstring.
"""

from __future__ import annotations

import importlib
import inspect
import math

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..defaults import DEM_KWARGS, RIGID_FRAMES
from ..errors import InstabilityError, InvalidActionError, ResetNeeded
from ..fidelity import make_backend
from ..validation import check_choice, check_keys, check_real
from .spec import (
    ACTION_DOC,
    END_CAUSES,
    GLOBAL_FEATURE_DOC,
    JAMMED,
    MODULE_FEATURE_DOC,
    MODULE_INFO,
    N_GLOBAL_FEATURES,
    N_MODULE_FEATURES,
    RECONNECT_TO_U,
    WEDGED,
    EnvOptions,
    feature_table,
    n_obs,
    observation_structure,
    u_of_torque,
)

COMMON_DOC = """
    ## Action Space

    As made by ``gym.make``: ``Box(-1, 1, (2 * n_active,), float32)``, interleaved per
    active module ``i`` (the backend's fixed module order). **The zero action is the
    paper's fixed schedule** (Sec. 3.2-3.3): every module at +tau with the highest-index
    reconnection rule, so an untrained policy (action mean 0) starts from the baseline and
    explores around it.

    Entry ``2i`` is module i's u_tau, entry ``2i + 1`` its u_rec, decoded as the one
    table :data:`catomenv.envs.spec.ACTION_DOC`:

    ACTTABLE

    Out-of-range finite values are clipped (torque) or thresholded (reconnection); NaN or
    inf anywhere raises :class:`catomenv.errors.InvalidActionError` (a ConfigError and
    Gymnasium's ``InvalidAction``). ``action_format="dict"`` gives the structured view
    ``Dict(torque=Box(-1, 1, (n,)), reconnect=MultiDiscrete([3] * n))``: ``torque`` is
    ``tau_i / tau`` itself (1 = the paper's), reconnect codes 0 = index rule, 1 = hold,
    2 = release (catomenv.physics.state.RECONNECT_*). Deactivated modules ignore actions.
    No action in the space crashes the env or gives an unbounded reward (Rewards).

    ## Observation Space

    ``Box(-1, 1, (NMOD * n_active + NGLOB,), float32)``: ``n_active`` rows of NMOD module
    features followed by NGLOB globals. The size is fixed per scene; a deactivated module's
    row is all zeros except ``deactivated = 1`` (padding). ``env.unwrapped.
    observation_structure`` maps every feature name to its indices in the flat
    observation (:mod:`catomenv.envs.spec`). The status flags (engaged, stuck, released,
    deactivated, idle) are one-hot.

    MODTABLE

    GLOBTABLE

    ## Time

    ``time_mode="quasi_static"`` (default): one env step is one increment of the paper's
    loading program (Sec. 4.1, Fig. 7): the upper wall moves by ``dH``, the structure
    relaxes to equilibrium and the force is measured. ``time_mode="dynamic"``: one env
    step is ``control_interval`` DEM steps with the wall moving at ``wall_velocity``
    (DEM fidelities and the push task only; ``fidelity="analytic"`` and ``task="lift"``
    refuse it); the wall travels ``control_interval * dt * wall_velocity`` per step, so
    covering the stroke takes many steps at the defaults (pump Nz = 10, elastic: about
    31 000 steps of 1000 DEM steps) -- raise ``wall_velocity`` or ``control_interval``
    for shorter episodes.

    ## Starting State

    Elongation 0 (or, with ``random_start``, a multiple of ``dH`` within the first cycle
    drawn from the env's ``np_random``; or ``reset(options={"elongation": x})``, x in m in
    [0, stroke); no other reset options); every module attached as the paper's index rule
    has it there, loaded as under the paper's schedule (analytic: the module forces of
    Eqs. (16), (25) at +tau; DEM: the relaxed, preloaded structure); the first observation
    has zero wall force, ``jammed`` and ``wedged``.
    The analytic fidelity has no other randomness: same seed and actions, same numbers.

    ## Rewards

    With ``unit = n_active * tau / r``:
    ``reward = reward_force + reward_energy`` where ``reward_force = F / unit`` for
    ``push`` (F = measured wall force after the increment, N; i.e. the lifting force per
    active module of Eq. (9) in units of tau/r) and ``P / unit`` if the payload moved, else
    0, for ``lift`` (the work on the payload per increment: a lift return is
    ``P * height lifted / (unit dH)``, it rises with the height lifted and a payload that
    is not lifted earns nothing); ``reward_energy = -w_energy * W / (unit * dH)`` with
    ``W`` the energy drawn by the torques in the step (J, sum |tau_i dphi_i|). Both are
    rewards per unit of elongation, so with ``w_energy = 1`` the return is
    (W_out - W_in) / (unit dH), i.e. the efficiency loss of Eq. (8); ``w_energy = 1``
    would make doing nothing optimal, hence the default 0. **Bounded**: ``|reward_force|
    <= ENV_REWARD_BOUND`` and ``0 >= reward_energy >= -w_energy * ENV_REWARD_BOUND``
    (:data:`catomenv.defaults.ENV_REWARD_BOUND` = 100 tau/r per module, far above any
    physical state: a held weak bond breaks at 27.5 tau/r, see ``weak_strength``).

    ``info`` carries ``reward_force``, ``reward_energy``, ``force`` (N),
    ``force_per_module`` (N), ``torque_work`` (J, this step), ``elongation`` (m),
    ``moved``, ``jammed``, ``wedged`` (the observation's flags), the per-module arrays
    MODINFO, ``episode_end`` once the episode ended (``full_extension``,
    ``all_deactivated``, ``collapse``, ``time_limit`` or ``instability``) and, after a DEM
    instability, ``instability`` (the diagnostic). ``reset()``'s info has every key of a
    step's (but ``episode_end`` and ``instability``), of the same types: reward, force and
    work 0, ``moved`` False, the flags and per-module arrays of the start state. With
    ``solver="implicit"`` (DEM fidelities) ``info["solver"]`` is the implicit solver's
    evidence of the step's last increment (:meth:`catomenv.measure.implicit.SolveStats.
    as_dict`: status converged | fallback | failed, ratio, iterations, law evaluations,
    sub-increments, fallbacks and their relaxation steps, dead-centre crossings, the first
    failure's name; status "none" at reset).

    ## Episode End

    ``push``: the upper wall is displacement-controlled (the paper's measurement).
    ``lift``: a payload ``P`` (N) rests on the upper wall; each step the wall advances by
    ``dH`` only if the actuator's force at the current configuration (after this step's
    reconnection choices) is at least ``P``; otherwise it stays (stall). Terminated at full
    extension (Delta H reaches the stroke, or every module deactivated), at collapse:
    ``stall_limit`` consecutive stalled steps (lift) or steps without any engaged module
    (push), or when the DEM goes unstable (:class:`catomenv.errors.InstabilityError`
    inside the step: reward 0, the cause in ``info["instability"]``; never raised out of
    ``step()``). Truncated when ``max_steps`` steps are reached; ``gym.make`` wraps the
    env in a ``TimeLimit`` of the same length (``spec.max_episode_steps``). ``step()``
    after the episode ended (or before the first ``reset()``) raises
    :class:`catomenv.errors.ResetNeeded` (also Gymnasium's ``ResetNeeded``).

    ## Arguments

    * ``fidelity``: "analytic" (rigid formulas of the Appendix, default,
      :mod:`catomenv.fidelity.analytic_backend`), "rigid-frames" (the DEM with every frame
      one rigid body, :mod:`catomenv.fidelity.rigid_frames`) or "elastic" (the full DEM,
      :mod:`catomenv.fidelity.elastic`: its module docstring lists what each observation
      and control means there; the structure starts relaxed under the fixed schedule, so
      its first observation has the preloaded contact forces). Every fidelity's step ends
      in the same reward, episode end and observation (:mod:`catomenv.envs.step`).
    * ``task``: "push" (default) or "lift"; ``payload`` (N, default
      ``ENV_PAYLOAD_FRACTION = 0.8`` times the lift capacity
      ``env.unwrapped.lift_capacity``: the minimum over the stroke of the rigid model's
      force under the paper's rule, :func:`catomenv.envs.reference.lift_capacity`, so the
      fixed schedule lifts it over the whole stroke).
    * ``dH``: wall increment per step (m, default 2r/32, allowed (0, r]).
    * ``w_energy``: energy-cost weight (>= 0, default 0).
    * ``time_mode``, ``control_interval`` (DEM steps per env step, default 1000),
      ``wall_velocity`` (m/s, default 1e-4; at 1e-3 the Cundall-damped DEM modules of the
      primitive and the pump cannot keep up with the wall and lose contact).
    * ``max_steps`` (default ``ceil(f * n_stroke) + stall_limit``, n_stroke the steps that
      cover the stroke -- ``stroke / dH``, dynamic ``stroke / (control_interval dt
      wall_velocity)`` -- and f = 1 for push, 2 for lift), ``stall_limit`` K (default 8),
      ``random_start`` (start at a random multiple of dH within the first cycle, drawn from
      the env's ``np_random``; default False).
    * DEM fidelities only: ``weak_strength`` (N, default 6.77e-6 = the paper's "several uN",
      Sec. 2, :data:`catomenv.defaults.WEAK_BOND_STRENGTH`; strong bonds
      ``STRONG_TO_WEAK = 3`` times it; checked on the relaxed state of every step, a bond
      loaded beyond it breaks and its module is released; None: unbreakable, the paper's
      simulation setting of Sec. 3.2 that the measurement configs keep), ``ks_ratio``,
      ``damping``, ``dt_safety``, ``mass`` (kg), ``creep_s0``, ``creep_steps``,
      ``creep_profile``, ``unbalanced_tol``, ``force_rtol``, ``speed`` (m/s),
      ``max_relax_steps`` (the loading program, :mod:`catomenv.fidelity.elastic`; every
      default: :data:`catomenv.defaults.ENV_DEM`), ``solver`` ("relax", default, or
      "implicit": each increment's equilibrium solved by Newton-Raphson,
      :mod:`catomenv.measure.implicit`), ``implicit_tol``, ``implicit_substeps``,
      ``implicit_max_depth`` (halvings of a failing sub-increment before the relaxation
      fallback; see :data:`catomenv.defaults.PROGRAM`); rigid-frames also ``cull``.
    * ``mu``, ``E``, ``r``, ``tau``, ``force_cap`` and the scene sizes: see the scene.
    * ``render_mode``: None, "rgb_array" (uint8 (H, W, 3) frames) or "human". The
      analytic fidelity draws a schematic; the DEM fidelities draw the real module
      positions (:mod:`catomenv.envs.render`).
    * ``action_format``: "box" (default, SB3-ready) or "dict".
    * ``observation``: the per-catom observation of the multi-agent views (PettingZoo,
      SB3 multi-agent, RLlib): "global" (default: own row, globals, position i/(n-1)) or
      "local" (own and neighbours' rows, the wall force only at the wall, size-independent;
      :mod:`catomenv.envs.neighbourhood`) or "local_progress" ("local" and the stroke's
      progress Delta H / stroke). The flat Gymnasium observation is the same.
    * ``failed_modules``: None (default), a fraction in [0, 1) of the modules drawn at
      every reset from the env's ``np_random``, or a list of module indices in
      [0, n_active); ``failed_bond``: "hold" (default) or "release". A failed module
      applies no torque and holds or releases its weak bond whatever the action, at every
      fidelity (:mod:`catomenv.envs.failures`; ``env.unwrapped.failed_mask``,
      ``info["failed_modules"]`` at reset).
    * Every argument is in the env class's signature, with its default (from
      :mod:`catomenv.defaults`) and type; an unknown one raises
      :class:`catomenv.errors.UnknownOptionError` (a ConfigError and a TypeError) naming it
      and the allowed ones.
"""
def _no_solve() -> dict:
    """``info["solver"]`` where no increment was solved (a reset): the keys of
    :meth:`catomenv.measure.implicit.SolveStats.as_dict`, status "none"."""
    from ..measure.implicit import SolveStats

    return SolveStats(status="none").as_dict()


COMMON_DOC = (
    COMMON_DOC.replace("NMOD", str(N_MODULE_FEATURES))
    .replace("NGLOB", str(N_GLOBAL_FEATURES))
    .replace("MODTABLE", feature_table(MODULE_FEATURE_DOC, "feature (per module)"))
    .replace("GLOBTABLE", feature_table(GLOBAL_FEATURE_DOC, "global"))
    .replace("ACTTABLE", feature_table(ACTION_DOC, "entry"))
    .replace("MODINFO", ", ".join(f"``{k}`` ({v})" for k, v in MODULE_INFO.items()))
)

#: the Version History section of every env docstring (the ids are registered as -v1)
VERSION_HISTORY = """
    ## Version History

    * v1 (current): the zero action is the paper's rule (u_tau >= 0 is +tau, u_rec in
      [-1/3, 1/3) the index rule, >= 1/3 hold); the observation gained the per-module
      ``idle``, ``touching`` and ``sliding`` columns and the ``jammed`` and ``wedged``
      globals, ``wall_force`` and ``payload`` are ``tanh(x / unit)`` and ``time`` counts
      towards the env's own limit; an engaged module is one that presses on what it
      pushes; the analytic reset starts loaded as under the paper's rule; episode length
      from the stroke in every time mode (``gym.make`` adds the matching TimeLimit); the
      lift payload defaults to 0.8 of the lift capacity; rewards bounded (100 tau/r per
      module); step() after the end refused; DEM fidelities: weak bonds of the paper's
      strength (6.77 uN) break under load, a DEM instability ends the episode, a module
      without a weak partner gets no torque; ``render()`` draws the DEM positions;
      pump ``mu`` up to 2 (wedging above mu-bar observable).
    * v0: first version (no longer registered: ``gym.make`` of a v0 id raises
      Gymnasium's DeprecatedEnv naming v1).
"""

#: the batched env step of a fidelity, if it has one (module, class): many copies per call
BATCHED_STEP = {"analytic": ("catomenv.envs.batched", "AnalyticEnvBatch")}


def batched_step_class(fidelity: str):
    """The batched env-step class of ``fidelity`` (:data:`BATCHED_STEP`) or None."""
    if fidelity not in BATCHED_STEP:
        return None
    mod, cls = BATCHED_STEP[fidelity]
    return getattr(importlib.import_module(mod), cls)


def dict_to_flat(action: dict, n: int) -> np.ndarray:
    """Structured action {torque (n,) tau_i / tau in [-1, 1], reconnect (n,) in {0,1,2}} ->
    flat (2n,) float32 of the Box encoding (spec.ACTION_DOC: u_tau = (torque - 1) / 2)."""
    if not isinstance(action, dict) or set(action) != {"torque", "reconnect"}:
        raise InvalidActionError("a dict action needs exactly the keys 'torque' and 'reconnect'")
    tq = np.asarray(action["torque"], dtype=np.float64).reshape(-1)
    rc = np.asarray(action["reconnect"]).reshape(-1)
    if tq.shape[0] != n or rc.shape[0] != n:
        raise InvalidActionError(f"dict action arrays need {n} entries each")
    if not np.all(np.isfinite(tq)):
        raise InvalidActionError("action contains NaN or inf")
    if not np.all(np.isin(rc, (0, 1, 2))):
        raise InvalidActionError(
            "action['reconnect'] entries must be 0 (index), 1 (hold), 2 (release)"
        )
    out = np.empty(2 * n, dtype=np.float32)
    out[0::2] = u_of_torque(tq)
    out[1::2] = np.asarray(RECONNECT_TO_U)[rc.astype(np.int64)]
    return out


def observation_space(n_active: int) -> spaces.Box:
    return spaces.Box(-1.0, 1.0, shape=(n_obs(n_active),), dtype=np.float32)


def action_space(n_active: int, fmt: str = "box") -> spaces.Space:
    if fmt == "dict":
        return spaces.Dict(
            {
                "torque": spaces.Box(-1.0, 1.0, shape=(n_active,), dtype=np.float32),
                "reconnect": spaces.MultiDiscrete(np.full(n_active, 3, dtype=np.int64)),
            }
        )
    return spaces.Box(-1.0, 1.0, shape=(2 * n_active,), dtype=np.float32)


#: keys of ``reset(options=...)``: ``elongation`` (m), the start of the episode
RESET_OPTIONS = ("elongation",)


def start_elongation(opts: EnvOptions, stroke: float, rng, options: dict | None) -> float:
    """Elongation (m) of a new episode: ``options["elongation"]`` if given (in [0, stroke)),
    else 0 or, with ``random_start``, a multiple of dH within the first cycle from ``rng``."""
    if options:
        check_keys("reset options", options, RESET_OPTIONS)
        if "elongation" in options:
            return check_real("options['elongation']", options["elongation"], 0.0, stroke,
                              hi_open=True, unit="m")  # fmt: skip
    if not opts.random_start:
        return 0.0
    H0 = int(rng.integers(0, opts.steps_per_cycle)) * opts.dH
    return min(H0, 0.999 * stroke)


class InterfaceStep:
    """The env step through the :class:`~catomenv.fidelity.base.ActuatorBackend` interface
    (every fidelity; the DEM fidelities' env path): the backend advances one step, then the
    Numba env step (:func:`catomenv.envs.step.finish_copies`) computes reward, termination
    and observation from its :class:`~catomenv.envs.step.Outcome` and
    :class:`~catomenv.envs.step.ModuleView`. Same attributes and methods as a batched step
    with one copy (``obs``, ``res``, ``cnt``, ``H``, ``reset``, ``step``).

    A DEM :class:`~catomenv.errors.InstabilityError` inside the backend's step ends the
    episode (``Outcome.failed``: terminated, reward 0, :attr:`failure` holds the error); the
    backend is valid again after the next reset. The rigid model's force of the paper's rule
    at the new elongation (:func:`catomenv.envs.reference.rule_force`, through its scalar
    kernels :class:`catomenv.envs._rule_force.RuleForce`) is the jam reference
    of the DEM fidelities; the analytic fidelity is its own reference (no jam) and reports
    its own wedging.
    """

    def __init__(self, backend, opts: EnvOptions):
        from .step import env_params, new_counters, new_module_view, new_outcome, new_result

        self.backend, self.opts = backend, opts
        self.ep = env_params(opts, backend)
        n = backend.n_active
        self.cnt, self.res = new_counters(1), new_result(1)
        self.obs = np.zeros((1, n_obs(n)), dtype=np.float32)
        self.out = new_outcome(1)
        self.view = new_module_view(1, n)
        self.H = self.out.H
        self._one = np.ones(1, dtype=np.bool_)
        self._ctl = (np.zeros((1, n)), np.zeros((1, n), dtype=np.int8))
        self._rigid = backend.fidelity == "analytic"
        self._rule = None  # the jam reference (envs/_rule_force.py), made on first use
        self._bound = {}
        #: the InstabilityError that ended the last episode, or None
        self.failure: InstabilityError | None = None
        from .failures import Failures

        #: the failed modules (catomenv.envs.failures)
        self.failures = Failures(opts, 1, n)

    def __getstate__(self) -> dict:
        # bound entry points do not pickle (async vector envs, DEM workers): bind again on
        # use; the jam reference is made again too
        return {**self.__dict__, "_bound": {}, "_rule": None}

    def _call(self, fn, *args) -> None:
        """``fn(*args)`` through its entry point bound on first use
        (:func:`catomenv._numba.bind`: the NamedTuples of the env step are typed once, not
        on every call); the arguments are this object's own arrays, of fixed types."""
        f = self._bound.get(fn)
        if f is None:
            from .._numba import bind

            f = self._bound[fn] = bind(fn, *args)
        f(*args)

    def _observe_state(self) -> None:
        b = self.backend
        # the DEM backends' own (uncopied) module state; every other backend's public one
        ms = b._module_state() if hasattr(b, "_module_state") else b.module_state()
        for key, dst in zip(self.view._fields, self.view):
            dst[0] = ms[key]
        self.H[0] = b.elongation

    def _reference(self) -> None:
        out, b = self.out, self.backend
        if self._rigid:
            out.ref[0], out.wedged[0] = np.nan, getattr(b, "wedged", False)
            return
        if self._rule is None:
            from ._rule_force import RuleForce

            self._rule = RuleForce(b.scene_name, b.scene_params)
        ref = self._rule(out.H[0])
        out.ref[0], out.wedged[0] = ref, not math.isfinite(ref)

    def reset(self, mask, elongations, seed: int | None = None) -> None:
        from .step import observe_copies

        self.failure = None
        self.backend.reset(seed=seed, elongation=float(elongations[0]))
        self._observe_state()
        self._call(observe_copies, self._one, self.H, self.view, self.ep, self.cnt, self.obs)

    def _advance(self) -> tuple[float, bool]:
        """The backend's step under the current controls: (wall force N, moved)."""
        b, o = self.backend, self.opts
        if o.time_mode == "dynamic":
            return b.dynamic_steps(o.control_interval, o.wall_velocity), True
        if o.task == "lift":
            return b.lift_step(o.dH, o.payload)
        return b.quasi_static_step(o.dH), True

    def step(self, actions: np.ndarray) -> None:
        from .step import decode_batch, finish_copies

        b, o, out = self.backend, self.opts, self.out
        torque, mode = self._ctl
        actions = self.failures.apply(actions)
        if actions.dtype == np.float64 and actions.ndim == 2 and actions.flags.c_contiguous:
            self._call(decode_batch, actions, self.ep.tau, torque, mode)
        else:
            decode_batch(actions, self.ep.tau, torque, mode)
        try:
            b.set_controls(torque[0], mode[0])
            w0, H0 = b.torque_work(), b.elongation
            F, moved = self._advance()
        except InstabilityError as exc:
            self.failure = exc
            out.force[0], out.work[0], out.moved[0], out.dH[0] = 0.0, 0.0, False, 0.0
            out.failed[0] = True
            self._call(finish_copies, self._one, out, self.view, self.ep, self.cnt, self.res,
                       self.obs)  # fmt: skip
            return
        out.failed[0] = False
        out.force[0], out.work[0], out.moved[0] = F, b.torque_work() - w0, moved
        out.dH[0] = max(b.elongation - H0, 0.0) if o.time_mode == "dynamic" else o.dH
        self._observe_state()
        self._reference()
        self._call(finish_copies, self._one, out, self.view, self.ep, self.cnt, self.res,
                   self.obs)  # fmt: skip

    def module_info(self) -> dict[str, np.ndarray]:
        """Per-module state of the last step (copy 0): :data:`.spec.MODULE_INFO`."""
        from .step import module_info

        v = self.view
        return module_info(self._bound, v.status[0], v.contact_force[0], v.attachment[0],
                           v.sliding[0])  # fmt: skip


#: the fidelities that take the DEM keyword arguments (catomenv.defaults.DEM_KWARGS)
DEM_FIDELITIES = ("elastic", "rigid-frames")
#: keyword arguments of the env classes' signatures that are not options of EnvOptions or
#: the scene: the DEM fidelities' (DEM_KWARGS) and the rigid-frames one (RIGID_FRAMES)
_DEM_ONLY = {**{k: DEM_FIDELITIES for k in DEM_KWARGS},
             **{k: ("rigid-frames",) for k in RIGID_FRAMES}}  # fmt: skip
#: env class -> {parameter: default} of its __init__ (keyword arguments only)
_SIGNATURES: dict[type, dict] = {}


def signature_defaults(cls) -> dict:
    """{name: default} of the keyword-only arguments of env class ``cls``'s ``__init__``
    (``render_mode``, the private ``_via_interface`` and ``**unknown`` left out)."""
    d = _SIGNATURES.get(cls)
    if d is None:
        d = _SIGNATURES[cls] = {
            k: p.default for k, p in inspect.signature(cls.__init__).parameters.items()
            if p.kind is p.KEYWORD_ONLY and k != "_via_interface"
        }  # fmt: skip
    return d


def env_kwargs(cls, values: dict) -> dict:
    """The keyword arguments of env class ``cls`` (``values``: its ``__init__``'s locals())
    for :class:`CatomEnv`: every one, except a fidelity-specific one (the DEM kwargs, the
    rigid-frames ``cull``) left at its default under a fidelity that does not take it, so
    the analytic fidelity still refuses a DEM kwarg that is given (a value not the
    default). ``values["unknown"]`` (the signature's ``**unknown``) must be empty: else an
    :class:`~catomenv.errors.UnknownOptionError` (a ConfigError and a TypeError) names
    each unknown keyword and the allowed ones."""
    if values.get("unknown"):
        check_keys(f"{cls.__name__} keyword arguments", values["unknown"],
                   ("render_mode", *signature_defaults(cls)))  # fmt: skip
    fid = values["fidelity"]
    out = {}
    for k, d in signature_defaults(cls).items():
        v = values[k]
        if k in _DEM_ONLY and fid not in _DEM_ONLY[k] and (
            v is d or (isinstance(v, (bool, int, float, str)) and type(v) is type(d) and v == d)
        ):
            continue
        out[k] = v
    return out


class CatomEnv(gym.Env):
    """Base class: one actuator scene behind an ActuatorBackend (see COMMON_DOC).

    The env step is :class:`catomenv.envs.batched.AnalyticEnvBatch` (one copy) for the
    analytic fidelity and :class:`InterfaceStep` for the others; both end in the same Numba
    env step (:mod:`catomenv.envs.step`). ``_via_interface=True`` (private, for tests)
    forces :class:`InterfaceStep`.
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 30}
    scene = ""

    def __init__(self, render_mode: str | None = None, *, _via_interface: bool = False,
                 **kwargs):  # fmt: skip
        if render_mode is not None:
            check_choice("render_mode", render_mode, self.metadata["render_modes"])
        self.render_mode = render_mode
        opts, scene_kw = EnvOptions.from_kwargs(kwargs)
        self.backend = b = make_backend(self.scene, opts.fidelity, **scene_kw)
        #: solver="implicit" at a DEM fidelity: info["solver"] carries its evidence
        self._implicit = getattr(getattr(getattr(self.backend, "driver", None), "approach",
                                         None), "solver", "relax") == "implicit"
        self.opts = opts = opts.resolve(b)
        self.n_active = b.n_active
        self.observation_space = observation_space(b.n_active)
        self.action_space = action_space(b.n_active, opts.action_format)
        batched = None if _via_interface else batched_step_class(opts.fidelity)
        self._step = batched(b, opts) if batched is not None else InterfaceStep(b, opts)
        self._act = np.zeros((1, 2 * b.n_active))
        self._one = np.ones(1, dtype=np.bool_)
        self._H0 = np.zeros(1)
        self._F = 0.0
        self._jammed = False
        self._renderer = None
        self._ended = "not reset"

    @property
    def max_steps(self) -> int:
        """Steps before truncation (the env's own limit; ``spec.max_episode_steps`` of
        ``gym.make``)."""
        return self.opts.max_steps

    @property
    def lift_capacity(self) -> float | None:
        """N: the largest payload the paper's rule lifts over the whole stroke in the rigid
        model (:func:`catomenv.envs.reference.lift_capacity`); None for ``push``."""
        return self.opts.capacity

    @property
    def observation_structure(self) -> dict[str, np.ndarray]:
        """Named indices of the flat observation (see :func:`.spec.observation_structure`)."""
        return observation_structure(self.n_active)

    # -- gym API ---------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start an episode (see COMMON_DOC, Starting State); ``options={"elongation": m}``
        starts it at that elongation (m, in [0, stroke)); other keys are refused. The info
        has every key of a step's info (of the same types): reward, force and work 0,
        ``moved`` False, the flags and per-module arrays of the start state."""
        super().reset(seed=seed)
        self._H0[0] = start_elongation(self.opts, self.backend.stroke, self.np_random, options)
        s = self._step
        s.failures.draw(0, self.np_random)
        s.reset(self._one, self._H0, seed=seed)
        self._F, self._jammed = 0.0, False
        self._ended = ""
        obs = s.obs[0].copy()
        # every key of a step's info, of the same types: nothing happened yet (no force,
        # no work, no reward), the flags as the first observation has them
        g = N_MODULE_FEATURES * self.n_active
        info = self._info(0.0, 0.0, 0.0, 0.0, False, bool(obs[g + JAMMED] > 0.5),
                          bool(obs[g + WEDGED] > 0.5), solved=False)  # fmt: skip
        if s.failures.enabled:  # reset only: the modules failed in this episode
            info["failed_modules"] = np.flatnonzero(s.failures.mask[0])
        return obs, info

    def _info(self, rf: float, re: float, F: float, work: float, moved: bool, jammed: bool,
              wedged: bool, solved: bool = True) -> dict:  # fmt: skip
        """The info of a step (and, with the reset's values, of a reset): COMMON_DOC."""
        info = {
            "reward_force": rf,
            "reward_energy": re,
            "force": F,
            "force_per_module": F / self.n_active,
            "torque_work": work,
            "elongation": float(self._step.H[0]),
            "moved": moved,
            "jammed": jammed,
            "wedged": wedged,
            **self._step.module_info(),
        }
        if self._implicit:  # the implicit solver's evidence of the step's last increment
            st = self.backend.solver_stats if solved else None
            info["solver"] = st if st is not None else _no_solve()
        return info

    @property
    def failed_mask(self) -> np.ndarray:
        """(n_active,) bool: the modules failed in this episode (``failed_modules``,
        :mod:`catomenv.envs.failures`); all False without failures."""
        m = self._step.failures.mask
        return np.zeros(self.n_active, dtype=np.bool_) if m is None else m[0].copy()

    def _flat_action(self, action) -> np.ndarray:
        if self.opts.action_format == "dict":
            return dict_to_flat(action, self.n_active)
        a = np.asarray(action)
        if a.shape != (2 * self.n_active,):
            raise InvalidActionError(
                f"action must have shape ({2 * self.n_active},), got {a.shape}"
            )
        return a

    def step(self, action):
        if self._ended:
            raise ResetNeeded(
                "step() called before reset()" if self._ended == "not reset" else
                f"step() called after the episode ended ({self._ended}); call reset()"
            )  # fmt: skip
        a = self._flat_action(action)
        if not np.isfinite(a).all():
            raise InvalidActionError(
                "action contains NaN or inf; allowed: finite values in [-1, 1]"
            )
        s = self._step
        self._act[0] = a
        s.step(self._act)
        res = s.res
        rf, re = float(res.rforce[0]), float(res.renergy[0])
        F = self._F = float(res.force[0])
        self._jammed = bool(res.jammed[0])
        term, trunc = bool(res.term[0]), bool(res.trunc[0])
        info = self._info(rf, re, F, float(res.work[0]), bool(res.moved[0]),
                          bool(res.jammed[0]), bool(res.wedged[0]))  # fmt: skip
        failure = getattr(s, "failure", None)
        if failure is not None:
            info["instability"] = str(failure)
        if term or trunc:
            info["episode_end"] = self._ended = END_CAUSES[int(res.cause[0])]
        if self.render_mode == "human":
            self.render()
        return s.obs[0].copy(), rf + re, term, trunc, info

    def render(self):
        if self.render_mode is None:
            return None
        from .render import render_frame

        frame = render_frame(self.backend, self._F, self._jammed)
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
