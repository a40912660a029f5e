"""``catomenv/SquareActuator-v1``: the square linear actuator of Sec. 2.3.1 (mechanism M-I)."""

from __future__ import annotations

from .core import COMMON_DOC, VERSION_HISTORY, CatomEnv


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
