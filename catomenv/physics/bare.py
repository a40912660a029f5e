"""Lower-bound kernel for benchmarks: the same contact law and integrator on a fixed list.

No Verlet rebuilds, no cohesion rule, no energy ledger: the contact law and the
integrator of :func:`catomenv.physics.step.contact_and_motion` on the rows given, every
step. ``catomenv bench dem`` compares the full kernel against it.
"""

from __future__ import annotations

from numba import njit

from ._jit import EXACT
from .step import contact_and_motion


@njit(**EXACT)
def bare_steps(nsteps, B, C, P, S, R, p):
    """nsteps of :func:`~catomenv.physics.step.contact_and_motion` (groups as in
    :func:`catomenv.physics.step.run_steps`; pass ``p`` with ``track_energy=False`` for
    the bare law). Returns the number of steps."""
    for _ in range(nsteps):
        contact_and_motion(B, C, P, S, R, p)
    return nsteps
