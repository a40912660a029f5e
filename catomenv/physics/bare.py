"""Lower-bound kernel for benchmarks: the same contact law and integrator on a fixed list.

No contact detection, no liveness bookkeeping, no cohesion rule: every row of the list is
a live interaction for ever. ``catomenv bench dem`` compares the full kernel against it.
"""

from __future__ import annotations

from numba import njit

from ._jit import EXACT
from .contact import contact_forces
from .integrate import integrate
from .layout import P_DT


@njit(**EXACT)
def bare_steps(
    nsteps,
    pos,
    vel,
    angvel,
    quat,
    radius,
    mass,
    inertia,
    inv_mass,
    inv_inertia,
    dynamic,
    blocked,
    fext,
    text,
    CI,
    CF,
    nc,
    fc,
    tc,
    EN,
    pos_build,
    ACC,
    IST,
    prm,
):
    """nsteps of: reset forces, contact_forces(full=False) on rows 0..nc-1, integrate."""
    dt = prm[P_DT]
    n = pos.shape[0]
    for _ in range(nsteps):
        for b in range(n):
            for c in range(3):
                fc[b, c] = 0.0
                tc[b, c] = 0.0
        contact_forces(nc, CI, CF, pos, vel, angvel, quat, radius, fc, tc, dt, False)
        integrate(
            pos,
            vel,
            angvel,
            quat,
            radius,
            mass,
            inertia,
            inv_mass,
            inv_inertia,
            dynamic,
            blocked,
            fc,
            tc,
            fext,
            text,
            EN,
            pos_build,
            ACC,
            IST,
            prm,
        )
    return nsteps
