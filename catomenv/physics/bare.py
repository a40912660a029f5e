"""Lower-bound kernel for benchmarks: the same contact law and integrator on a fixed list.

No contact detection, no cohesion rule, no fix-up of rare events: every row of the list
is taken to be a live interaction in its ordinary elastic state for ever (a row that
would need an event contributes nothing; their count is returned). ``catomenv bench dem``
compares the full kernel against it.
"""

from __future__ import annotations

from numba import njit

from ._jit import EXACT
from .contact import law_pass
from .integrate import integrate


@njit(**EXACT)
def bare_steps(nsteps, B, C, P, S, R, p):
    """nsteps of :func:`~catomenv.physics.contact.law_pass`, the per-body reduction and
    :func:`~catomenv.physics.integrate.integrate` on rows 0..C.n-1 (groups as in
    :func:`catomenv.physics.step.run_steps`). Returns the number of event rows seen."""
    n_ev = 0
    for _ in range(nsteps):
        n_ev += law_pass(C, P, B, S, p.dt)
        integrate(B, C, S, R, p)
    return n_ev
