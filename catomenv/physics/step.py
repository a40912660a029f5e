"""The DEM step loop: one njit call runs n steps on flat arrays (no allocation inside).

Order of one step, as Yade's engine list (ForceResetter, InteractionLoop with Ig2, the
modified Ip2 of Sec. 3.3 and Law2, NewtonIntegrator):

1. reset contact forces and torques;
2. rows with an active module: geometry, new interactions (un >= 0), highest neighbour
   index per active module, then the cohesion rule (:mod:`catomenv.physics.cohesion`);
3. every row: geometry, new interactions, bonds of newly touching cohering fixed pairs,
   the contact law (:func:`catomenv.physics.contact.contact_forces`);
4. integration (:func:`catomenv.physics.integrate.integrate`).

The loop returns early when the Verlet list must be rebuilt (the caller rebuilds and calls
again) or when the watchdog fires. The kernel takes arrays, not objects, so a batched
version can loop over scenes.
"""

from __future__ import annotations

from numba import njit

from ._jit import EXACT
from .cohesion import apply_rule, max_neighbour_index, rule_pass, set_bond
from .contact import contact_forces, pair_geometry, sphere_geometry, start_contact
from .energy import ledger_sum
from .integrate import check_inputs, integrate
from .layout import (
    A_FRAC,
    A_FRIC,
    A_REF,
    A_TIME,
    CI_ACT,
    CI_FLAGS,
    CI_I,
    CI_J,
    CI_KIND,
    CI_PAIRKIND,
    F_LIVE,
    P_DT,
    P_TRACK,
    P_WATCH,
    RUN_OK,
    RUN_REBUILD,
    RUN_UNSTABLE,
    S_BAD_BODY,
    S_BAD_STEP,
    S_NBREAK,
    S_NSTEPS,
    S_REBUILD,
    S_REFSET,
)
from .state import NO_BOND

_NO_BOND = int(NO_BOND)


@njit(**EXACT)
def start_new_contacts(act, n_act, CI, CF, pos, radius):
    """Create the interactions of active-module rows that came into contact (un >= 0)."""
    for a in range(n_act):
        k = act[a]
        if CI[k, CI_FLAGS] & F_LIVE:
            continue
        i = CI[k, CI_I]
        j = CI[k, CI_J]
        nx, ny, nz, dist, un = sphere_geometry(
            pos[i, 0], pos[i, 1], pos[i, 2], pos[j, 0], pos[j, 1], pos[j, 2], radius[i], radius[j]
        )
        if un >= 0.0:
            start_contact(k, nx, ny, nz, CI, CF)


@njit(**EXACT)
def cohesion_pass(act, n_act, CI, CF, role, index, reconnect, maxidx, quat):
    """Sec. 3.3 rule on every live row with an active module (after max_neighbour_index)."""
    max_neighbour_index(act, n_act, CI, role, index, maxidx)
    rule_pass(act, n_act, CI, CF, role, index, reconnect, maxidx, quat)


@njit(**EXACT)
def run_steps(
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
    role,
    index,
    reconnect,
    CI,
    CF,
    nc,
    act,
    n_act,
    fc,
    tc,
    EN,
    pos_build,
    maxidx,
    ACC,
    IST,
    prm,
):
    """Run up to nsteps DEM steps. Returns (steps done, RUN_OK | RUN_REBUILD | RUN_UNSTABLE)."""
    dt = prm[P_DT]
    track = prm[P_TRACK] > 0.0
    n = pos.shape[0]
    # state written by a driver between calls: stop before it spreads through the contacts
    bad = check_inputs(pos, vel, angvel, prm[P_WATCH] > 0.0, IST)
    if bad >= 0:
        IST[S_BAD_BODY] = bad
        IST[S_BAD_STEP] = IST[S_NSTEPS] + 1
        return 0, RUN_UNSTABLE
    for s in range(nsteps):
        for b in range(n):
            for c in range(3):
                fc[b, c] = 0.0
                tc[b, c] = 0.0
        if n_act > 0:
            start_new_contacts(act, n_act, CI, CF, pos, radius)
            cohesion_pass(act, n_act, CI, CF, role, index, reconnect, maxidx, quat)
        fric, frac, nbreak = contact_forces(
            nc, CI, CF, pos, vel, angvel, quat, radius, fc, tc, dt, True
        )
        ACC[A_FRIC] += fric
        ACC[A_FRAC] += frac
        IST[S_NBREAK] += nbreak
        bad = integrate(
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
        if track and IST[S_REFSET] == 0:
            ACC[A_REF] = ledger_sum(vel, angvel, mass, inertia, dynamic, EN, CF, nc, ACC)
            IST[S_REFSET] = 1
        IST[S_NSTEPS] += 1
        ACC[A_TIME] += dt
        if bad >= 0:
            IST[S_BAD_STEP] = IST[S_NSTEPS]
            return s + 1, RUN_UNSTABLE
        if IST[S_REBUILD]:
            return s + 1, RUN_REBUILD
    return nsteps, RUN_OK


@njit(**EXACT)
def initial_bonds(nc, CI, CF, act, n_act, pos, radius, role, index, reconnect, maxidx, quat, tol):
    """setCohesionNow on the initial state: rows with un >= -tol * min(R1, R2) become live
    interactions and are bonded by the Sec. 3.3 rule (fixed-fixed cohering pairs get the
    table's bond; active modules follow the index rule)."""
    for k in range(nc):
        i = CI[k, CI_I]
        j = CI[k, CI_J]
        nx, ny, nz, dist, un = pair_geometry(i, j, pos, radius)
        if CI[k, CI_FLAGS] & F_LIVE == 0 and un >= -tol * min(radius[i], radius[j]):
            start_contact(k, nx, ny, nz, CI, CF)
    max_neighbour_index(act, n_act, CI, role, index, maxidx)
    for k in range(nc):
        if CI[k, CI_FLAGS] & F_LIVE == 0:
            continue
        if CI[k, CI_ACT]:
            apply_rule(k, CI, CF, role, index, reconnect, maxidx, quat)
        elif CI[k, CI_PAIRKIND] != _NO_BOND and CI[k, CI_KIND] == _NO_BOND:
            set_bond(k, CI[k, CI_PAIRKIND], CI, CF, quat)
