"""``catomenv/PrimitiveMI-v1``: one actuation primitive M-I (Sec. 2.2, Fig. 21)."""

from __future__ import annotations

from ..defaults import BACKEND_SCENE, RIGID_FRAMES, env_dem_defaults
from .core import COMMON_DOC, VERSION_HISTORY, CatomEnv, env_kwargs
from .spec import EnvOptions

_SCENE = BACKEND_SCENE["primitive"]
_DEM = env_dem_defaults("primitive")


class PrimitiveMIEnv(CatomEnv):
    __doc__ = (
        """Actuation primitive M-I (Sec. 2.2, Fig. 2, Appendix A.1): one active module
    rolls along a line of fixed modules and pushes another fixed structure.

    ## Description

    The smallest scene: ``n_active = 1``. The module works at local displacement
    ``h = Delta H - 2 r a`` with force ``f_I(h)`` of Eq. (16) (k = 1) times u_tau; it may
    reattach ``n_reattach`` times (at h = 2r - h_0, Eq. (2)) and deactivates at the
    alignment point ``h = 2 (sqrt 3 - 1) r`` after the last one. Useful to study a single
    module's torque/reconnection timing.
"""
        + COMMON_DOC
        + """
    ## Scene Arguments

    * ``n_reattach`` (0-10000, default 1).
    * ``mu`` ([0, 1], default 0.1), ``E`` (Pa, ignored by the analytic fidelity), ``r``
      (m), ``tau`` (N m), ``force_cap``.

    """
        + VERSION_HISTORY
    )
    scene = "primitive"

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
        # the scene (catomenv.defaults.BACKEND_SCENE["primitive"])
        n_reattach: int = _SCENE["n_reattach"].default,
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
                         **env_kwargs(PrimitiveMIEnv, locals()))  # fmt: skip
