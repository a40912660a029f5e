"""Explicit integration as Yade's NewtonIntegrator (leapfrog) with Cundall damping.

Per dynamic body and component: a = F/m (0 on blocked DOFs), Cundall's 2nd-order damping
a <- a (1 - d sign(a (v + dt a / 2))), v <- v + dt a; likewise for rotations with the
scalar inertia of a sphere. All bodies then drift: x <- x + dt v and, for the orientation,
q <- Q(|w| dt, w/|w|) q, normalised (leapfrogSphericalRotate). Kinematic bodies
(``dynamic=False``) move with their prescribed vel/angvel; forces on them are kept.

Energy bookkeeping (optional): each non-conservative force's work over [t_{n-1}, t_n] is
the trapezoid 1/2 (F_{n-1} + F_n) . (x_n - x_{n-1}); with the kinetic energy
K_n = 1/2 m v_{n-1/2} . v_{n+1/2} this makes K_n - K_{n-1} equal the total work exactly.

The integrator works body by body (:func:`integrate_body`, :func:`watchdog`): the step
(:mod:`catomenv.physics.step`) integrates each body as soon as the contact law has
finished with it.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ._jit import EXACT, EXACT_INLINE
from .layout import (
    A_CON,
    A_DAMP,
    A_EXT,
    A_KIN,
    A_TORQUE,
    EN_DRIFT,
    EN_FB,
    EN_FD,
    EN_FE,
    EN_TE,
    EN_VPREV,
    S_BAD_BODY,
    S_BAD_QTY,
    S_REFSET,
)


@njit(**EXACT_INLINE)
def cundall_damp(a, v, dt, d):
    """NewtonIntegrator::cundallDamp2nd on one component: a (1 - d sign(a (v + dt a / 2))).

    Branch-free (the sign flips unpredictably in oscillations).
    """
    s = a * (v + 0.5 * dt * a)
    sgn = np.sign(s)
    return a * (1.0 - d * sgn)


@njit(**EXACT)
def inverse_sqrt(x):
    """1/sqrt(x) (a real call, keeps the rare branch out of the hot path)."""
    return 1.0 / math.sqrt(x)


@njit(**EXACT_INLINE)
def rotate_orientation(qw, qx, qy, qz, wx, wy, wz, dt):
    """leapfrogSphericalRotate: q <- Q(angle = |w| dt, axis = w/|w|) q, then normalise.

    Q = (cos(h), sin(h) w/|w|), h = |w| dt / 2; small h uses the Taylor series (no sqrt).
    """
    w2 = wx * wx + wy * wy + wz * wz
    if w2 == 0.0:
        return qw, qx, qy, qz
    h2 = 0.25 * w2 * dt * dt
    if h2 < 1e-6:
        c = 1.0 - h2 * (0.5 - h2 / 24.0)
        so = 0.5 * dt * (1.0 - h2 * (1.0 / 6.0 - h2 / 120.0))
    else:
        wn = math.sqrt(w2)
        half = 0.5 * wn * dt
        c = math.cos(half)
        so = math.sin(half) / wn
    ax = so * wx
    ay = so * wy
    az = so * wz
    nw = c * qw - ax * qx - ay * qy - az * qz
    nx = c * qx + ax * qw + ay * qz - az * qy
    ny = c * qy - ax * qz + ay * qw + az * qx
    nz = c * qz + ax * qy - ay * qx + az * qw
    e = nw * nw + nx * nx + ny * ny + nz * nz - 1.0
    if abs(e) < 1e-6:  # 1/sqrt(1+e) to O(e^3): the norm drifts by rounding only
        inv = 1.0 - e * (0.5 - 0.375 * e)
    else:
        inv = inverse_sqrt(1.0 + e)
    return nw * inv, nx * inv, ny * inv, nz * inv


@njit(**EXACT)
def check_motion(b, pos, vel, angvel, radius, dt, maxdisp, IST):
    """Watchdog on body b after its update: a non-finite or runaway velocity (|v| dt >
    maxdisp r), angular velocity (|w| dt r > maxdisp r) or position. Returns b or -1 and
    sets IST[S_BAD_QTY] to 1, 2 or 3."""
    lim = maxdisp * radius[b]
    lim2 = lim * lim
    dt2 = dt * dt
    v2 = (vel[b, 0] ** 2 + vel[b, 1] ** 2 + vel[b, 2] ** 2) * dt2
    w2 = (angvel[b, 0] ** 2 + angvel[b, 1] ** 2 + angvel[b, 2] ** 2) * radius[b] ** 2 * dt2
    if not (v2 <= lim2):
        IST[S_BAD_QTY] = 1
        return b
    if not (w2 <= lim2):
        IST[S_BAD_QTY] = 2
        return b
    if not (abs(pos[b, 0]) + abs(pos[b, 1]) + abs(pos[b, 2]) < 1e300):
        IST[S_BAD_QTY] = 3
        return b
    return -1


@njit(**EXACT)
def check_inputs(pos, vel, angvel, watch, IST):
    """Non-finite state written between steps (by a driver), before it spreads through the
    contacts: the first body with a non-finite velocity, angular velocity (if ``watch``)
    or position, in body order. Returns the body or -1 and sets IST[S_BAD_QTY]."""
    for b in range(pos.shape[0]):
        if watch:
            if not (abs(vel[b, 0]) + abs(vel[b, 1]) + abs(vel[b, 2]) < 1e300):
                IST[S_BAD_QTY] = 1
                return b
            if not (abs(angvel[b, 0]) + abs(angvel[b, 1]) + abs(angvel[b, 2]) < 1e300):
                IST[S_BAD_QTY] = 2
                return b
        if not (abs(pos[b, 0]) + abs(pos[b, 1]) + abs(pos[b, 2]) < 1e300):
            IST[S_BAD_QTY] = 3
            return b
    return -1


@njit(**EXACT_INLINE)
def newton_plain(b, B, fc, tc, dt, d):
    """Velocities and position of body b without the energy ledger (NewtonIntegrator).

    Same arithmetic as :func:`newton_tracked` (a = F/m, Cundall damping
    :func:`cundall_damp`, v += dt a, x += dt v); the common case of a body with no blocked
    DOF runs without the per-component bit tests.
    """
    vel = B.vel
    angvel = B.angvel
    fext = B.force
    text = B.torque
    if B.dynamic[b]:
        blk = B.blocked[b]
        im = B.inv_mass[b]
        ii = B.inv_inertia[b]
        if blk == 0:
            for c in range(3):
                a = cundall_damp((fc[b, c] + fext[b, c]) * im, vel[b, c], dt, d)
                vel[b, c] += dt * a
            for c in range(3):
                a = cundall_damp((tc[b, c] + text[b, c]) * ii, angvel[b, c], dt, d)
                angvel[b, c] += dt * a
        else:
            for c in range(3):
                if blk & (1 << c) == 0:
                    a = cundall_damp((fc[b, c] + fext[b, c]) * im, vel[b, c], dt, d)
                    vel[b, c] += dt * a
                else:
                    vel[b, c] += 0.0  # a = 0 on a blocked DOF (v + 0.0, as tracked)
            for c in range(3):
                if blk & (8 << c) == 0:
                    a = cundall_damp((tc[b, c] + text[b, c]) * ii, angvel[b, c], dt, d)
                    angvel[b, c] += dt * a
                else:
                    angvel[b, c] += 0.0
    for c in range(3):
        B.pos[b, c] += dt * vel[b, c]


@njit(**EXACT_INLINE)
def newton_tracked(b, B, fc, tc, EN, dt, d):
    """Velocities and position of body b with the trapezoidal works of the energy ledger
    (module docstring). Returns body b's (damping, torque, external, kinematic,
    constraint) works, J x 2 (the caller halves the sums)."""
    vel = B.vel
    angvel = B.angvel
    fext = B.force
    text = B.torque
    blk = B.blocked[b]
    bd = 0.0
    bt = 0.0
    be = 0.0
    bk = 0.0
    bc = 0.0
    if B.dynamic[b]:
        m = B.mass[b]
        inert = B.inertia[b]
        im = B.inv_mass[b]
        ii = B.inv_inertia[b]
        for c in range(3):
            f = fc[b, c] + fext[b, c]
            if blk & (1 << c):
                a = 0.0
                fd = 0.0
                fcon = -f
            else:
                a0 = f * im
                a = cundall_damp(a0, vel[b, c], dt, d)
                fd = m * (a - a0)
                fcon = 0.0
            dxp = EN[b, EN_DRIFT + c] * dt
            bd += (EN[b, EN_FD + c] + fd) * dxp
            be += (EN[b, EN_FE + c] + fext[b, c]) * dxp
            bc += (EN[b, EN_FB + c] + fcon) * dxp
            EN[b, EN_FD + c] = fd
            EN[b, EN_FE + c] = fext[b, c]
            EN[b, EN_FB + c] = fcon
            vel[b, c] += dt * a
        for c in range(3):
            t = tc[b, c] + text[b, c]
            if blk & (8 << c):
                a = 0.0
                td = 0.0
                tcon = -t
            else:
                a0 = t * ii
                a = cundall_damp(a0, angvel[b, c], dt, d)
                td = inert * (a - a0)
                tcon = 0.0
            dth = EN[b, EN_DRIFT + 3 + c] * dt
            bd += (EN[b, EN_FD + 3 + c] + td) * dth
            bt += (EN[b, EN_TE + c] + text[b, c]) * dth
            bc += (EN[b, EN_FB + 3 + c] + tcon) * dth
            EN[b, EN_FD + 3 + c] = td
            EN[b, EN_TE + c] = text[b, c]
            EN[b, EN_FB + 3 + c] = tcon
            angvel[b, c] += dt * a
    else:
        # work done ON the scene by a kinematic body: minus the force the scene exerts on it
        for c in range(3):
            bk -= (EN[b, EN_FB + c] + fc[b, c]) * EN[b, EN_DRIFT + c] * dt
            bk -= (EN[b, EN_FB + 3 + c] + tc[b, c]) * EN[b, EN_DRIFT + 3 + c] * dt
            EN[b, EN_FB + c] = fc[b, c]
            EN[b, EN_FB + 3 + c] = tc[b, c]
    for c in range(3):
        B.pos[b, c] += dt * vel[b, c]
    for c in range(3):
        EN[b, EN_VPREV + c] = EN[b, EN_DRIFT + c]
        EN[b, EN_VPREV + 3 + c] = EN[b, EN_DRIFT + 3 + c]
        EN[b, EN_DRIFT + c] = vel[b, c]
        EN[b, EN_DRIFT + 3 + c] = angvel[b, c]
    return bd, bt, be, bk, bc


@njit(**EXACT_INLINE)
def orient(b, B, dt):
    """Body b's orientation after the drift (:func:`rotate_orientation`)."""
    quat = B.quat
    angvel = B.angvel
    qw, qx, qy, qz = rotate_orientation(
        quat[b, 0], quat[b, 1], quat[b, 2], quat[b, 3], angvel[b, 0], angvel[b, 1],
        angvel[b, 2], dt,
    )  # fmt: skip
    quat[b, 0] = qw
    quat[b, 1] = qx
    quat[b, 2] = qy
    quat[b, 3] = qz


