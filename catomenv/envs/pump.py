"""``catomenv/PumpActuator-v1``: the pump actuator with counter-rotating modules (M-III)."""

from __future__ import annotations

from ..defaults import BACKEND_SCENE, RIGID_FRAMES, env_dem_defaults
from .core import COMMON_DOC, VERSION_HISTORY, CatomEnv, env_kwargs
from .spec import EnvOptions

_SCENE = BACKEND_SCENE["pump"]
_DEM = env_dem_defaults("pump")


class PumpActuatorEnv(CatomEnv):
    __doc__ = (
        """Pump actuator with counter-rotating modules (Sec. 2.3.2, Figs. 5-6): a single
    column of ``N_z`` active modules (module 0 at the bottom, ``N_z - 1`` pushes the wall).

    ## Description

    Consecutive modules are attached to opposite walls and rotate in opposite directions
    (mechanism M-III); forces accumulate up the column (Eq. (25)) and the top module pushes
    the wall, ``F = f_III(h)`` of Eq. (26) with ``h`` of Eq. (7) and each module's own
    torque in Eq. (25). With the zero action (the paper's rule) the wall force is exactly
    Eq. (6) (``catomenv.analytic.pump_force``). A module cut off from the wall (it or a module
    above it stuck or released) contributes nothing and does no work. The column never
    deactivates: the episode's full extension is ``n_cycles`` cycles of 2r.
"""
        + COMMON_DOC
        + """
    ## Scene Arguments

    * ``Nz`` (1-512, default 10), ``n_cycles`` (stroke in cycles of 2r, 1-10000 analytic,
      1-512 DEM, default 2).
    * ``mu`` ([0, 2], default 0.04, the configs' range; below mu-bar = 0.316 no wedging,
      Appendix A.2.1; above it the rigid model can wedge -- no finite equilibrium of
      Eq. (25) -- and the analytic fidelity then counts no force from the wedged module up
      and sets ``wedged``; the DEM column jams there, 0.05-0.09 tau/r per module at mu =
      0.7 and 1), ``E`` (Pa, ignored by the analytic fidelity), ``r`` (m), ``tau`` (N m),
      ``force_cap`` (tau/r per module, analytic only).
    * Lift capacity at the defaults (Nz = 10, mu = 0.04): 0.420 n tau/r (the default
      payload 0.336 n tau/r); at mu = 0.2: 0.190.
    * Elastic vs rigid: at mu >= 0.2 the elastic column jams in the second cycle under the
      paper's rule (idle modules, ``jammed``; docs/rl.md).

    """
        + VERSION_HISTORY
    )
    scene = "pump"

    def __init__(
        self,
        render_mode: str | None = None,
        *,
        # env options (catomenv.envs.spec.EnvOptions; defaults: catomenv.defaults.ENV)
        fidelity: str = EnvOptions.fidelity,
        task: str = EnvOptions.task,
        dH: float | None = EnvOptions.dH,
        payload: float | None = EnvOptions.payload,
        w_energy: float = EnvOptions.w_energy,
        time_mode: str = EnvOptions.time_mode,
        control_interval: int = EnvOptions.control_interval,
        wall_velocity: float = EnvOptions.wall_velocity,
        max_steps: int | None = EnvOptions.max_steps,
        stall_limit: int = EnvOptions.stall_limit,
        random_start: bool = EnvOptions.random_start,
        action_format: str = EnvOptions.action_format,
        observation: str = EnvOptions.observation,
        failed_modules: float | list[int] | None = EnvOptions.failed_modules,
        failed_bond: str = EnvOptions.failed_bond,
        # the scene (catomenv.defaults.BACKEND_SCENE["pump"])
        Nz: int = _SCENE["Nz"].default,
        n_cycles: int = _SCENE["n_cycles"].default,
        mu: float = _SCENE["mu"].default,
        E: float = _SCENE["E"].default,
        r: float = _SCENE["r"].default,
        tau: float = _SCENE["tau"].default,
        force_cap: float = _SCENE["force_cap"].default,
        # DEM fidelities only (catomenv.defaults.DEM_KWARGS, env_dem_defaults)
        ks_ratio: float = _DEM["ks_ratio"],
        damping: float = _DEM["damping"],
        dt_safety: float = _DEM["dt_safety"],
        mass: float = _DEM["mass"],
        creep_s0: float = _DEM["creep_s0"],
        creep_steps: int = _DEM["creep_steps"],
        creep_profile: str = _DEM["creep_profile"],
        unbalanced_tol: float = _DEM["unbalanced_tol"],
        force_rtol: float = _DEM["force_rtol"],
        speed: float = _DEM["speed"],
        max_relax_steps: int = _DEM["max_relax_steps"],
        weak_strength: float | None = _DEM["weak_strength"],
        solver: str = _DEM["solver"],
        implicit_tol: float = _DEM["implicit_tol"],
        implicit_substeps: int = _DEM["implicit_substeps"],
        implicit_max_depth: int = _DEM["implicit_max_depth"],
        # rigid-frames only
        cull: bool = RIGID_FRAMES["cull"].default,
        _via_interface: bool = False,
        **unknown,
    ):
        super().__init__(render_mode, _via_interface=_via_interface,
                         **env_kwargs(PumpActuatorEnv, locals()))  # fmt: skip
