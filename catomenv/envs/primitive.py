"""``catomenv/PrimitiveMI-v1``: one actuation primitive M-I (Sec. 2.2, Fig. 21)."""

from __future__ import annotations

from .core import COMMON_DOC, CatomEnv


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
    )
    scene = "primitive"