@njit(**EXACT_INLINE)
def moved_beyond(b, pos, pos_build, half2):
    """True if body b moved more than skin/2 since the last Verlet build (half2 = (skin/2)^2)."""
    dx = pos[b, 0] - pos_build[b, 0]
    dy = pos[b, 1] - pos_build[b, 1]
    dz = pos[b, 2] - pos_build[b, 2]
    return not (dx * dx + dy * dy + dz * dz <= half2)


@njit(**EXACT_INLINE)
def integrate_body(b, B, R, p):
    """One NewtonIntegrator step of body b, whose contact loads are in
    ``B.contact_force[b]``, ``B.contact_torque[b]``: velocities and position
    (:func:`newton_tracked` with the energy ledger, :func:`newton_plain` without),
    orientation (:func:`orient`). Returns body b's (damping, torque, external, kinematic,
    constraint) works (J x 2, 0 without the ledger) and whether it moved more than skin/2
    since the last Verlet build."""
    fc = B.contact_force
    tc = B.contact_torque
    bd = 0.0
    bt = 0.0
    be = 0.0
    bk = 0.0
    bc = 0.0
    if p.track_energy:
        bd, bt, be, bk, bc = newton_tracked(b, B, fc, tc, R.energy, p.dt, p.damping)
    else:
        newton_plain(b, B, fc, tc, p.dt, p.damping)
    orient(b, B, p.dt)
    return bd, bt, be, bk, bc


