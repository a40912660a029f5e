"""``catomenv/PrimitiveMI-v1``: one actuation primitive M-I (Sec. 2.2, Fig. 21)."""

from __future__ import annotations

from .core import COMMON_DOC, VERSION_HISTORY, CatomEnv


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
