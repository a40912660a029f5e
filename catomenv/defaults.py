"""One home for every numerical default and range check (SI units throughout).

Read by the YAML configs (:mod:`catomenv.config`), the measurement programs
(:class:`catomenv.measure.quasistatic.Approach` and ``QuasiStaticDriver``), the scene
builders (:mod:`catomenv.scenes`), the backends (:mod:`catomenv.fidelity`) and the
environments (:mod:`catomenv.envs`). Each parameter is one :class:`Param` row: its default,
its allowed range and its unit; :meth:`Param.check` raises a ConfigError that names the
parameter and the range (:mod:`catomenv.validation`).

Tables:

* :data:`MODULE`, :data:`ACTUATION` -- the module's material and torque (config sections
  ``module`` and ``actuation``, the builders' and the backends' keyword arguments);
* :data:`SCENE` -- the config section ``scene`` (sizes of the paper's scenes);
* :data:`DEM` -- the integrator (config section ``dem``);
* :data:`PROGRAM` -- the quasi-static loading program of Sec. 4.1, Fig. 7 (config section
  ``program`` and :class:`~catomenv.measure.quasistatic.Approach`);
* :data:`BACKEND_SCENE` -- the scene keyword arguments of every fidelity's backend (the
  envs' scene kwargs), :data:`DEM_SCENE_LIMITS` -- where the DEM fidelities allow less;
* :data:`ENV_DEM` -- the DEM settings of the env backends (elastic, rigid-frames), per
  scene, where they differ from the measurement defaults;
* :data:`ENV` -- the environments' options.

Where two consumers use different values on purpose, both are here, named, with the
reason (``ENV_DEM``, ``DEM_SCENE_LIMITS``, the per-scene ``mu`` of ``BACKEND_SCENE``).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from .errors import ConfigError
from .validation import check_choice, check_int, check_keys, check_real

#: the paper's module (Sec. 4): radius (m), actuation torque (N m), mass (kg)
R_MODULE = 65e-6
TAU_MODULE = 16e-12
MASS_MODULE = 0.69e-9


@dataclass(frozen=True)
class Param:
    """One parameter: ``default``, allowed range and unit.

    ``kind``: ``"real"`` (finite float in [lo, hi], ends open with ``lo_open``/``hi_open``;
    None = unbounded), ``"int"`` (integer in [lo, hi]), ``"choice"`` (one of ``choices``)
    or ``"bool"``.
    """

    default: Any
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    unit: str = ""
    kind: str = "real"
    choices: tuple = ()

    def check(self, name: str, value: Any) -> Any:
        """``value`` validated (ConfigError naming ``name`` and the allowed range)."""
        if self.kind == "real":
            return check_real(name, value, self.lo, self.hi, lo_open=self.lo_open,
                              hi_open=self.hi_open, unit=self.unit)  # fmt: skip
        if self.kind == "int":
            return check_int(name, value, self.lo, self.hi)
        if self.kind == "choice":
            return check_choice(name, value, self.choices)
        if not isinstance(value, (bool, np.bool_)):
            raise ConfigError(f"{name} must be True or False, got {value!r}")
        return bool(value)

    def get(self, kw: Mapping, key: str, prefix: str = "") -> Any:
        """``kw[key]`` (or the default) validated under the name ``prefix + key``."""
        return self.check(prefix + key, kw.get(key, self.default))


def _real(default, lo=None, hi=None, unit="", lo_open=False, hi_open=False) -> Param:
    return Param(default, lo, hi, lo_open, hi_open, unit)


def _int(default, lo=None, hi=None) -> Param:
    return Param(default, lo, hi, kind="int")


def _choice(default, choices) -> Param:
    return Param(default, kind="choice", choices=tuple(choices))


#: choices shared by several tables (catomenv.config re-exports them)
CREEP_PROFILES = ("linear", "smooth")
DEACTIVATIONS = ("release", "remove")
#: how one quasi-static increment reaches its equilibrium: "relax" (damped explicit DEM
#: steps, the program of Sec. 4.1 as Yade runs it) or "implicit" (Newton-Raphson on the
#: same contact law, catomenv.measure.implicit)
SOLVERS = ("relax", "implicit")
PROGRAM_KINDS = ("lifting", "lifting_yield")

# ---------------------------------------------------------------------------- the module
MODULE = {
    # kn = E r (Yade's Ip2); below 1e5 Pa the overlaps reach the radius, above 1e12 Pa the
    # time step falls below 1e-12 s
    "E": _real(100e6, 1e5, 1e12, "Pa"),
    # Coulomb friction coefficient (tan of the friction angle); the configs allow up to 2,
    # the backends' scene kwargs less (BACKEND_SCENE)
    "mu": _real(0.0, 0.0, 2.0),
    # ks/kn (Yade's 'poisson')
    "ks_ratio": _real(0.3, 0.0, 1.0, lo_open=True),
    "mass": _real(MASS_MODULE, 0.0, None, "kg", lo_open=True),
    # module radius: from a nanometre to a metre
    "r": _real(R_MODULE, 1e-9, 1.0, "m", lo_open=True),
}
#: the MODULE defaults as keyword defaults (scene builders)
E_MODULE, MU_MODULE, KS_RATIO = (MODULE[k].default for k in ("E", "mu", "ks_ratio"))
ACTUATION = {
    # the torque of every active module: up to 1e5 times the paper's
    "tau": _real(TAU_MODULE, 0.0, 1e-6, "N m", lo_open=True),
}

# ----------------------------------------------------------------------- config: scene
SCENE = {
    # square: modules between the planes (>= 2); pump: active modules in the column (>= 1)
    "Nz": _int(8, 1, 512),
    "Nx": _int(2, 1, 64),
    "column_below": _int(2, 1, 64),
    "column_above": _int(2, 1, 512),
}
#: smallest Nz of a square actuator (the pump's is SCENE["Nz"].lo = 1)
SQUARE_MIN_NZ = 2

# ------------------------------------------------------------------- config: dem, program
DEM = {
    # Cundall local damping (Yade's NewtonIntegrator)
    "damping": _real(0.3, 0.0, 0.95),
    # dt = dt_safety * the critical (P-wave) time step; the shipped scene configs use 0.8
    # (0.9 for the primitives), the env backends 0.8 (ENV_DEM)
    "dt_safety": _real(0.5, 0.0, 1.0, lo_open=True),
    # density scaling (quasi-static forces unchanged)
    "mass_scale": _real(1.0, 1e-3, 1e6),
}
PROGRAM = {
    "kind": _choice("lifting_yield", PROGRAM_KINDS),
    # measured elongations, units of r (dH_end_r >= dH_start_r is checked by the config)
    "dH_start_r": _real(0.0, 0.0, 1e4),
    "dH_end_r": _real(8.0, 0.0, 1e4),
    "n_points": _int(81, 1, 100000),
    # yield program: wall moved back by back_r * r
    "back_r": _real(0.002, 0.0, 1.0, lo_open=True),
    # wall speed of the fast move (A-B)
    "speed": _real(0.05, 0.0, 100.0, "m/s", lo_open=True),
    # final approach: length in units of s0 = tau / (ks r), steps, velocity profile. The
    # default profile is the constant-speed one, so that a config that does not name it
    # keeps the program it was measured with; every shipped scene config and the env
    # backends (ENV_DEM) use "smooth" (about 50x more accurate on M-I at mu = 0.2)
    "creep_s0": _real(2.5, 0.0, 1e6),
    "creep_steps": _int(3000, 1, 10**8),
    "creep_profile": _choice("linear", CREEP_PROFILES),
    # equilibrium: unbalanced-force ratio below unbalanced_tol and a relative wall-force
    # change below force_rtol between two checks check_every steps apart
    "unbalanced_tol": _real(1e-4, 0.0, 1.0, lo_open=True),
    "force_rtol": _real(1e-4, 0.0, 1.0, lo_open=True),
    "check_every": _int(100, 1, 10**7),
    # relaxation budget per phase, steps (then flagged not converged)
    "max_relax_steps": _int(200000, 1, 10**9),
    # C-D: steps over which the wall force is averaged, and the samples taken in them
    "average_steps": _int(100, 1, 10**7),
    "average_samples": _int(10, 1, 10**7),
    # smooth profile: steps per piecewise-constant velocity
    "creep_chunk": _int(50, 1, 10**6),
    # a module past the end of its line: release (a free sphere) | remove (Eq. (1))
    "deactivation": _choice("release", DEACTIVATIONS),
    # the equilibrium of an increment: damped relaxation (the settings above) or solved
    # directly (the implicit_* settings below; catomenv.measure.implicit)
    "solver": _choice("relax", SOLVERS),
    # implicit: scaled max-norm of the out-of-balance loads to reach (force over the mean
    # contact force, torque over mean force x radius), sub-increments per increment,
    # Newton iterations per sub-increment, halvings of a failing sub-increment before the
    # fallback to the relaxation. 8 halvings (pieces down to 1/256 of a sub-increment):
    # the fallback's fast move then covers only the rest of the sub-increment from next
    # to the event (a reconnection); with 1 it moved a module onto its new partners with
    # an overlap that its new weak bonds keep as a self-stress, which locked the pump
    # Nz = 4 (mu = 0.3) at its dead centre. Near mu-bar 8 halvings are nearer the rigid
    # model than 1 on three of four pumps and farther on one; no setting converges on all
    # four (the measured returns: docs/guides/fidelity.md)
    "implicit_tol": _real(1e-5, 0.0, 0.1, lo_open=True),
    "implicit_substeps": _int(1, 1, 10000),
    "implicit_max_iter": _int(12, 1, 10000),
    "implicit_max_depth": _int(8, 0, 20),
    # the self-checking program (catomenv.measure.adaptive): relative force tolerance of
    # every point (0: the fixed program, no diagnostics); how many re-approaches of its
    # end state and then how many slower re-measurements a flagged point may get; and its
    # step budget, a multiple of its first measurement.
    # Chosen so that the shipped configs converge at the paper's mu (up to 0.5): measured
    # in docs/reproduction.md ("Self-checking measurement")
    "tolerance": _real(0.01, 0.0, 1.0),
    "reapproaches": _int(2, 0, 20),
    "max_refinements": _int(4, 0, 20),
    "refine_budget": _real(40.0, 1.0, 1e6),
}
#: refinement level k of a flagged point (catomenv.measure.adaptive.Refinement): move
#: speed x speed_factor^k, final approach length and steps x creep_factor^k, equilibrium
#: tolerances x tol_factor^k (a 4x slower move per level: the locks of the fast program
#: of issue 15 went at 16-64x slower moves, matching Yade's 40 000-step moves)
REFINEMENT = {
    "speed_factor": _real(0.25, 0.0, 1.0, lo_open=True),
    "creep_factor": _real(2.0, 1.0, 100.0),
    "tol_factor": _real(0.3, 0.0, 1.0, lo_open=True),
    # re-approach of a flagged point's end state: the wall backs off this many final
    # approaches (creep lengths) and creeps back over them (catomenv.measure.adaptive)
    "back_creeps": _real(3.0, 1.0, 1000.0),
    # ... accepted when its diagnostics are clean at this fraction of the tolerance: the
    # friction deficit bounds the force error only to order one (Fig. 8, yield at 7.2 r:
    # a re-approach with deficit 0.77 % was 3.2 % off Eq. (1), the slower increment 0.5 %)
    "reapproach_tol_factor": _real(0.25, 0.0, 1.0, lo_open=True),
}
#: thresholds of the per-point diagnostics (catomenv.measure.diagnose, .equilibrium):
#: a frictional contact with |Fs|/(mu Fn) >= 1 - sliding_tol slides; contacts with
#: Fn < fn_floor tau/r are not counted; relative singular-value threshold of the null space
#: of the equilibrium matrix; |N^T w|/|w| below unique_rtol: the wall force is unique
DIAGNOSTICS = {
    "sliding_tol": _real(0.02, 0.0, 1.0),
    "fn_floor": _real(1e-3, 0.0, 1.0),
    "rank_rtol": _real(1e-9, 0.0, 1.0, lo_open=True),
    "unique_rtol": _real(1e-6, 0.0, 1.0, lo_open=True),
}
#: PROGRAM keys that are measurement settings of one increment
#: (:class:`catomenv.measure.quasistatic.Approach`), the rest describe the program's points
APPROACH_KEYS = ("speed", "creep_s0", "creep_steps", "unbalanced_tol", "force_rtol",
                 "check_every", "max_relax_steps", "average_steps", "average_samples",
                 "creep_profile", "creep_chunk", "deactivation", "solver", "implicit_tol",
                 "implicit_substeps", "implicit_max_iter", "implicit_max_depth")  # fmt: skip

# ---------------------------------------------------------------- backends' scene kwargs
#: Eq. (16) is capped at force_cap * tau / r per module (the alignment singularity); the
#: analytic fidelity only, the DEM fidelities accept and ignore it
FORCE_CAP = _real(20.0, 1.0, 1e6)
_COMMON = {"E": MODULE["E"], "r": MODULE["r"], "tau": ACTUATION["tau"], "force_cap": FORCE_CAP}
#: the backends' mu: [0, 1] for the M-I scenes; [0, 2] for the pump, the configs' range
#: (MODULE["mu"]). Above mu-bar = 0.316 (Appendix A.2.1) the rigid model of the pump can
#: wedge (a non-positive denominator of Eq. (25): catomenv.analytic's inf); the analytic
#: backend's column then locks (no force from the wedged module up, m3_pump.m3_forces) and the
#: envs set their ``wedged`` flag (catomenv.envs.spec)
MU_M1 = _real(0.1, 0.0, 1.0)
MU_PUMP = _real(0.04, 0.0, 2.0)
BACKEND_SCENE = {
    "square": {"Nz": _int(8, SQUARE_MIN_NZ, 512), "Nx": SCENE["Nx"],
               "window": _int(1, 1, 2), "mu": MU_M1, **_COMMON},  # fmt: skip
    # reattachments before the last fixed module of the line
    "primitive": {"n_reattach": _int(1, 0, 10000), "mu": MU_M1, **_COMMON},
    # stroke in cycles of 2r
    "pump": {"Nz": _int(10, 1, 512), "n_cycles": _int(2, 1, 10000), "mu": MU_PUMP, **_COMMON},
}
#: the DEM fidelities build n_reattach (pump: n_cycles + 1) fixed modules above the start:
#: at least one to roll onto, at most the lattices' 512 (as Nz)
DEM_SCENE_LIMITS = {"n_reattach": (1, 512), "n_cycles": (1, 512)}

# ----------------------------------------------------------------------- bond strengths
#: Strength of a weak (active, electrostatic) connection, N, in tension and in shear
#: (Yade's normalCohesion and shearCohesion times r^2, catomenv.physics.MaterialTable).
#: Sec. 2: "The maximum force of cohesion between two such modules is several uN, which is
#: enough to hold about 1000 modules aligned vertically (a 13 cm-high column)": the weight
#: of 1000 modules of 0.69 ug, 1000 * 0.69e-9 kg * 9.81 m/s^2 = 6.77 uN (27.5 tau/r).
WEAK_BOND_STRENGTH = 1000 * MASS_MODULE * 9.81
#: strong (fixed) connections: Sec. 1, electropermanent magnets, "their connection strength
#: can be several times greater" -- three times the weak one (20.3 uN, 82.6 tau/r)
STRONG_TO_WEAK = 3.0
#: The envs' DEM backends (elastic, rigid-frames) give their bonds these physical strengths
#: by default (``weak_strength`` kwarg, N; strong = STRONG_TO_WEAK x weak): a held weak bond
#: under load breaks and the module is released, instead of stretching without limit. The
#: measurement configs and programs keep the paper's setting (Sec. 3.2, Remark: "the
#: cohesion parameters are set high enough to prevent contact breaking"): unbreakable
#: bonds (``weak_strength=None`` in an env), so the reproduced figures do not move. Under
#: the paper's fixed schedule the weak bonds of the env scenes carry at most 9 tau/r (pump
#: Nz = 10, mu = 0.04), 23 tau/r (mu = 0.2) and 27.1 tau/r of shear (mu = 0.3, jammed), the
#: square 4x1 and 8x2 at most 2.5 tau/r: below the strength (docs/rl.md, "Bond strength").
BOND_STRENGTH_ENV = WEAK_BOND_STRENGTH

#: DEM keyword arguments of the env backends (elastic, rigid-frames): the module, the
#: integrator, one increment of the program and the bonds' strength
DEM_KWARGS = ("ks_ratio", "damping", "dt_safety", "mass", "creep_s0", "creep_steps",
              "creep_profile", "unbalanced_tol", "force_rtol", "speed",
              "max_relax_steps", "weak_strength", "solver", "implicit_tol",
              "implicit_substeps", "implicit_max_depth")  # fmt: skip
#: their defaults where they differ from MODULE, DEM and PROGRAM, per scene ("all": every
#: scene). As the shipped scene configs: the smooth final approach and dt_safety = 0.8;
#: square: creep_s0 = 10 and tolerances 1e-3 (the elastic frames' compliance, see
#: measure.quasistatic.creep_factor), pump: speed 0.5 m/s and creep_s0 = 30. Not as the
#: configs: the relaxation budget is 30000 steps per phase (an env step's cost; a
#: structure without load -- every torque zero or every module released -- has no
#: meaningful unbalanced-force ratio and would run into any budget; loaded scenes converge
#: within it, the 10-module pump in < 15000 steps per increment) and the pump keeps the
#: tolerances 1e-4 (its configs: 1e-3).
ENV_DEM = {
    "all": {"creep_profile": "smooth", "dt_safety": 0.8, "max_relax_steps": 30000},
    "square": {"creep_s0": 10.0, "unbalanced_tol": 1e-3, "force_rtol": 1e-3},
    "pump": {"speed": 0.5, "creep_s0": 30.0},
    "primitive": {},
}
#: the rigid-frames env backend's own keyword argument: drop the fixed modules out of reach
#: of the stroke (catomenv.fidelity.rigid_frames)
RIGID_FRAMES = {"cull": Param(True, kind="bool")}
#: the env backends' ranges where they are narrower than PROGRAM's (a budget below 100
#: steps is less than one equilibrium check of the default check_every)
ENV_DEM_LIMITS = {"max_relax_steps": (100, 10**9)}


#: the weak connections' strength of the env backends, N (None: unbreakable, the paper's
#: simulation setting); strong ones STRONG_TO_WEAK times it
WEAK_STRENGTH = _real(BOND_STRENGTH_ENV, 0.0, 1.0, "N", lo_open=True)


def _dem_param(name: str) -> Param:
    if name == "weak_strength":
        return WEAK_STRENGTH
    for table in (MODULE, DEM, PROGRAM):
        if name in table:
            return table[name]
    raise KeyError(name)


def env_dem_defaults(scene: str) -> dict[str, Any]:
    """Default DEM keyword arguments of an env backend of ``scene`` (see :data:`ENV_DEM`)."""
    out = {k: _dem_param(k).default for k in DEM_KWARGS}
    out.update(ENV_DEM["all"])
    out.update(ENV_DEM[scene])
    return out


def backend_kwargs(scene: str, kw: Mapping, dem: bool = False) -> dict[str, Any]:
    """Validated scene keyword arguments of a backend (defaults filled in).

    ``dem``: the DEM fidelities' kwargs (also :data:`DEM_KWARGS`, and the
    :data:`DEM_SCENE_LIMITS`); else the analytic fidelity's. Unknown keys are refused by
    name, every value is range-checked (ConfigError naming the kwarg and its range).
    """
    check_choice("scene", scene, BACKEND_SCENE)
    table = BACKEND_SCENE[scene]
    allowed = tuple(table) + (DEM_KWARGS if dem else ())
    check_keys(f"{scene} scene kwargs" + (" (DEM)" if dem else ""), kw, allowed)
    out = {k: p.get(kw, k) for k, p in table.items()}
    if not dem:
        return out
    for k, (lo, hi) in DEM_SCENE_LIMITS.items():
        if k in out:
            out[k] = check_int(k, out[k], lo, hi)
    dflt = env_dem_defaults(scene)
    for k in DEM_KWARGS:
        p = _dem_param(k)
        if k in ENV_DEM_LIMITS:
            p = Param(p.default, *ENV_DEM_LIMITS[k], kind=p.kind)
        v = kw.get(k, dflt[k])
        out[k] = None if (k == "weak_strength" and v is None) else p.check(k, v)
    return out


# ------------------------------------------------------------------------ environments
#: steps per cycle of 2r at the default wall increment (dH = 2r / ENV_STEPS_PER_CYCLE)
ENV_STEPS_PER_CYCLE = 32
#: default lift payload: this fraction of the scene's lift capacity, the minimum over the
#: stroke of the rigid model's force under the paper's rule (catomenv.envs.reference), so
#: that the fixed schedule lifts it over the whole stroke and a policy has room above it
ENV_PAYLOAD_FRACTION = 0.8
#: default max_steps = ceil(ENV_MAX_STEPS_FACTOR[task] * n_stroke) + stall_limit, n_stroke
#: the steps that cover the stroke (quasi-static: stroke / dH; dynamic: stroke / (v
#: control_interval dt)). A push episode moves the wall every step; a lift episode may
#: stall, hence twice the steps
ENV_MAX_STEPS_FACTOR = {"push": 1.0, "lift": 2.0}
#: |reward_force| <= ENV_REWARD_BOUND and reward_energy >= -w_energy ENV_REWARD_BOUND
#: (units of tau/r per module): far above what any scene's physics reaches under the paper's
#: schedule (the analytic model caps a module at force_cap = 20; the DEM primitive peaks at
#: 55 tau/r at its alignment point; a held weak bond breaks at 27.5 tau/r), so it only
#: bounds what no physical state should give (an unstable or exotic DEM state)
ENV_REWARD_BOUND = 100.0
ENV = {
    "task": _choice("push", ("push", "lift")),
    # wall increment per step (m): (0, r]; None: 2r / ENV_STEPS_PER_CYCLE
    "dH": _real(None, 0.0, None, "m", lo_open=True),
    # lift payload (N) >= 0; None: ENV_PAYLOAD_FRACTION * the scene's lift capacity
    "payload": _real(None, 0.0, None, "N"),
    "w_energy": _real(0.0, 0.0, 1e3),
    "time_mode": _choice("quasi_static", ("quasi_static", "dynamic")),
    # DEM steps per env step (dynamic time mode)
    "control_interval": _int(1000, 1, 10**9),
    # wall speed of the dynamic time mode: at 1e-3 m/s the Cundall-damped DEM modules of
    # the primitive and the pump cannot keep up with the wall and lose contact
    "wall_velocity": _real(1e-4, 0.0, 10.0, "m/s", lo_open=True),
    # None: ceil(ENV_MAX_STEPS_FACTOR[task] * n_stroke) + stall_limit
    "max_steps": _int(None, 1, 10**9),
    "stall_limit": _int(8, 1, 10**6),
    "random_start": Param(False, kind="bool"),
    "action_format": _choice("box", ("box", "dict")),
    # per-catom observation of the multi-agent views (catomenv.envs.neighbourhood):
    # "global" = own row + globals + position i/(n-1); "local" = own row, the neighbours'
    # rows, the wall force where the module touches the wall (size-independent);
    # "local_progress" = "local" + the stroke's progress Delta H / stroke
    "observation": _choice("global", ("global", "local", "local_progress")),
    # failed modules: None (none), a fraction in [0, 1) drawn at every reset, or a list of
    # module indices in [0, n_active) (EnvOptions checks the list); a failed module
    # applies no torque and keeps ("hold") or releases ("release") its weak bond
    "failed_modules": _real(None, 0.0, 1.0, hi_open=True),
    "failed_bond": _choice("hold", ("hold", "release")),
}


__all__ = [
    "Param",
    "R_MODULE",
    "TAU_MODULE",
    "MASS_MODULE",
    "MODULE",
    "E_MODULE",
    "MU_MODULE",
    "KS_RATIO",
    "ACTUATION",
    "SCENE",
    "DEM",
    "PROGRAM",
    "APPROACH_KEYS",
    "BACKEND_SCENE",
    "DEM_SCENE_LIMITS",
    "DEM_KWARGS",
    "ENV_DEM",
    "ENV_DEM_LIMITS",
    "RIGID_FRAMES",
    "ENV",
    "ENV_PAYLOAD_FRACTION",
    "ENV_MAX_STEPS_FACTOR",
    "ENV_REWARD_BOUND",
    "WEAK_BOND_STRENGTH",
    "STRONG_TO_WEAK",
    "BOND_STRENGTH_ENV",
    "backend_kwargs",
    "env_dem_defaults",
]
