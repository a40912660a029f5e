"""``catomenv/SquareActuator-v1``: the square linear actuator of Sec. 2.3.1 (mechanism M-I)."""

from __future__ import annotations

from ..defaults import BACKEND_SCENE, RIGID_FRAMES, env_dem_defaults
from .core import COMMON_DOC, VERSION_HISTORY, CatomEnv, env_kwargs
from .spec import EnvOptions

_SCENE = BACKEND_SCENE["square"]
_DEM = env_dem_defaults("square")


class SquareActuatorEnv(CatomEnv):
    __doc__ = (
        """Square linear actuator (Sec. 2.3.1, Figs. 3-4): choose every active module's
    torque and reconnection to push the upper frame.

    ## Description

    An ``N_z x N_x`` square column of fixed layers whose windows hold active modules
    (mechanism M-I). With fidelity "analytic" the active modules form
    ``R = ceil((N_z - 1)/p)`` rows of ``n_x = 2 N_x (N_x + 1)`` modules (module
    ``i = m n_x + j`` is module ``j`` of row ``m``); row ``m`` reattaches up to
    ``a_max = 1 + p m`` times (p = 2 single, 3 double window) and then deactivates at the
    alignment point, so modules deactivate row by row (Eqs. (4)-(5)). Each engaged module
    pushes with ``f_I(h_i)`` of Eq. (16) scaled by its own torque; with the zero action (the
    paper's rule) the wall force is exactly Eq. (1) (``catomenv.analytic.square_force``). See
    :mod:`catomenv.fidelity.m1_rolling` for the hold/release model.
"""
        + COMMON_DOC
        + """
    ## Scene Arguments

    * ``Nz`` (2-512, default 8), ``Nx`` (1-64, default 2), ``window`` (1 or 2, default 1).
    * ``mu`` friction coefficient ([0, 1], default 0.1), ``E`` Young's modulus (Pa,
      [1e5, 1e12], default 100e6; the rigid analytic fidelity ignores it), ``r`` (m,
      default 65e-6), ``tau`` (N m, default 16e-12), ``force_cap`` (per-module force cap in
      tau/r, default 20).
    * Stroke = ``2 r a_max(R-1) + 2 (sqrt 3 - 1) r``; the default 8 x 2 scene has 48 active
      modules and a stroke of 15.46 r (248 steps at dH = 2r/32); its lift capacity is
      0.226 n tau/r (default payload 0.181 n tau/r).

    """
        + VERSION_HISTORY
    )
    scene = "square"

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
        # the scene (catomenv.defaults.BACKEND_SCENE["square"])
        Nz: int = _SCENE["Nz"].default,
        Nx: int = _SCENE["Nx"].default,
        window: int = _SCENE["window"].default,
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
                         **env_kwargs(SquareActuatorEnv, locals()))  # fmt: skip
