"""Contact law of Yade 2023.02a for two spheres.

CohFrictPhys (Ip2_CohFrictMat_CohFrictMat_CohFrictPhys) + Law2_ScGeom6D_CohFrictPhys_CohesionMoment.

One physical idea per function; each cites the Yade source it reproduces. Units: SI.
Sign conventions (Yade): ``n`` points from body 1 (i) to body 2 (j); ``un = R1 + R2 - |d|``
(penetrationDepth, > 0 when overlapping); ``Fn > 0`` is compression; the force
``-(Fn n + Fs)`` acts on body 1 at the contact point and the opposite on body 2; the moment
``M`` acts as ``-M`` on body 1 and ``+M`` on body 2.

Performance notes: the per-contact loop (:func:`contact_forces`) reads and writes the
arrays itself and calls only scalar helpers. Helpers taking arrays, once inlined in a hot
loop, made Numba emit atomic reference-count updates per call (2-3x slower); all kernels
here are compiled without reference counting and with FMA contraction
(:mod:`catomenv.physics._jit`: ``HOT``), which rounds differently from the unfused code
at the last-ulp level. The loop is bound by scalar floating-point throughput (about 230
flops per bonded contact); LLVM does not vectorise it (the gathers by body id and the
possible aliasing of the arrays).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ._jit import HOT, HOT_INLINE
from .layout import (
    CF_ADHN,
    CF_ADHS,
    CF_FN,
    CF_FS,
    CF_IKN,
    CF_IKR,
    CF_IKS,
    CF_IKTW,
    CF_IRS,
    CF_KN,
    CF_KR,
    CF_KS,
    CF_KTW,
    CF_MB,
    CF_MT,
    CF_MU,
    CF_NP,
    CF_Q0,
    CF_UN,
    CI_ACT,
    CI_FLAGS,
    CI_I,
    CI_J,
    CI_KIND,
    CI_PAIRKIND,
    F_BROKEN,
    F_LIVE,
)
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


@njit(**HOT)
def init_rotations(k, i, j, quat, CF):
    """ScGeom6D::initRotations: store conj(q1) * q2 so that delta = q1 * CF_Q0 * conj(q2)."""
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
    CF[k, CF_Q0] = w
    CF[k, CF_Q0 + 1] = x
    CF[k, CF_Q0 + 2] = y
    CF[k, CF_Q0 + 3] = z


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


@njit(**INL)
def rotation_vector(w, x, y, z):
    """Eigen AngleAxis(delta) of a unit quaternion as a rotation vector angle*axis.

    angle = 2 atan2(|v|, |w|) in [0, pi], axis = sign(w) v/|v| (Yade normalises delta
    first; delta is a product of unit quaternions, so it is unit to rounding). For small
    angles angle/|v| = 2 asin(|v|)/|v| = 2 (1 + s/6 + 3 s^2/40 + 5 s^3/112), s = |v|^2,
    which keeps the hot path free of divisions and transcendental calls.
    """
    nv2 = x * x + y * y + z * z
    if nv2 < 1e-6:
        s = 2.0 + nv2 * (1.0 / 3.0 + nv2 * (0.15 + nv2 * (5.0 / 56.0)))
    else:
        s = large_angle_factor(nv2, w)
    if w < 0.0:
        s = -s
    return s * x, s * y, s * z


@njit(**INL)
def bond_moments(q1w, q1x, q1y, q1z, q0w, q0x, q0y, q0z, q2w, q2x, q2y, q2z, nx, ny, nz,
                 kr, ktw):  # fmt: skip
    """Non-incremental bending and twist moments of a strong bond, N m.

    ScGeom6D::precomputeRotations: delta = q1 conj(q1_0) q2_0 conj(q2) = q1 Q0 conj(q2)
    with Q0 = conj(q1_0) q2_0 stored at bonding; rotation vector rv = angle*axis;
    twist = rv.n, bending = rv - twist n; then Law2_ScGeom6D_CohFrictPhys_CohesionMoment
    (useIncrementalForm=False): M_twist = ktw twist n, M_bend = kr bending.
    Returns (M_bend x, y, z, M_twist scalar along n).
    """
    tw, tx, ty, tz = qmul(q1w, q1x, q1y, q1z, q0w, q0x, q0y, q0z)
    dw, dx, dy, dz = qmul(tw, tx, ty, tz, q2w, -q2x, -q2y, -q2z)
    rx, ry, rz = rotation_vector(dw, dx, dy, dz)
    twist = rx * nx + ry * ny + rz * nz
    return kr * (rx - twist * nx), kr * (ry - twist * ny), kr * (rz - twist * nz), ktw * twist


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
def shear_increment(dvx, dvy, dvz, w1x, w1y, w1z, w2x, w2y, w2z, r1, r2, un, irs, nx, ny, nz,
                    dt):  # fmt: skip
    """ScGeom::getIncidentVel (avoidGranularRatcheting) times dt, tangential part, m.

    v_rel = (v2 - v1) alpha + w2 x (-R2 n) - w1 x (R1 n), alpha = (R1+R2)/(R1+R2-un),
    written 1/(1-x) with x = un/(R1+R2) (series for the tiny overlaps).
    """
    x = un * irs
    if abs(x) < 1e-4:
        alpha = 1.0 + x * (1.0 + x * (1.0 + x * (1.0 + x)))
    else:
        alpha = inverse_one_minus(x)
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


@njit(**ARR)
def contact_elastic_energy(k, CF):
    """Elastic energy stored in contact row k, J (:func:`elastic_energy_terms`)."""
    fs2 = CF[k, CF_FS] ** 2 + CF[k, CF_FS + 1] ** 2 + CF[k, CF_FS + 2] ** 2
    mb2 = CF[k, CF_MB] ** 2 + CF[k, CF_MB + 1] ** 2 + CF[k, CF_MB + 2] ** 2
    return elastic_energy_terms(
        CF[k, CF_FN],
        fs2,
        mb2,
        CF[k, CF_MT],
        CF[k, CF_IKN],
        CF[k, CF_IKS],
        CF[k, CF_IKR],
        CF[k, CF_IKTW],
    )


@njit(**ARR)
def clear_contact(k, CI, CF):
    """Erase interaction k (Yade: Law2 returns false): no force, no bond, flags cleared."""
    CI[k, CI_FLAGS] = 0
    CI[k, CI_KIND] = _NO_BOND
    for c in range(CF_FS, CF_FS + 3):
        CF[k, c] = 0.0
    CF[k, CF_FN] = 0.0
    for c in range(CF_MB, CF_MB + 3):
        CF[k, c] = 0.0
    CF[k, CF_MT] = 0.0


@njit(**ARR)
def start_contact(k, nx, ny, nz, CI, CF):
    """A fresh interaction: shear force zeroed, previous normal = current normal."""
    CI[k, CI_FLAGS] = F_LIVE
    CI[k, CI_KIND] = _NO_BOND
    CF[k, CF_FS] = 0.0
    CF[k, CF_FS + 1] = 0.0
    CF[k, CF_FS + 2] = 0.0
    CF[k, CF_NP] = nx
    CF[k, CF_NP + 1] = ny
    CF[k, CF_NP + 2] = nz


@njit(**ARR)
def erase_contact(k, un, CI, CF):
    """Law2 erases k (-Fn > normalAdhesion); returns the elastic energy lost, J.

    The springs' energy of the last step is lost (shear, moments). A bond also loses its
    stretch energy, counted consistently with the trapezoidal works of the integrator:
    Fn_prev^2/2kn + Fn_prev (un - un_prev)/2 (the work done on the normal spring during
    the last step, whose force is not applied any more). An unbonded contact that
    separates gives its normal energy back to the bodies (no loss).
    """
    ikn = CF[k, CF_IKN]
    fn_prev = CF[k, CF_FN]
    loss = contact_elastic_energy(k, CF) - 0.5 * fn_prev * fn_prev * ikn
    if CI[k, CI_KIND] != _NO_BOND:
        loss += 0.5 * fn_prev * fn_prev * ikn + 0.5 * fn_prev * (un - CF[k, CF_UN])
    clear_contact(k, CI, CF)
    CF[k, CF_UN] = un
    return loss


@njit(**ARR)
def make_bond(k, kind, CI, CF, quat):
    """Make contact k cohesive with ``kind`` (Ip2 with setCohesionNow/initCohesion); a
    strong bond stores the zero of its bending/twist angles (initRotations). Fs is kept."""
    CI[k, CI_KIND] = kind
    if kind == _STRONG:
        init_rotations(k, CI[k, CI_I], CI[k, CI_J], quat, CF)


@njit(**INL)
def sphere_geometry(x1, y1, z1, x2, y2, z2, r1, r2):
    """Ig2_Sphere_Sphere_ScGeom: unit normal n (1 -> 2), distance |d| (m), overlap un (m)."""
    dx = x2 - x1
    dy = y2 - y1
    dz = z2 - z1
    dist = math.sqrt(dx * dx + dy * dy + dz * dz)
    un = r1 + r2 - dist
    if dist > 0.0:
        inv = 1.0 / dist
        return dx * inv, dy * inv, dz * inv, dist, un
    return 0.0, 0.0, 1.0, dist, un


@njit(**ARR)
def contact_forces(nc, CI, CF, pos, vel, angvel, quat, radius, fc, tc, dt, full):
    """Law2_ScGeom6D_CohFrictPhys_CohesionMoment::go on every row (fragile=True), J.

    Per row (Yade sign conventions, see the module docstring):

    * geometry (Ig2_Sphere_Sphere_ScGeom): n, un = R1 + R2 - |d|; with ``full``, a
      non-live row becomes an interaction when un >= 0, and a newly touching pair of
      cohering FIXED modules is bonded (Sec. 3.3);
    * normal: Fn = kn un; the interaction is erased if -Fn > normalAdhesion (0 unbonded);
    * shear (incremental): Fs rotated with the frame (:func:`rotate_shear`), then
      Fs -= ks dus (:func:`shear_increment`); limit maxFs = max(0, shearAdhesion + Fn mu);
      beyond it a bond breaks (SetBreakingState, latched as F_BROKEN) and Fs is scaled to
      max(0, Fn mu), dissipating (Fs_trial - Fs).(Fs + Fs_prev)/2ks (Yade's plastic
      dissipation in its trapezoidal form); then Fn < 0 is dropped;
    * strong bonds add :func:`bond_moments`;
    * -(Fn n + Fs) acts on body 1 at the contact point x1 + (R1 - un/2) n, the opposite on
      body 2; the moment M acts as -M on body 1 and +M on body 2.

    ``full=False`` is the bare fixed-list kernel (every row live, no bookkeeping).
    Returns (friction dissipation J, fracture loss J, number of bonds broken).
    """
    fric = 0.0
    frac = 0.0
    nbreak = 0
    for k in range(nc):
        i = np.uint64(CI[k, CI_I])  # unsigned: no negative-index wraparound code
        j = np.uint64(CI[k, CI_J])
        r1 = radius[i]
        r2 = radius[j]
        nx, ny, nz, dist, un = sphere_geometry(
            pos[i, 0], pos[i, 1], pos[i, 2], pos[j, 0], pos[j, 1], pos[j, 2], r1, r2
        )
        if full:
            if CI[k, CI_FLAGS] & F_LIVE == 0:
                if un < 0.0:
                    continue
                start_contact(k, nx, ny, nz, CI, CF)
            if (
                CI[k, CI_ACT] == 0
                and CI[k, CI_KIND] == _NO_BOND
                and CI[k, CI_PAIRKIND] != _NO_BOND
                and CI[k, CI_FLAGS] & F_BROKEN == 0
            ):
                make_bond(k, CI[k, CI_PAIRKIND], CI, CF, quat)  # fixed pair: Sec. 3.3
        kind = CI[k, CI_KIND]
        fn = CF[k, CF_KN] * un
        adh_n = CF[k, CF_ADHN] if kind != _NO_BOND else 0.0
        if -fn > adh_n:
            if kind != _NO_BOND:
                nbreak += 1
            frac += erase_contact(k, un, CI, CF)
            continue
        w1x = angvel[i, 0]
        w1y = angvel[i, 1]
        w1z = angvel[i, 2]
        w2x = angvel[j, 0]
        w2y = angvel[j, 1]
        w2z = angvel[j, 2]
        fsx, fsy, fsz = rotate_shear(
            CF[k, CF_FS],
            CF[k, CF_FS + 1],
            CF[k, CF_FS + 2],
            CF[k, CF_NP],
            CF[k, CF_NP + 1],
            CF[k, CF_NP + 2],
            nx,
            ny,
            nz,
            w1x + w2x,
            w1y + w2y,
            w1z + w2z,
            dt,
        )
        ux, uy, uz = shear_increment(
            vel[j, 0] - vel[i, 0],
            vel[j, 1] - vel[i, 1],
            vel[j, 2] - vel[i, 2],
            w1x,
            w1y,
            w1z,
            w2x,
            w2y,
            w2z,
            r1,
            r2,
            un,
            CF[k, CF_IRS],
            nx,
            ny,
            nz,
            dt,
        )
        ks = CF[k, CF_KS]
        px = fsx  # previous shear force, rotated into the current frame
        py = fsy
        pz = fsz
        fsx -= ks * ux
        fsy -= ks * uy
        fsz -= ks * uz
        mu = CF[k, CF_MU]
        max_fs = (CF[k, CF_ADHS] if kind != _NO_BOND else 0.0) + fn * mu
        if max_fs < 0.0:
            max_fs = 0.0
        fs2 = fsx * fsx + fsy * fsy + fsz * fsz
        if fs2 > max_fs * max_fs:
            broke = kind != _NO_BOND
            if broke:  # SetBreakingState; the moment springs' energy is released
                kind = _NO_BOND
                CI[k, CI_KIND] = _NO_BOND
                CI[k, CI_FLAGS] |= F_BROKEN
                nbreak += 1
                max_fs = max(0.0, fn * mu)
                mb2 = CF[k, CF_MB] ** 2 + CF[k, CF_MB + 1] ** 2 + CF[k, CF_MB + 2] ** 2
                frac += 0.5 * (mb2 * CF[k, CF_IKR] + CF[k, CF_MT] ** 2 * CF[k, CF_IKTW])
                CF[k, CF_MB] = 0.0
                CF[k, CF_MB + 1] = 0.0
                CF[k, CF_MB + 2] = 0.0
                CF[k, CF_MT] = 0.0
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
                * CF[k, CF_IKS]
                * ((tx - fsx) * (fsx + px) + (ty - fsy) * (fsy + py) + (tz - fsz) * (fsz + pz))
            )
            if broke:
                frac += d
            else:
                fric += d
            if fn < 0.0:
                frac += 0.5 * fn * fn * CF[k, CF_IKN]
                fn = 0.0
        CF[k, CF_FS] = fsx
        CF[k, CF_FS + 1] = fsy
        CF[k, CF_FS + 2] = fsz
        CF[k, CF_NP] = nx
        CF[k, CF_NP + 1] = ny
        CF[k, CF_NP + 2] = nz
        CF[k, CF_FN] = fn
        CF[k, CF_UN] = un
        mx = 0.0
        my = 0.0
        mz = 0.0
        if kind == _STRONG:
            mbx, mby, mbz, mt = bond_moments(
                quat[i, 0],
                quat[i, 1],
                quat[i, 2],
                quat[i, 3],
                CF[k, CF_Q0],
                CF[k, CF_Q0 + 1],
                CF[k, CF_Q0 + 2],
                CF[k, CF_Q0 + 3],
                quat[j, 0],
                quat[j, 1],
                quat[j, 2],
                quat[j, 3],
                nx,
                ny,
                nz,
                CF[k, CF_KR],
                CF[k, CF_KTW],
            )
            CF[k, CF_MB] = mbx
            CF[k, CF_MB + 1] = mby
            CF[k, CF_MB + 2] = mbz
            CF[k, CF_MT] = mt
            mx = mbx + mt * nx
            my = mby + mt * ny
            mz = mbz + mt * nz
        # force on body 1: f1 = -(Fn n + Fs); torques a1 n x f1 = -a1 n x Fs, -a2 n x Fs
        f1x = -(fn * nx + fsx)
        f1y = -(fn * ny + fsy)
        f1z = -(fn * nz + fsz)
        a1 = r1 - 0.5 * un
        a2 = r2 - 0.5 * un
        cx = ny * fsz - nz * fsy
        cy = nz * fsx - nx * fsz
        cz = nx * fsy - ny * fsx
        fc[i, 0] += f1x
        fc[i, 1] += f1y
        fc[i, 2] += f1z
        fc[j, 0] -= f1x
        fc[j, 1] -= f1y
        fc[j, 2] -= f1z
        tc[i, 0] += -a1 * cx - mx
        tc[i, 1] += -a1 * cy - my
        tc[i, 2] += -a1 * cz - mz
        tc[j, 0] += -a2 * cx + mx
        tc[j, 1] += -a2 * cy + my
        tc[j, 2] += -a2 * cz + mz
    return fric, frac, nbreak


@njit(**ARR)
def pair_geometry(i, j, pos, radius):
    """:func:`sphere_geometry` of bodies i and j."""
    return sphere_geometry(
        pos[i, 0], pos[i, 1], pos[i, 2], pos[j, 0], pos[j, 1], pos[j, 2], radius[i], radius[j]
    )
