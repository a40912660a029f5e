"""Energy ledger: kinetic and elastic energies and the balance of the accumulated works.

balance = K + U + D_friction + D_damping + D_fracture - W_torque - W_external
          - W_kinematic - W_constraint - (the same sum after the first step).
K_n = 1/2 sum m v_{n-1/2} . v_{n+1/2} + 1/2 sum I w_{n-1/2} . w_{n+1/2} over dynamic bodies
(the kinetic energy that the leapfrog scheme conserves exactly with trapezoidal works, see
:mod:`catomenv.physics.integrate`); U = sum over contacts of Fn^2/2kn + |Fs|^2/2ks +
|Mb|^2/2kr + Mt^2/2ktw (the springs of Yade's CohFrictPhys, as Yade's elastic energy).
"""

from __future__ import annotations

from numba import njit

from ._jit import EXACT
from .contact import contact_elastic_energy
from .layout import (
    A_CON,
    A_DAMP,
    A_EXT,
    A_FRAC,
    A_FRIC,
    A_KIN,
    A_TORQUE,
    CF_FN,
    CF_FS,
    CF_IKN,
    CF_IKR,
    CF_IKS,
    CF_IKTW,
    CF_MB,
    CF_MT,
    EN_VPREV,
)


@njit(**EXACT)
def kinetic_energy(vel, angvel, mass, inertia, dynamic, EN):
    """K = 1/2 sum_dyn (m v_{n-1/2} . v_{n+1/2} + I w_{n-1/2} . w_{n+1/2}), J."""
    k = 0.0
    for b in range(vel.shape[0]):
        if not dynamic[b]:
            continue
        lin = 0.0
        rot = 0.0
        for c in range(3):
            lin += EN[b, EN_VPREV + c] * vel[b, c]
            rot += EN[b, EN_VPREV + 3 + c] * angvel[b, c]
        k += 0.5 * (mass[b] * lin + inertia[b] * rot)
    return k


@njit(**EXACT)
def elastic_energy(CF, nc):
    """Total elastic energy of the contact springs, J (:func:`contact_elastic_energy`)."""
    e = 0.0
    for k in range(nc):
        e += contact_elastic_energy(k, CF)
    return e


@njit(**EXACT)
def elastic_parts(CF, nc):
    """(normal, shear, bending, twist) elastic energies, J."""
    en = 0.0
    es = 0.0
    eb = 0.0
    et = 0.0
    for k in range(nc):
        en += 0.5 * CF[k, CF_FN] ** 2 * CF[k, CF_IKN]
        es += (
            0.5
            * (CF[k, CF_FS] ** 2 + CF[k, CF_FS + 1] ** 2 + CF[k, CF_FS + 2] ** 2)
            * CF[k, CF_IKS]
        )
        eb += (
            0.5
            * (CF[k, CF_MB] ** 2 + CF[k, CF_MB + 1] ** 2 + CF[k, CF_MB + 2] ** 2)
            * CF[k, CF_IKR]
        )
        et += 0.5 * CF[k, CF_MT] ** 2 * CF[k, CF_IKTW]
    return en, es, eb, et


@njit(**EXACT)
def ledger_sum(vel, angvel, mass, inertia, dynamic, EN, CF, nc, ACC):
    """K + U + dissipations - works (J); constant in time up to the integration error."""
    return (
        kinetic_energy(vel, angvel, mass, inertia, dynamic, EN)
        + elastic_energy(CF, nc)
        + ACC[A_FRIC]
        + ACC[A_DAMP]
        + ACC[A_FRAC]
        - ACC[A_TORQUE]
        - ACC[A_EXT]
        - ACC[A_KIN]
        - ACC[A_CON]
    )
