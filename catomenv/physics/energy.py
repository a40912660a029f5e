"""Energy ledger: kinetic and elastic energies and the balance of the accumulated works.

balance = K + U + D_friction + D_damping + D_fracture - W_torque - W_external
          - W_kinematic - W_constraint - (the same sum after the first step).
K_n = 1/2 sum m v_{n-1/2} . v_{n+1/2} + 1/2 sum I w_{n-1/2} . w_{n+1/2} over dynamic bodies
(the kinetic energy that the leapfrog scheme conserves exactly with trapezoidal works, see
:mod:`catomenv.physics.integrate`); U = sum over contacts of Fn^2/2kn + |Fs|^2/2ks +
|Mb|^2/2kr + Mt^2/2ktw (the springs of Yade's CohFrictPhys, as Yade's elastic energy),
written once, in :func:`catomenv.physics.contact.elastic_energy_terms`.
"""

from __future__ import annotations

from numba import njit

from ._jit import EXACT
from .contact import elastic_energy_terms, row_elastic_energy
from .layout import (
    A_CON,
    A_DAMP,
    A_EXT,
    A_FRAC,
    A_FRIC,
    A_KIN,
    A_TORQUE,
    BD_MB,
    BD_MT,
    EN_VPREV,
    F_LIVE,
    ID_CLS,
    ID_I,
    ID_J,
    M_FLAGS,
    PT_IKN,
    PT_IKR,
    PT_IKS,
    PT_IKTW,
    ST_FN,
    ST_FS,
)


@njit(**EXACT)
def kinetic_energy(B, EN):
    """K = 1/2 sum_dyn (m v_{n-1/2} . v_{n+1/2} + I w_{n-1/2} . w_{n+1/2}), J."""
    vel = B.vel
    angvel = B.angvel
    k = 0.0
    for b in range(vel.shape[0]):
        if not B.dynamic[b]:
            continue
        lin = 0.0
        rot = 0.0
        for c in range(3):
            lin += EN[b, EN_VPREV + c] * vel[b, c]
            rot += EN[b, EN_VPREV + 3 + c] * angvel[b, c]
        k += 0.5 * (B.mass[b] * lin + B.inertia[b] * rot)
    return k


@njit(**EXACT)
def elastic_energy(C, P):
    """Total elastic energy of the contact springs, J (:func:`row_elastic_energy`; rows
    that are not live hold no force)."""
    e = 0.0
    for k in range(C.n):
        e += row_elastic_energy(k, C.ids, C.state, P.values)
    return e


@njit(**EXACT)
def live_elastic_energy(C, P, dynamic, dynamic_only):
    """Elastic energy of the live rows, J; with ``dynamic_only`` only of the rows with at
    least one dynamic body (the springs between two kinematic bodies act on nothing)."""
    e = 0.0
    for k in range(C.n):
        if C.meta[k, M_FLAGS] & F_LIVE == 0:
            continue
        if dynamic_only and not (dynamic[C.ids[k, ID_I]] or dynamic[C.ids[k, ID_J]]):
            continue
        e += row_elastic_energy(k, C.ids, C.state, P.values)
    return e


@njit(**EXACT)
def elastic_parts(C, P):
    """(normal, shear, bending, twist) elastic energies, J: :func:`elastic_energy_terms`
    of each spring alone."""
    en = 0.0
    es = 0.0
    eb = 0.0
    et = 0.0
    st = C.state
    bd = C.state
    v = P.values
    for k in range(C.n):
        c = C.ids[k, ID_CLS]
        fs2 = st[k, ST_FS] ** 2 + st[k, ST_FS + 1] ** 2 + st[k, ST_FS + 2] ** 2
        mb2 = bd[k, BD_MB] ** 2 + bd[k, BD_MB + 1] ** 2 + bd[k, BD_MB + 2] ** 2
        en += elastic_energy_terms(st[k, ST_FN], 0.0, 0.0, 0.0, v[c, PT_IKN], 0.0, 0.0, 0.0)
        es += elastic_energy_terms(0.0, fs2, 0.0, 0.0, 0.0, v[c, PT_IKS], 0.0, 0.0)
        eb += elastic_energy_terms(0.0, 0.0, mb2, 0.0, 0.0, 0.0, v[c, PT_IKR], 0.0)
        et += elastic_energy_terms(0.0, 0.0, 0.0, bd[k, BD_MT], 0.0, 0.0, 0.0, v[c, PT_IKTW])
    return en, es, eb, et


@njit(**EXACT)
def ledger_sum(B, C, P, R):
    """K + U + dissipations - works (J); constant in time up to the integration error."""
    acc = R.acc
    return (
        kinetic_energy(B, R.energy)
        + elastic_energy(C, P)
        + acc[A_FRIC]
        + acc[A_DAMP]
        + acc[A_FRAC]
        - acc[A_TORQUE]
        - acc[A_EXT]
        - acc[A_KIN]
        - acc[A_CON]
    )