@njit(**EXACT_INLINE)
def watchdog(b, B, p, IST):
    """The watchdog on body b after its update (:func:`check_motion` on dynamic bodies
    when ``p.watchdog``; a non-finite position is always caught: it would corrupt the cell
    grid). Returns b or -1; sets IST[S_BAD_QTY] when it returns b."""
    pos = B.pos
    if p.watchdog and B.dynamic[b]:
        return check_motion(b, pos, B.vel, B.angvel, B.radius, p.dt, p.max_disp, IST)
    if not (abs(pos[b, 0]) + abs(pos[b, 1]) + abs(pos[b, 2]) < 1e300):
        IST[S_BAD_QTY] = 3
        return b
    return -1


@njit(**EXACT)
def integrate_block(b0, b1, B, C, R, p, works, rebuild, bad):
    """:func:`integrate_body`, the Verlet check (:func:`moved_beyond`) and the
    :func:`watchdog` on bodies b0 .. b1-1 in order. ``works`` (5,) holds the running
    (damping, torque, external, kinematic, constraint) work sums (J x 2, added in body
    order); returns the running (rebuild flag, first unstable body or -1)."""
    for b in range(b0, b1):
        bd, bt, be, bk, bc = integrate_body(b, B, R, p)
        works[0] += bd  # per-body sums keep the loop-carried accumulator chains short
        works[1] += bt
        works[2] += be
        works[3] += bk
        works[4] += bc
        rebuild |= moved_beyond(b, B.pos, C.pos_build, p.half_skin2)
        if bad < 0:
            bad = watchdog(b, B, p, R.status)
    return rebuild, bad


@njit(**EXACT)
def book_works(R, works):
    """Add a step's trapezoidal works (``works`` (5,): sums over bodies, J x 2, see
    :func:`integrate_block`) to the ledger, once the reference of the balance is set."""
    ACC = R.acc
    if R.status[S_REFSET] == 1:
        ACC[A_DAMP] -= 0.5 * works[0]
        ACC[A_TORQUE] += 0.5 * works[1]
        ACC[A_EXT] += 0.5 * works[2]
        ACC[A_KIN] += 0.5 * works[3]
        ACC[A_CON] += 0.5 * works[4]
