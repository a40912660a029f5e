"""Contact law of Yade 2023.02a for two spheres.

CohFrictPhys (Ip2_CohFrictMat_CohFrictMat_CohFrictPhys) + Law2_ScGeom6D_CohFrictPhys_CohesionMoment.

One physical idea per function; each cites the Yade source it reproduces. Units: SI.
Sign conventions (Yade): ``n`` points from body 1 (i) to body 2 (j); ``un = R1 + R2 - |d|``
(penetrationDepth, > 0 when overlapping); ``Fn > 0`` is compression; the force
``-(Fn n + Fs)`` acts on body 1 at the contact point and the opposite on body 2; the moment
``M`` acts as ``-M`` on body 1 and ``+M`` on body 2.

Structure of the contact step (:func:`contact_forces`), three passes:

1. :func:`law_pass`, over every row: the ordinary elastic update of a live interaction
   (geometry, normal force, rotated and incremented shear force, bond moments, the loads
   on both bodies), written to per-row buffers. No data-dependent control flow except the
   strong-bond moments: a row that needs more is flagged as an *event* and left untouched;
2. :func:`fix_up_pass`, over the events in row order: the full scalar law of one row
   (:func:`contact_row`): a new interaction, the bond of a newly touching fixed pair,
   erasure (-Fn > normalAdhesion), Coulomb sliding and bond breaking;
3. :func:`body_reduction`, over the bodies: each body's contact force and torque summed
   over its rows in row order (``Contacts.body_rows``).

The three passes give bit-for-bit the numbers of a single loop that scatters each row's
loads as it goes: every row is computed by the same scalar functions, and every sum
(body loads, dissipations) runs in the same order.

Performance notes: the law pass has no loop-carried dependency (the single loop's
scatter into the body arrays serialised consecutive rows through memory), so consecutive
rows overlap in the core; its only branch (strong bond or not) is as predictable as the
scene is uniform. The constants of a pair are read from its class in the small
:class:`catomenv.physics.groups.PairTable` (in L1), not streamed per row. The kernels are
compiled without reference counting and with FMA contraction (:mod:`catomenv.physics._jit`:
``HOT``), which rounds differently from unfused code at the last-ulp level; Float32 is not
an option (the overlap R1 + R2 - |d| cancels, |w| dt ~ 1e-9 rad is below its resolution).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ._jit import HOT, HOT_INLINE
from .layout import F_BROKEN, F_LIVE
from .state import NO_BOND, STRONG

_NO_BOND = int(NO_BOND)
_STRONG = int(STRONG)


@njit(**HOT_INLINE)
def harmonic2(a, b):
    """2ab/(a+b), 0 if either is 0 (Yade's combination of kn, ks, alphaKr)."""
    if a == 0.0 or b == 0.0:
        return 0.0
    return 2.0 * a * b / (a + b)


@njit(**HOT_INLINE)
def pair_stiffness(r1, e1, nu1, mu1, r2, e2, nu2, mu2, alpha_kr, alpha_ktw):
    """Ip2_CohFrictMat_CohFrictMat_CohFrictPhys::go stiffnesses and friction.

    kn = 2 E1 R1 E2 R2 / (E1 R1 + E2 R2) (N/m); ks = 2 E1R1nu1 E2R2nu2 / (E1R1nu1 + E2R2nu2)
    with nu the shear-to-normal ratio ("poisson"); kr = R1 R2 ks alphaKr and
    ktw = R1 R2 ks alphaKtw (N m/rad; alphaKr is the harmonic mean of equal per-material
    values, i.e. the value itself); mu = tan(min(phi1, phi2)) = min(mu1, mu2).
    """
    kn = harmonic2(e1 * r1, e2 * r2)
    ks = harmonic2(e1 * r1 * nu1, e2 * r2 * nu2)
    kr = r1 * r2 * ks * alpha_kr
    ktw = r1 * r2 * ks * alpha_ktw
    return kn, ks, kr, ktw, min(mu1, mu2)


@njit(**HOT_INLINE)
def qmul(aw, ax, ay, az, bw, bx, by, bz):
    """Hamilton product a*b of quaternions (w, x, y, z)."""
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


INL = HOT_INLINE
ARR = HOT


@njit(**ARR)
def large_angle_factor(nv2, w):
    """2 atan2(|v|, |w|) / |v| (a real call: keeps the rare branch out of the hot path,
    which LLVM would otherwise speculate)."""
    nv = math.sqrt(nv2)
    return 2.0 * math.atan2(nv, abs(w)) / nv


@njit(**ARR)
def inverse_one_minus(x):
    """1 / (1 - x) (a real call, see :func:`large_angle_factor`)."""
    return 1.0 / (1.0 - x)


#: |v|^2 of a bond's relative rotation below which the series of :func:`small_angle_factor`
#: is used (rotation angles below 2e-3 rad); the law pass leaves larger ones to the fix-up
SMALL_ANGLE2 = 1e-6
#: |un| / (R1 + R2) below which :func:`alpha_series` is used; larger overlaps are events
SMALL_OVERLAP = 1e-4


@njit(**INL)
def small_angle_factor(nv2):
    """angle/|v| of a unit quaternion (w, v) with |v|^2 = nv2 < SMALL_ANGLE2:
    2 asin(|v|)/|v| = 2 (1 + s/6 + 3 s^2/40 + 5 s^3/112), s = |v|^2 (no division, no
    transcendental call)."""
    return 2.0 + nv2 * (1.0 / 3.0 + nv2 * (0.15 + nv2 * (5.0 / 56.0)))


@njit(**INL)
def scaled_axis(w, x, y, z, s):
    """The rotation vector angle*axis = sign(w) s v of a unit quaternion (w, v), given
    s = angle/|v| (axis = sign(w) v/|v|: the angle in [0, pi])."""
    if w < 0.0:
        s = -s
    return s * x, s * y, s * z


@njit(**INL)
def rotation_vector(w, x, y, z):
    """Eigen AngleAxis(delta) of a unit quaternion as a rotation vector angle*axis.

    angle = 2 atan2(|v|, |w|) in [0, pi], axis = sign(w) v/|v| (Yade normalises delta
    first; delta is a product of unit quaternions, so it is unit to rounding); the small
    angles use :func:`small_angle_factor`.
    """
    nv2 = x * x + y * y + z * z
    if nv2 < SMALL_ANGLE2:
        s = small_angle_factor(nv2)
    else:
        s = large_angle_factor(nv2, w)
    return scaled_axis(w, x, y, z, s)


@njit(**INL)
def relative_rotation(q1w, q1x, q1y, q1z, q0w, q0x, q0y, q0z, q2w, q2x, q2y, q2z):
    """ScGeom6D::precomputeRotations: delta = q1 conj(q1_0) q2_0 conj(q2) = q1 Q0 conj(q2),
    with Q0 = conj(q1_0) q2_0 stored at bonding (:func:`init_rotations`)."""
    tw, tx, ty, tz = qmul(q1w, q1x, q1y, q1z, q0w, q0x, q0y, q0z)
    return qmul(tw, tx, ty, tz, q2w, -q2x, -q2y, -q2z)


@njit(**INL)
def moments_of_rotation(rx, ry, rz, nx, ny, nz, kr, ktw):
    """Law2_ScGeom6D_CohFrictPhys_CohesionMoment (useIncrementalForm=False) for the rotation
    vector rv: twist = rv.n, bending = rv - twist n; M_twist = ktw twist n, M_bend = kr
    bending. Returns (M_bend x, y, z, M_twist scalar along n), N m."""
    twist = rx * nx + ry * ny + rz * nz
    return kr * (rx - twist * nx), kr * (ry - twist * ny), kr * (rz - twist * nz), ktw * twist


@njit(**INL)
def bond_moments(q1w, q1x, q1y, q1z, q0w, q0x, q0y, q0z, q2w, q2x, q2y, q2z, nx, ny, nz,
                 kr, ktw):  # fmt: skip
    """Non-incremental bending and twist moments of a strong bond, N m:
    :func:`relative_rotation`, :func:`rotation_vector`, :func:`moments_of_rotation`."""
    dw, dx, dy, dz = relative_rotation(
        q1w, q1x, q1y, q1z, q0w, q0x, q0y, q0z, q2w, q2x, q2y, q2z
    )
    rx, ry, rz = rotation_vector(dw, dx, dy, dz)
    return moments_of_rotation(rx, ry, rz, nx, ny, nz, kr, ktw)


@njit(**INL)
def rotate_shear(fx, fy, fz, px, py, pz, nx, ny, nz, wsx, wsy, wsz, dt):
    """ScGeom::precompute + ScGeom::rotate: carry Fs with the contact frame.

    orthonormal_axis = n_prev x n; twist_axis = (dt/2) (n_prev . (w1 + w2)) n_prev;
    Fs -= Fs x orthonormal_axis; Fs -= Fs x twist_axis.
    """
    ax = py * nz - pz * ny
    ay = pz * nx - px * nz
    az = px * ny - py * nx
    ang = 0.5 * dt * (px * wsx + py * wsy + pz * wsz)
    tx = ang * px
    ty = ang * py
    tz = ang * pz
    gx = fx - (fy * az - fz * ay)
    gy = fy - (fz * ax - fx * az)
    gz = fz - (fx * ay - fy * ax)
    return gx - (gy * tz - gz * ty), gy - (gz * tx - gx * tz), gz - (gx * ty - gy * tx)


@njit(**INL)
def alpha_series(x):
    """1/(1 - x) for |x| < SMALL_OVERLAP: 1 + x + x^2 + x^3 + x^4 (Horner)."""
    return 1.0 + x * (1.0 + x * (1.0 + x * (1.0 + x)))


@njit(**INL)
def incident_alpha(x):
    """avoidGranularRatcheting's alpha = (R1+R2)/(R1+R2-un) = 1/(1-x), x = un/(R1+R2)
    (:func:`alpha_series` for the tiny overlaps)."""
    if abs(x) < SMALL_OVERLAP:
        return alpha_series(x)
    return inverse_one_minus(x)


@njit(**INL)
def shear_increment(dvx, dvy, dvz, w1x, w1y, w1z, w2x, w2y, w2z, r1, r2, alpha, nx, ny, nz,
                    dt):  # fmt: skip
    """ScGeom::getIncidentVel (avoidGranularRatcheting) times dt, tangential part, m.

    v_rel = (v2 - v1) alpha + w2 x (-R2 n) - w1 x (R1 n), alpha from :func:`incident_alpha`.
    """
    # w2 x (-R2 n) - w1 x (R1 n) = -(R2 w2 + R1 w1) x n
    sx = r2 * w2x + r1 * w1x
    sy = r2 * w2y + r1 * w1y
    sz = r2 * w2z + r1 * w1z
    vx = dvx * alpha - (sy * nz - sz * ny)
    vy = dvy * alpha - (sz * nx - sx * nz)
    vz = dvz * alpha - (sx * ny - sy * nx)
    vn = vx * nx + vy * ny + vz * nz
    return (vx - vn * nx) * dt, (vy - vn * ny) * dt, (vz - vn * nz) * dt


@njit(**INL)
def elastic_energy_terms(fn, fs2, mb2, mt, ikn, iks, ikr, iktw):
    """Fn^2/2kn + |Fs|^2/2ks + |Mb|^2/2kr + Mt^2/2ktw, J (inverse stiffnesses, 0 = none)."""
    return 0.5 * (fn * fn * ikn + fs2 * iks + mb2 * ikr + mt * mt * iktw)


@njit(**INL)
def sphere_geometry(x1, y1, z1, x2, y2, z2, r1, r2):
    """Ig2_Sphere_Sphere_ScGeom: unit normal n (1 -> 2), distance |d| (m), overlap un (m).

    Coincident centres get n = (0, 0, 1). Written with selects (no branch)."""
    dx = x2 - x1
    dy = y2 - y1
    dz = z2 - z1
    dist = math.sqrt(dx * dx + dy * dy + dz * dz)
    un = r1 + r2 - dist
    apart = dist > 0.0
    inv = 1.0 / dist
    nx = dx * inv if apart else 0.0
    ny = dy * inv if apart else 0.0
    nz = dz * inv if apart else 1.0
    return nx, ny, nz, dist, un


@njit(**INL)
def contact_loads(fn, fsx, fsy, fsz, nx, ny, nz, mx, my, mz, r1, r2, un):
    """Force on body 1 and torques on bodies 1 and 2 of one interaction (N, N m).

    f1 = -(Fn n + Fs) at the contact point x1 + a1 n (body 2 gets -f1 at x2 - a2 n), with
    a1 = R1 - un/2, a2 = R2 - un/2 (Law2's applyForceAtContactPoint); the moment M acts as
    -M on body 1 and +M on body 2: t1 = a1 n x f1 - M = -a1 n x Fs - M, t2 = -a2 n x Fs + M.
    """
    f1x = -(fn * nx + fsx)
    f1y = -(fn * ny + fsy)
    f1z = -(fn * nz + fsz)
    a1 = r1 - 0.5 * un
    a2 = r2 - 0.5 * un
    cx = ny * fsz - nz * fsy
    cy = nz * fsx - nx * fsz
    cz = nx * fsy - ny * fsx
    return (
        f1x, f1y, f1z,
        -a1 * cx - mx, -a1 * cy - my, -a1 * cz - mz,
        -a2 * cx + mx, -a2 * cy + my, -a2 * cz + mz,
    )  # fmt: skip


# ---------------------------------------------------------------------- one row's state
@njit(**ARR)
def init_rotations(k, i, j, quat, C):
    """ScGeom6D::initRotations: store conj(q1) * q2 so that delta = q1 * q0 * conj(q2)."""
    w, x, y, z = qmul(
        quat[i, 0],
        -quat[i, 1],
        -quat[i, 2],
        -quat[i, 3],
        quat[j, 0],
        quat[j, 1],
        quat[j, 2],
        quat[j, 3],
    )
    C.q0[k, 0] = w
    C.q0[k, 1] = x
    C.q0[k, 2] = y
    C.q0[k, 3] = z


@njit(**ARR)
def row_elastic_energy(k, C, P):
    """Elastic energy stored in contact row k, J (:func:`elastic_energy_terms`)."""
    c = C.cls[k]
    fs2 = C.fs[k, 0] ** 2 + C.fs[k, 1] ** 2 + C.fs[k, 2] ** 2
    mb2 = C.mb[k, 0] ** 2 + C.mb[k, 1] ** 2 + C.mb[k, 2] ** 2
    return elastic_energy_terms(
        C.fn[k], fs2, mb2, C.mt[k], P.ikn[c], P.iks[c], P.ikr[c], P.iktw[c]
    )


@njit(**ARR)
def clear_contact(k, C):
    """Erase interaction k (Yade: Law2 returns false): no force, no bond, flags cleared."""
    C.flags[k] = 0
    C.kind[k] = _NO_BOND
    for c in range(3):
        C.fs[k, c] = 0.0
    C.fn[k] = 0.0
    for c in range(3):
        C.mb[k, c] = 0.0
    C.mt[k] = 0.0


@njit(**ARR)
def start_contact(k, nx, ny, nz, C):
    """A fresh interaction: shear force zeroed, previous normal = current normal."""
    C.flags[k] = F_LIVE
    C.kind[k] = _NO_BOND
    C.fs[k, 0] = 0.0
    C.fs[k, 1] = 0.0
    C.fs[k, 2] = 0.0
    C.normal[k, 0] = nx
    C.normal[k, 1] = ny
    C.normal[k, 2] = nz


@njit(**ARR)
def erase_contact(k, un, C, P):
    """Law2 erases k (-Fn > normalAdhesion); returns the elastic energy lost, J.

    The springs' energy of the last step is lost (shear, moments). A bond also loses its
    stretch energy, counted consistently with the trapezoidal works of the integrator:
    Fn_prev^2/2kn + Fn_prev (un - un_prev)/2 (the work done on the normal spring during
    the last step, whose force is not applied any more). An unbonded contact that
    separates gives its normal energy back to the bodies (no loss).
    """
    ikn = P.ikn[C.cls[k]]
    fn_prev = C.fn[k]
    loss = row_elastic_energy(k, C, P) - 0.5 * fn_prev * fn_prev * ikn
    if C.kind[k] != _NO_BOND:
        loss += 0.5 * fn_prev * fn_prev * ikn + 0.5 * fn_prev * (un - C.un[k])
    clear_contact(k, C)
    C.un[k] = un
    return loss


@njit(**ARR)
def make_bond(k, kind, C, quat):
    """Make contact k cohesive with ``kind`` (Ip2 with setCohesionNow/initCohesion); a
    strong bond stores the zero of its bending/twist angles (initRotations). Fs is kept."""
    C.kind[k] = kind
    if kind == _STRONG:
        init_rotations(k, C.ids[k, 0], C.ids[k, 1], quat, C)


@njit(**ARR)
def pair_geometry(i, j, pos, radius):
    """:func:`sphere_geometry` of bodies i and j."""
    return sphere_geometry(
        pos[i, 0], pos[i, 1], pos[i, 2], pos[j, 0], pos[j, 1], pos[j, 2], radius[i], radius[j]
    )


@njit(**INL)
def needs_fixed_bond(flags, kind, pair_kind, has_active):
    """A live pair of cohering FIXED modules that is not bonded yet (and whose cohesion was
    not broken by strength) gets the table's bond when it touches (Sec. 3.3)."""
    return (
        (has_active == 0)
        & (kind == _NO_BOND)
        & (pair_kind != _NO_BOND)
        & (flags & F_BROKEN == 0)
    )


# ---------------------------------------------------------------------- the contact step
@njit(**ARR)
def contact_row(k, C, P, B, dt, fric, frac, nbreak):
    """Law2_ScGeom6D_CohFrictPhys_CohesionMoment::go on row k, every case (fragile=True).

    * geometry (Ig2_Sphere_Sphere_ScGeom): n, un = R1 + R2 - |d|; a non-live row becomes
      an interaction when un >= 0, and a newly touching pair of cohering FIXED modules is
      bonded (:func:`needs_fixed_bond`);
    * normal: Fn = kn un; the interaction is erased if -Fn > normalAdhesion (0 unbonded);
    * shear (incremental): Fs rotated with the frame (:func:`rotate_shear`), then
      Fs -= ks dus (:func:`shear_increment`); limit maxFs = max(0, shearAdhesion + Fn mu);
      beyond it a bond breaks (SetBreakingState, latched as F_BROKEN) and Fs is scaled to
      max(0, Fn mu), dissipating (Fs_trial - Fs).(Fs + Fs_prev)/2ks (Yade's plastic
      dissipation in its trapezoidal form); then Fn < 0 is dropped;
    * strong bonds add :func:`bond_moments`; the loads are :func:`contact_loads`.

    The fix-up of the rare events (:func:`ordinary_row` handles the rest). Takes the
    running (friction dissipation J, fracture loss J, bonds broken), so that the sums keep
    the row order, and returns (the 9 loads of :func:`contact_loads`, fric, frac, nbreak).
    """
    i = np.uint64(C.ids[k, 0])  # unsigned: no negative-index wraparound code
    j = np.uint64(C.ids[k, 1])
    c = np.uint64(C.cls[k])
    r1 = B.radius[i]
    r2 = B.radius[j]
    pos = B.pos
    nx, ny, nz, dist, un = sphere_geometry(
        pos[i, 0], pos[i, 1], pos[i, 2], pos[j, 0], pos[j, 1], pos[j, 2], r1, r2
    )
    if C.flags[k] & F_LIVE == 0:
        if un < 0.0:
            return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, fric, frac, nbreak
        start_contact(k, nx, ny, nz, C)
    if needs_fixed_bond(C.flags[k], C.kind[k], C.pair_kind[k], C.has_active[k]):
        make_bond(k, C.pair_kind[k], C, B.quat)  # fixed pair: Sec. 3.3
    kind = C.kind[k]
    fn = P.kn[c] * un
    adh_n = P.adhn[c] if kind != _NO_BOND else 0.0
    if -fn > adh_n:
        if kind != _NO_BOND:
            nbreak += 1
        frac += erase_contact(k, un, C, P)
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, fric, frac, nbreak
    w1x = B.angvel[i, 0]
    w1y = B.angvel[i, 1]
    w1z = B.angvel[i, 2]
    w2x = B.angvel[j, 0]
    w2y = B.angvel[j, 1]
    w2z = B.angvel[j, 2]
    fsx, fsy, fsz = rotate_shear(
        C.fs[k, 0], C.fs[k, 1], C.fs[k, 2], C.normal[k, 0], C.normal[k, 1], C.normal[k, 2],
        nx, ny, nz, w1x + w2x, w1y + w2y, w1z + w2z, dt,
    )  # fmt: skip
    vel = B.vel
    alpha = incident_alpha(un * P.irs[c])
    ux, uy, uz = shear_increment(
        vel[j, 0] - vel[i, 0], vel[j, 1] - vel[i, 1], vel[j, 2] - vel[i, 2],
        w1x, w1y, w1z, w2x, w2y, w2z, r1, r2, alpha, nx, ny, nz, dt,
    )  # fmt: skip
    ks = P.ks[c]
    px = fsx  # previous shear force, rotated into the current frame
    py = fsy
    pz = fsz
    fsx -= ks * ux
    fsy -= ks * uy
    fsz -= ks * uz
    mu = P.mu[c]
    max_fs = (P.adhs[c] if kind != _NO_BOND else 0.0) + fn * mu
    if max_fs < 0.0:
        max_fs = 0.0
    fs2 = fsx * fsx + fsy * fsy + fsz * fsz
    if fs2 > max_fs * max_fs:
        broke = kind != _NO_BOND
        if broke:  # SetBreakingState; the moment springs' energy is released
            kind = _NO_BOND
            C.kind[k] = _NO_BOND
            C.flags[k] |= F_BROKEN
            nbreak += 1
            max_fs = max(0.0, fn * mu)
            mb2 = C.mb[k, 0] ** 2 + C.mb[k, 1] ** 2 + C.mb[k, 2] ** 2
            frac += 0.5 * (mb2 * P.ikr[c] + C.mt[k] ** 2 * P.iktw[c])
            C.mb[k, 0] = 0.0
            C.mb[k, 1] = 0.0
            C.mb[k, 2] = 0.0
            C.mt[k] = 0.0
        scale = max_fs / math.sqrt(fs2)
        tx = fsx
        ty = fsy
        tz = fsz
        fsx *= scale
        fsy *= scale
        fsz *= scale
        # plastic work, trapezoidal form (Fs_trial - Fs).(Fs + Fs_prev)/2ks: Yade's
        # (Fs_trial - Fs).Fs/ks in steady sliding, and it books the whole stored shear
        # energy when a bond breaks and the force drops to the friction limit
        d = (
            0.5
            * P.iks[c]
            * ((tx - fsx) * (fsx + px) + (ty - fsy) * (fsy + py) + (tz - fsz) * (fsz + pz))
        )
        if broke:
            frac += d
        else:
            fric += d
        if fn < 0.0:
            frac += 0.5 * fn * fn * P.ikn[c]
            fn = 0.0
    C.fs[k, 0] = fsx
    C.fs[k, 1] = fsy
    C.fs[k, 2] = fsz
    C.normal[k, 0] = nx
    C.normal[k, 1] = ny
    C.normal[k, 2] = nz
    C.fn[k] = fn
    C.un[k] = un
    mx = 0.0
    my = 0.0
    mz = 0.0
    if kind == _STRONG:
        quat = B.quat
        mbx, mby, mbz, mt = bond_moments(
            quat[i, 0], quat[i, 1], quat[i, 2], quat[i, 3],
            C.q0[k, 0], C.q0[k, 1], C.q0[k, 2], C.q0[k, 3],
            quat[j, 0], quat[j, 1], quat[j, 2], quat[j, 3],
            nx, ny, nz, P.kr[c], P.ktw[c],
        )  # fmt: skip
        C.mb[k, 0] = mbx
        C.mb[k, 1] = mby
        C.mb[k, 2] = mbz
        C.mt[k] = mt
        mx = mbx + mt * nx
        my = mby + mt * ny
        mz = mbz + mt * nz
    f1x, f1y, f1z, t1x, t1y, t1z, t2x, t2y, t2z = contact_loads(
        fn, fsx, fsy, fsz, nx, ny, nz, mx, my, mz, r1, r2, un
    )
    return f1x, f1y, f1z, t1x, t1y, t1z, t2x, t2y, t2z, fric, frac, nbreak


@njit(**INL)
def ordinary_row(k, i, j, c, nx, ny, nz, un, r1, r2, C, P, B, dt):
    """The ordinary update of live row k: no new bond, no erasure, no sliding, small
    rotation and overlap. Straight-line code but for the strong-bond moments.

    The same scalar functions as :func:`contact_row`, in the same order: Fn = kn un, Fs
    rotated (:func:`rotate_shear`) and incremented (:func:`shear_increment` with
    :func:`alpha_series`), the moments of a strong bond (:func:`relative_rotation`,
    :func:`small_angle_factor`, :func:`moments_of_rotation`), the loads
    (:func:`contact_loads`). Returns (special, the 9 loads): ``special`` is True when the
    row needs :func:`contact_row` instead (a fixed pair to bond, -Fn > normalAdhesion,
    |Fs| > maxFs, |un|/(R1+R2) >= SMALL_OVERLAP, a rotation with |v|^2 >= SMALL_ANGLE2);
    the row's state is written only when it is not special.
    """
    flags = C.flags[k]
    kind = C.kind[k]
    bonded = kind != _NO_BOND
    fn = P.kn[c] * un
    adh_n = P.adhn[c] if bonded else 0.0
    angvel = B.angvel
    vel = B.vel
    w1x = angvel[i, 0]
    w1y = angvel[i, 1]
    w1z = angvel[i, 2]
    w2x = angvel[j, 0]
    w2y = angvel[j, 1]
    w2z = angvel[j, 2]
    fsx, fsy, fsz = rotate_shear(
        C.fs[k, 0], C.fs[k, 1], C.fs[k, 2], C.normal[k, 0], C.normal[k, 1], C.normal[k, 2],
        nx, ny, nz, w1x + w2x, w1y + w2y, w1z + w2z, dt,
    )  # fmt: skip
    x = un * P.irs[c]
    ux, uy, uz = shear_increment(
        vel[j, 0] - vel[i, 0], vel[j, 1] - vel[i, 1], vel[j, 2] - vel[i, 2],
        w1x, w1y, w1z, w2x, w2y, w2z, r1, r2, alpha_series(x), nx, ny, nz, dt,
    )  # fmt: skip
    ks = P.ks[c]
    fsx -= ks * ux
    fsy -= ks * uy
    fsz -= ks * uz
    max_fs = (P.adhs[c] if bonded else 0.0) + fn * P.mu[c]
    if max_fs < 0.0:
        max_fs = 0.0
    fs2 = fsx * fsx + fsy * fsy + fsz * fsz
    strong = kind == _STRONG
    mbx = 0.0
    mby = 0.0
    mbz = 0.0
    mt = 0.0
    large = False
    if strong:
        q = B.quat
        dw, dx, dy, dz = relative_rotation(
            q[i, 0], q[i, 1], q[i, 2], q[i, 3],
            C.q0[k, 0], C.q0[k, 1], C.q0[k, 2], C.q0[k, 3],
            q[j, 0], q[j, 1], q[j, 2], q[j, 3],
        )  # fmt: skip
        nv2 = dx * dx + dy * dy + dz * dz
        rx, ry, rz = scaled_axis(dw, dx, dy, dz, small_angle_factor(nv2))
        mbx, mby, mbz, mt = moments_of_rotation(rx, ry, rz, nx, ny, nz, P.kr[c], P.ktw[c])
        large = nv2 >= SMALL_ANGLE2
    special = (
        (-fn > adh_n)
        | (fs2 > max_fs * max_fs)
        | needs_fixed_bond(flags, kind, C.pair_kind[k], C.has_active[k])
        | (abs(x) >= SMALL_OVERLAP)
        | large
    )
    if not special:
        C.fs[k, 0] = fsx
        C.fs[k, 1] = fsy
        C.fs[k, 2] = fsz
        C.normal[k, 0] = nx
        C.normal[k, 1] = ny
        C.normal[k, 2] = nz
        C.fn[k] = fn
        C.un[k] = un
        if strong:
            C.mb[k, 0] = mbx
            C.mb[k, 1] = mby
            C.mb[k, 2] = mbz
            C.mt[k] = mt
    mx = mbx + mt * nx
    my = mby + mt * ny
    mz = mbz + mt * nz
    f1x, f1y, f1z, t1x, t1y, t1z, t2x, t2y, t2z = contact_loads(
        fn, fsx, fsy, fsz, nx, ny, nz, mx, my, mz, r1, r2, un
    )
    return special, f1x, f1y, f1z, t1x, t1y, t1z, t2x, t2y, t2z


@njit(**INL)
def contact_segment(b, C, P, B, S, dt, fric, frac, nbreak):
    """Law2_ScGeom6D_CohFrictPhys_CohesionMoment::go on the rows of body b (those with
    i = b, ``C.row_start[b]`` to ``C.row_start[b+1]``), and body b's contact loads.

    Each row takes :func:`ordinary_row`, or :func:`contact_row` when it is an event (a
    non-live row with un >= 0, or a special live row); a non-live row with un < 0 loads
    nothing. Row k's loads go to body b in registers and to body j > b in
    ``S.j_loads[j]``; body b's loads are ``S.j_loads[b]`` (its rows as body j, all in
    earlier segments) plus its own rows', in row order: the per-body reduction, in the
    order of a loop that adds each row's loads to both bodies as it goes (so the sums
    are bit-identical to it). ``S.j_loads[b]`` is zeroed for the next step.
    Returns (force x, y, z N, torque x, y, z N m on body b, fric, frac, nbreak) with the
    running friction dissipation (J), fracture loss (J) and number of bonds broken.
    """
    pos = B.pos
    jl = S.j_loads
    fx = jl[b, 0]
    fy = jl[b, 1]
    fz = jl[b, 2]
    tx = jl[b, 3]
    ty = jl[b, 4]
    tz = jl[b, 5]
    for c in range(6):
        jl[b, c] = 0.0
    i = np.uint64(b)
    r1 = B.radius[i]
    for k in range(C.row_start[b], C.row_start[b + 1]):
        j = np.uint64(C.ids[k, 1])
        r2 = B.radius[j]
        nx, ny, nz, dist, un = sphere_geometry(
            pos[i, 0], pos[i, 1], pos[i, 2], pos[j, 0], pos[j, 1], pos[j, 2], r1, r2
        )
        if C.flags[k] & F_LIVE:
            special, f1x, f1y, f1z, t1x, t1y, t1z, t2x, t2y, t2z = ordinary_row(
                k, i, j, np.uint64(C.cls[k]), nx, ny, nz, un, r1, r2, C, P, B, dt
            )
        else:
            if un < 0.0:
                continue
            special = True
        if special:
            f1x, f1y, f1z, t1x, t1y, t1z, t2x, t2y, t2z, fric, frac, nbreak = contact_row(
                k, C, P, B, dt, fric, frac, nbreak
            )
        fx += f1x
        fy += f1y
        fz += f1z
        tx += t1x
        ty += t1y
        tz += t1z
        jl[j, 0] -= f1x
        jl[j, 1] -= f1y
        jl[j, 2] -= f1z
        jl[j, 3] += t2x
        jl[j, 4] += t2y
        jl[j, 5] += t2z
    return fx, fy, fz, tx, ty, tz, fric, frac, nbreak


@njit(**ARR)
def contact_block(b0, b1, C, P, B, S, dt, fric, frac, nbreak):
    """:func:`contact_segment` of bodies b0 .. b1-1 in order; their contact loads go to
    ``B.contact_force`` and ``B.contact_torque``. Returns the running (fric J, frac J,
    nbreak). One call per block of bodies keeps Numba's call overhead (every array of
    every group is an argument) off the per-body cost."""
    fc = B.contact_force
    tc = B.contact_torque
    for b in range(b0, b1):
        fx, fy, fz, tx, ty, tz, fric, frac, nbreak = contact_segment(
            b, C, P, B, S, dt, fric, frac, nbreak
        )
        fc[b, 0] = fx
        fc[b, 1] = fy
        fc[b, 2] = fz
        tc[b, 0] = tx
        tc[b, 1] = ty
        tc[b, 2] = tz
    return fric, frac, nbreak
