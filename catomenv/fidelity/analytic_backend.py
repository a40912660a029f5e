"""``fidelity="analytic"``: the rigid quasi-static formulas of the Appendix as a backend.

Natively batched: one :class:`AnalyticBackend` holds ``n_envs`` independent copies of a
scene as structure-of-arrays state, and :meth:`AnalyticBackend.env_step` advances all of
them in one ``@njit(cache=True)`` call (used by the single env with ``n_envs=1`` and by
the native vector env). The :class:`~catomenv.fidelity.base.ActuatorBackend` methods act
on copy 0. Speed (same numbers, bit for bit): from ``PARALLEL_MIN_ENVS`` copies on, chunks
of copies run on Numba's threads (``prange``, one scratch row per chunk); the M-I angle and
force of Eqs. (16)-(17) and the pump geometry of Eqs. (27)-(29) go through direct-mapped
memos keyed by the exact local displacement h (:func:`new_memo`,
:func:`new_geometry_memo`); the push step of M-I scenes runs its four passes in one loop
(``TASK_PUSH_REFERENCE`` keeps the separate passes for the tests); the per-copy helpers
are inlined.

Model (rigid modules, quasi-static, no gravity, lifting direction epsilon = +1):

Square actuator and M-I primitive (mechanism M-I, k = 1, Eqs. (1)-(5), (16)-(18)).
  Module ``i`` (row ``m`` of ``n_x = 2 N_x (N_x + 1)`` modules, ``m = 0 .. R-1`` with
  ``R = ceil((N_z - 1)/p)``) is attached to fixed module number ``a_i`` of its line and
  works at the local displacement ``h_i = Delta H - 2 r a_i``. Under the index rule it
  reattaches (``a_i += 1``) when ``h_i`` reaches the reattachment point
  ``2r - h_0`` (alpha = 30 deg), while fixed modules are left in its line
  (``a_i < a_max = 1 + p m``); after its last reattachment it keeps rolling (group 2 of
  Eq. (3)) and deactivates at the alignment point ``h = 2(sqrt 3 - 1) r`` (alpha = 60 deg,
  Eq. (5)). Its force is ``f_I(h_i)`` of Eq. (16) evaluated with its own torque (f_I is
  linear in tau; a negative torque gives a negative, resisting contribution), capped at
  ``force_cap * tau / r`` in magnitude to regularise the alignment singularity of
  Eq. (16) (the default cap, 20, is never reached on the default dH grid). With every
  module at +tau and the index rule, the total is exactly Eq. (1).
  ``hold``: the module keeps its attachment; past the reattachment point it is blocked
  by the next fixed module of its line (rigid spheres cannot overlap), loses contact with
  the pushed frame and contributes 0 ("stuck") until the index rule is chosen again,
  when it reattaches to the fixed module the index rule would have reached.
  ``release``: no weak connection, contributes 0, its torque does no work; it rides in
  its window and re-engages under the index rule (``hold`` keeps it released).

Pump (mechanism M-III, k = sqrt(3)/2, Eqs. (6)-(7), (22)-(32)).
  The column is a one-degree-of-freedom chain: all angles follow from the top module's
  local displacement ``h`` (Eq. (7)). The wall force is ``f_III`` of Eq. (26) computed
  with per-module torques ``tau_i`` in Eq. (25). A module is *effective* when it and
  every module above it are engaged; non-effective modules enter Eq. (25) with
  ``tau_i = 0`` (a stuck module blocks the modules below it, a released module cannot
  carry load, so the chain is cut there). Contacts between active modules and with the
  wall cannot pull: a negative normal force (from negative torques) is set to 0, the
  contact opens. ``hold`` makes a module stuck at the moment
  its angle would wrap (reattachment); ``release`` and re-engagement as above.

Torque work: a module in contact rolls over an equal sphere, so its rotation is twice the
increment of alpha (2 x 60 deg = 2 pi / 3 per square cycle, 4 arcsin(sqrt 3 / 3) per pump
cycle, as in Eq. (8)); the energy drawn in an increment is ``sum |tau_i| dphi_i`` over the
modules that are engaged (pump: effective) at its start and still at its end. The wall
force is sampled at the end of the increment (point D of Fig. 7), so an increment in which
a module deactivates or gets stuck charges neither its force nor its rolling (both
vanish as dH -> 0). Catch-up rolls of re-engaging modules are not charged.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit, prange

from ..defaults import BACKEND_SCENE, ENV_STEPS_PER_CYCLE, backend_kwargs
from ..errors import ConfigError
from ..validation import check_int, check_real
from .base import (
    RECONNECT_HOLD,
    RECONNECT_INDEX_RULE,
    RECONNECT_RELEASE,
    STATUS_DEACTIVATED,
    STATUS_ENGAGED,
    STATUS_RELEASED,
    STATUS_STUCK,
    ActuatorBackend,
)

# --- constants -------------------------------------------------------------------------
_INDEX = np.int8(RECONNECT_INDEX_RULE)
_HOLD = np.int8(RECONNECT_HOLD)
_RELEASE = np.int8(RECONNECT_RELEASE)
_ENG = np.int8(STATUS_ENGAGED)
_STUCK = np.int8(STATUS_STUCK)
_REL = np.int8(STATUS_RELEASED)
_DEAD = np.int8(STATUS_DEACTIVATED)

SQRT3 = math.sqrt(3.0)
#: h_0 / r of Eq. (2)
H0_UNIT = 3.0 - math.sqrt(4.0 * SQRT3 - 3.0)
#: M-I reattachment angle arcsin(1/2k), k = 1 (rad) and alignment angle (rad)
M1_ALPHA_RE = math.pi / 6.0
M1_ALPHA_ALIGN = math.pi / 3.0
#: M-I local displacement of the alignment point / r (deactivation, Eq. (5))
M1_H_ALIGN_UNIT = 2.0 * (SQRT3 - 1.0)
M1_DPHI_ATTACH = 2.0 * math.pi / 3.0
#: M-III
K3 = SQRT3 / 2.0
M3_ALPHA_MAX = math.asin(1.0 / (2.0 * K3))
M3_DPHI_CYCLE = 4.0 * M3_ALPHA_MAX

TASK_PUSH, TASK_LIFT = 0, 1
#: push through the separate passes (the reference the fused push path is tested against)
TASK_PUSH_REFERENCE = 2
N_MODULE_FEATURES = 7
N_GLOBAL_FEATURES = 6


# --- M-I kernels -----------------------------------------------------------------------
@njit(cache=True)
def m1_geometry(h, r):
    """cos/sin of alpha and beta of mechanism M-I at local displacement h (m), Eqs. (17)-(18).

    k = 1. Returns (cos alpha, sin alpha, cos beta, sin beta).
    """
    k = 1.0
    xi = (2.0 * r + h) / (2.0 * k * r)
    x = math.sqrt(1.0 + xi * xi)
    a = (x * x + 1.0 - k**-2) / (2.0 * x)
    b = math.sqrt(max(1.0 - a * a, 0.0))
    ca = (a + b * xi) / x
    sa = (a * xi - b) / x
    cb = k * (1.0 - ca)
    sb = k * (xi - sa)
    return ca, sa, cb, sb


@njit(cache=True)
def m1_unit_force(h, r, mu):
    """f_I * r / tau of Eq. (16) for the lifting force (epsilon = +1, k = 1), dimensionless."""
    k = 1.0
    ca, sa, cb, sb = m1_geometry(h, r)
    s1 = sb * ca - cb * sa  # sin(beta - alpha)
    c1 = cb * ca + sb * sa  # cos(beta - alpha)
    return (sb + mu * cb) / (mu * (1.0 + k * c1) + k * s1)


@njit(cache=True)
def m1_alpha(h, r):
    """Rolling angle alpha (rad) of M-I at local displacement h (m), Eq. (17)."""
    ca, sa, cb, sb = m1_geometry(h, r)
    return math.atan2(sa, ca)


#: slots of the direct-mapped memo of m1_alpha / m1_unit_force (a power of 2)
MEMO_SLOTS = 64


def new_memo() -> np.ndarray:
    """Empty direct-mapped memo of m1_alpha (rows 0/1: keys h in m, values) and
    m1_unit_force (rows 2/3), slot ``int(|h| 1e12) & (MEMO_SLOTS - 1)``; keys NaN: no hit.

    Both are pure functions of h for the fixed r and mu of a backend, so a hit (exact
    equality of h) returns the very number the function would compute.
    """
    m = np.zeros((4, MEMO_SLOTS))
    m[0] = np.nan
    m[2] = np.nan
    return m


@njit(cache=True, inline="always")
def m1_reconnect(H, a, status, alpha, amax, mode, r, h0, h_align, memo):
    """Apply the reconnection controls at elongation H (m) before an increment (Sec. 3.3).

    release -> released; index rule on a stuck or released module -> reattach to the
    fixed module the index rule reaches at H (never backwards) or deactivate.
    """
    a_rule = int(math.floor((H + h0) / (2.0 * r)))
    for i in range(a.shape[0]):
        s = status[i]
        if s == _DEAD:
            continue
        m = mode[i]
        if m == _RELEASE:
            status[i] = _REL
        elif m == _INDEX and (s == _STUCK or s == _REL):
            ai = a_rule
            if ai > amax[i]:
                ai = amax[i]
            if ai > a[i]:
                a[i] = ai
            h = H - 2.0 * r * a[i]
            if a[i] == amax[i] and h >= h_align:
                status[i] = _DEAD
                alpha[i] = M1_ALPHA_ALIGN
            else:
                status[i] = _ENG
                kk = int(abs(h) * 1e12) & (MEMO_SLOTS - 1)  # memo_alpha, inlined
                if memo[0, kk] == h:
                    alpha[i] = memo[1, kk]
                else:
                    alpha[i] = m1_alpha(h, r)
                    memo[0, kk] = h
                    memo[1, kk] = alpha[i]


@njit(cache=True, inline="always")
def m1_move(H_new, a, status, alpha, amax, mode, torque, r, h0, h_align, memo):
    """Advance the engaged modules to elongation H_new (m); return the energy drawn (J).

    Index rule: reattach at h = 2r - h0 while fixed modules remain; hold: blocked there
    (stuck); every mode: deactivate at the alignment point after the last reattachment.
    Energy drawn = sum |tau_i| * 2 * (increment of alpha), rolling over an equal sphere,
    over the modules still engaged at the end of the increment (the force is sampled there
    too, so a module that stops pushing during the increment is charged for neither).
    """
    h_re = 2.0 * r - h0
    w = 0.0
    for i in range(a.shape[0]):
        if status[i] != _ENG:
            continue
        phi0 = 2.0 * alpha[i] + M1_DPHI_ATTACH * a[i]
        h = H_new - 2.0 * r * a[i]
        if mode[i] == _HOLD and a[i] < amax[i] and h >= h_re:
            status[i] = _STUCK
            alpha[i] = M1_ALPHA_RE
        else:
            while h >= h_re and a[i] < amax[i]:
                a[i] += 1
                h -= 2.0 * r
            if a[i] == amax[i] and h >= h_align:
                status[i] = _DEAD
                alpha[i] = M1_ALPHA_ALIGN
            else:
                kk = int(abs(h) * 1e12) & (MEMO_SLOTS - 1)  # memo_alpha, inlined
                if memo[0, kk] == h:
                    alpha[i] = memo[1, kk]
                else:
                    alpha[i] = m1_alpha(h, r)
                    memo[0, kk] = h
                    memo[1, kk] = alpha[i]
        if status[i] == _ENG:  # charged like the force: only if still pushing at the end
            dphi = 2.0 * alpha[i] + M1_DPHI_ATTACH * a[i] - phi0
            w += abs(torque[i]) * dphi
    return w


@njit(cache=True, inline="always")
def m1_forces(H, a, status, torque, r, tau, mu, cap, fmod, memo):
    """Per-module M-I forces (N) into fmod and their sum, Eqs. (1) and (16).

    Engaged module i: f = (tau_i / r) * f_I(h_i) r / tau_max-free factor, |f| <= cap tau / r.
    """
    total = 0.0
    fmax = cap * tau / r
    for i in range(a.shape[0]):
        if status[i] == _ENG:
            h = H - 2.0 * r * a[i]
            kk = int(abs(h) * 1e12) & (MEMO_SLOTS - 1)  # memo_unit_force, inlined
            if memo[2, kk] == h:
                g = memo[3, kk]
            else:
                g = m1_unit_force(h, r, mu)
                memo[2, kk] = h
                memo[3, kk] = g
            f = torque[i] / r * g
            if f > fmax:
                f = fmax
            elif f < -fmax:
                f = -fmax
            fmod[i] = f
            total += f
        else:
            fmod[i] = 0.0
    return total


@njit(cache=True)
def m1_init(H, a, status, alpha, fmod, amax, r, h0, h_align):
    """Index-rule configuration at elongation H (m): attachments, deactivations, angles."""
    for i in range(a.shape[0]):
        ai = int(math.floor((H + h0) / (2.0 * r)))
        if ai > amax[i]:
            ai = amax[i]
        a[i] = ai
        h = H - 2.0 * r * ai
        if ai == amax[i] and h >= h_align:
            status[i] = _DEAD
            alpha[i] = M1_ALPHA_ALIGN
        else:
            status[i] = _ENG
            alpha[i] = m1_alpha(h, r)
        fmod[i] = 0.0


# --- M-III kernels ---------------------------------------------------------------------
@njit(cache=True, inline="always")
def m3_lower(s, c, w, k):
    """(c_{i-1}, s_{i-1}) from (s_i, c_i) and w_i, Eq. (27)."""
    # same operation order as catomenv.analytic._mapdown: the sliding signs of Eq. (30)
    # at symmetric configurations (v_i = 0 up to rounding) then agree bit for bit
    x1 = 2.0 - c
    x2 = w + s
    x = math.sqrt(x1 * x1 + x2 * x2)
    a = (x * x + 1.0 - k**-2) / (2.0 * x)
    b = math.sqrt(max(1.0 - a * a, 0.0))
    return (a * x1 + b * x2) / x, (a * x2 - b * x1) / x


@njit(cache=True)
def m3_s_min(k):
    """s_min of Eq. (28): minus s_{i-1} when A_i is at a reattachment point (w_i = 0)."""
    s = 1.0 / (2.0 * k)
    c = math.sqrt(1.0 - s * s)
    cl, sl = m3_lower(s, c, 0.0, k)
    return -sl


@njit(cache=True, inline="always")
def m3_geometry(h, r, k, s_min, s, c, sb, cb):
    """Angles of a column of n M-III modules at top displacement h (m), Eqs. (27)-(29).

    Fills s, c (sin, cos alpha_i) and sb, cb (sin, cos beta_i); index 0 is A_1 (bottom),
    n-1 is A_n (top, beta_n = pi/2).
    """
    n = s.shape[0]
    smax = 1.0 / (2.0 * k)
    s[n - 1] = min(max(h / (2.0 * k * r), -smax), smax)
    c[n - 1] = math.sqrt(1.0 - s[n - 1] * s[n - 1])
    sb[n - 1] = 1.0
    cb[n - 1] = 0.0
    for i in range(n - 1, 0, -1):
        w = 1.0 / k if s[i] < s_min else 0.0
        cl, sl = m3_lower(s[i], c[i], w, k)
        c[i - 1] = cl
        s[i - 1] = sl
        sb[i - 1] = k * (w + s[i] - sl)
        cb[i - 1] = k * (2.0 - c[i] - cl)


#: slots of the direct-mapped memo of the pump geometry (a power of 2)
GEOM_SLOTS = 32


def new_geometry_memo(n: int) -> np.ndarray:
    """Empty memo of :func:`m3_geometry_memo` for n modules (row: h, s, c, sb, cb, alpha)."""
    m = np.zeros((GEOM_SLOTS, 1 + 5 * n))
    m[:, 0] = np.nan
    return m


@njit(cache=True, inline="always")
def m3_geometry_memo(h, r, k, s_min, s, c, sb, cb, ang, gm):
    """:func:`m3_geometry` at h (m) and ang[i] = atan2(s_i, c_i) (rad) through a
    direct-mapped memo keyed by the exact h: a pure function of h for the fixed r, k of a
    backend, so a hit gives the very numbers the functions compute."""
    n = s.shape[0]
    kk = int(abs(h) * 1e12) & (GEOM_SLOTS - 1)
    if gm[kk, 0] == h:
        for i in range(n):
            s[i] = gm[kk, 1 + i]
            c[i] = gm[kk, 1 + n + i]
            sb[i] = gm[kk, 1 + 2 * n + i]
            cb[i] = gm[kk, 1 + 3 * n + i]
            ang[i] = gm[kk, 1 + 4 * n + i]
    else:
        m3_geometry(h, r, k, s_min, s, c, sb, cb)
        gm[kk, 0] = h
        for i in range(n):
            ang[i] = math.atan2(s[i], c[i])
            gm[kk, 1 + i] = s[i]
            gm[kk, 1 + n + i] = c[i]
            gm[kk, 1 + 2 * n + i] = sb[i]
            gm[kk, 1 + 3 * n + i] = cb[i]
            gm[kk, 1 + 4 * n + i] = ang[i]


@njit(cache=True, inline="always")
def m3_forces(s, c, sb, cb, taus, r, k, mu, direction, N):
    """Normal forces N_i (N) of Eq. (25) with N_0 = 0; returns f_III = N_n, Eq. (26).

    Sliding directions epsilon_i = direction * sign(v_i) of Eqs. (30)-(32) between A_i and
    A_{i+1} (v_i <= 0 counts as -1); between A_n and the wall epsilon_n = direction, as in
    :func:`catomenv.analytic.pump_sliding_signs`. A negative N_i (possible only with
    negative torques) is set to 0: the contact opens. mu < 0.316 (no wedging) is assumed.
    """
    n = s.shape[0]
    prev = 0.0
    eps_prev = 1.0
    for i in range(n):
        sp = sb[i] * c[i] - cb[i] * s[i]
        cp = cb[i] * c[i] + sb[i] * s[i]
        if i < n - 1:
            spp_next = sb[i] * c[i + 1] + cb[i] * s[i + 1]
            sin_sum = s[i] * c[i + 1] + c[i] * s[i + 1]
            vnum = spp_next - sp + k * sin_sum  # sign of v_i, Eq. (32): vnum / spp_next
            v_pos = (vnum > 0.0 and spp_next > 0.0) or (vnum < 0.0 and spp_next < 0.0)
            eps = direction * (1.0 if v_pos else -1.0)
        else:
            eps = float(direction)
        num = taus[i] / r
        if i > 0:
            spp = sb[i - 1] * c[i] + cb[i - 1] * s[i]
            cpp = cb[i - 1] * c[i] - sb[i - 1] * s[i]
            num += prev * (k * spp + eps_prev * mu * (k * cpp + 1.0))
        Ni = num / (k * sp + eps * mu * (k * cp + 1.0))
        if Ni < 0.0:
            Ni = 0.0  # contacts between active modules cannot pull: the contact opens
        N[i] = Ni
        prev = Ni
        eps_prev = eps
    return prev


@njit(cache=True, inline="always")
def m3_top_h(H, r):
    """Local displacement h (m) of the top module at elongation H (m), Eq. (7)."""
    x = H + r
    return x - math.floor(x / (2.0 * r)) * (2.0 * r) - r


@njit(cache=True, inline="always")
def m3_effective(status, eff):
    """eff_i = module i and every module above it engaged (the chain to the wall is intact)."""
    ok = True
    for i in range(status.shape[0] - 1, -1, -1):
        ok = ok and status[i] == _ENG
        eff[i] = ok


@njit(cache=True, inline="always")
def m3_update(H, r, k, s_min, mode, status, alpha, att, s, c, sb, cb, eff, torque, moving, ang, gm):
    """New geometry at H (m): detect reattachments (alpha wraps), stuck modules, energy (J).

    Called after the wall moved to H (``moving``) or with the wall still (``not moving``,
    only the status of stuck modules is refreshed).
    """
    m3_effective(status, eff)
    m3_geometry_memo(m3_top_h(H, r), r, k, s_min, s, c, sb, cb, ang, gm)
    w = 0.0
    for i in range(s.shape[0]):
        an = ang[i]
        wrap = moving and an < alpha[i] - M3_ALPHA_MAX
        dalpha = an - alpha[i] + (2.0 * M3_ALPHA_MAX if wrap else 0.0)
        stuck_now = False
        if wrap:
            att[i] += 1
            if status[i] == _ENG and mode[i] == _HOLD:
                status[i] = _STUCK
                stuck_now = True
        if eff[i] and moving and not stuck_now:
            w += abs(torque[i]) * 2.0 * dalpha
        alpha[i] = an
    return w


@njit(cache=True, inline="always")
def m3_reconnect(mode, status):
    """Reconnection controls before an increment: release; index rule re-engages."""
    for i in range(status.shape[0]):
        if mode[i] == _RELEASE:
            status[i] = _REL
        elif mode[i] == _INDEX:
            status[i] = _ENG


@njit(cache=True, inline="always")
def m3_wall_force(status, eff, torque, taus, s, c, sb, cb, r, k, mu, cap, tau, N):
    """f_III (N) with effective torques (0 below a cut of the chain), Eqs. (25)-(26)."""
    m3_effective(status, eff)
    for i in range(status.shape[0]):
        taus[i] = torque[i] if eff[i] else 0.0
    m3_forces(s, c, sb, cb, taus, r, k, mu, 1.0, N)
    fmax = cap * tau / r * status.shape[0]
    for i in range(status.shape[0]):
        if N[i] > fmax:
            N[i] = fmax
        elif N[i] < -fmax:
            N[i] = -fmax
    return N[status.shape[0] - 1]


# --- shared env-step helpers -----------------------------------------------------------
@njit(cache=True, inline="always")
def decode_action(act, tau, torque, mode):
    """Flat action row (2n,) in [-1, 1] -> torque (N m) and reconnection mode (int8).

    Interleaved per module: act[2i] = u_tau (torque = clip(u, -1, 1) * tau),
    act[2i+1] = u_rec: < -1/3 release, [-1/3, 1/3) hold, >= 1/3 index rule.
    """
    for i in range(torque.shape[0]):
        u = act[2 * i]
        if u > 1.0:
            u = 1.0
        elif u < -1.0:
            u = -1.0
        torque[i] = u * tau
        v = act[2 * i + 1]
        if v < -1.0 / 3.0:
            mode[i] = _RELEASE
        elif v < 1.0 / 3.0:
            mode[i] = _HOLD
        else:
            mode[i] = _INDEX


@njit(cache=True)
def all_finite(a):
    """True if every entry of the 2-D array ``a`` is finite (no temporary arrays)."""
    for e in range(a.shape[0]):
        for j in range(a.shape[1]):
            if not math.isfinite(a[e, j]):
                return False
    return True


@njit(cache=True)
def _max_exponent32(u):
    """Largest exponent field (bits 23-30) over the float32 bit patterns u (branch-free
    max, vectorised); 0x7F800000 means some entry is inf or NaN."""
    m = np.uint32(0)
    for i in range(u.shape[0]):
        v = u[i] & np.uint32(0x7F800000)
        m = v if v > m else m
    return m


@njit(cache=True)
def _max_exponent64(u):
    """As :func:`_max_exponent32` for float64 bit patterns (0x7FF0000000000000: inf/NaN)."""
    m = np.uint64(0)
    for i in range(u.shape[0]):
        v = u[i] & np.uint64(0x7FF0000000000000)
        m = v if v > m else m
    return m


def actions_finite(a: np.ndarray) -> bool:
    """True if every entry of the C-contiguous float32/float64 array ``a`` is finite.

    Same answer as :func:`all_finite`, from the exponent bits (no branch per entry).
    """
    if a.dtype == np.float32:
        return _max_exponent32(a.reshape(-1).view(np.uint32)) != 0x7F800000
    if a.dtype == np.float64:
        return _max_exponent64(a.reshape(-1).view(np.uint64)) != 0x7FF0000000000000
    return bool(all_finite(np.asarray(a, dtype=np.float64).reshape(a.shape[0], -1)))


@njit(cache=True)
def _clip1(x):
    if x > 1.0:
        return 1.0
    if x < -1.0:
        return -1.0
    return x


@njit(cache=True, inline="always")
def write_obs(obs, phase_n, att_n, fmod, status, fscale, glob):
    """Observation row: n x 7 module features then 6 globals (see catomenv.envs.core)."""
    n = status.shape[0]
    for i in range(n):
        j = N_MODULE_FEATURES * i
        st = status[i]
        if st == _DEAD:
            for q in range(N_MODULE_FEATURES):
                obs[j + q] = 0.0
            obs[j + 6] = 1.0
            continue
        obs[j] = _clip1(phase_n[i])
        a = att_n[i]
        obs[j + 1] = 0.0 if a < 0.0 else (1.0 if a > 1.0 else a)
        obs[j + 2] = _clip1(fmod[i] / fscale)
        obs[j + 3] = 1.0 if st == _ENG else 0.0
        obs[j + 4] = 1.0 if st == _STUCK else 0.0
        obs[j + 5] = 1.0 if st == _REL else 0.0
        obs[j + 6] = 0.0
    j = N_MODULE_FEATURES * n
    for q in range(N_GLOBAL_FEATURES):
        obs[j + q] = glob[q]


@njit(cache=True, inline="always")
def finish_step(
    e,
    F,
    W,
    mv,
    n_eng,
    all_dead,
    H,
    t,
    stall,
    task,
    payload,
    w_energy,
    dH,
    n,
    tau,
    r,
    max_steps,
    stall_limit,
    stroke,
    cycle,
    fscale,
    rew,
    rforce,
    renergy,
    force,
    work,
    moved,
    term,
    trunc,
    glob,
):
    """Counters, termination, reward terms (see catomenv.envs.core) and global features."""
    t[e] += 1
    if task == TASK_LIFT:
        stall[e] = 0 if mv else stall[e] + 1
    else:
        stall[e] = 0 if n_eng > 0 else stall[e] + 1
    unit = n * tau / r
    if task == TASK_LIFT:
        rf = payload / unit if mv else 0.0
    else:
        rf = F / unit
    re = -w_energy * W / (unit * dH)
    rforce[e] = rf
    renergy[e] = re
    rew[e] = rf + re
    force[e] = F
    work[e] = W
    moved[e] = mv
    done = all_dead or H[e] >= stroke * (1.0 - 1e-12) or stall[e] >= stall_limit
    term[e] = done
    trunc[e] = (not done) and t[e] >= max_steps
    glob[0] = min(max(H[e] / stroke, 0.0), 1.0)
    ph = H[e] - math.floor(H[e] / cycle) * cycle
    glob[1] = ph / cycle
    glob[2] = _clip1(F / (n * fscale))
    glob[3] = min(t[e] / max_steps, 1.0)
    glob[4] = _clip1(payload / (n * fscale)) if task == TASK_LIFT else 0.0
    glob[5] = min(stall[e] / stall_limit, 1.0)


@njit(cache=True)
def m1_env_range(
    lo,
    hi,
    actions,
    H,
    H0,
    nmov,
    t,
    stall,
    a,
    status,
    alpha,
    fmod,
    amax,
    torque,
    mode,
    phase_n,
    att_n,
    glob,
    memo,
    r,
    tau,
    mu,
    cap,
    h0,
    h_align,
    dH,
    task,
    payload,
    w_energy,
    max_steps,
    stall_limit,
    stroke,
    cycle,
    fscale,
    att_scale,
    obs,
    rew,
    rforce,
    renergy,
    force,
    work,
    moved,
    term,
    trunc,
):
    """One env step of copies lo .. hi-1 of an M-I scene (square actuator or primitive)."""
    n = a.shape[1]
    h_re = 2.0 * r - h0
    for e in range(lo, hi):
        if task == TASK_PUSH:
            # push: per module decode, reconnect (old H), move (new H), force, in one pass:
            # the operations of decode_action, m1_reconnect, m1_move and m1_forces in the
            # same order (same numbers; TASK_PUSH_REFERENCE runs the separate passes)
            H_old = H[e]
            nmov[e] += 1
            H[e] = H0[e] + nmov[e] * dH
            H_new = H[e]
            a_rule = int(math.floor((H_old + h0) / (2.0 * r)))
            act = actions[e]
            ae = a[e]
            se = status[e]
            al = alpha[e]
            fm = fmod[e]
            W = 0.0
            F = 0.0
            fmax = cap * tau / r
            n_eng = 0
            all_dead = True
            for i in range(n):
                u = act[2 * i]
                if u > 1.0:
                    u = 1.0
                elif u < -1.0:
                    u = -1.0
                tq = u * tau
                torque[i] = tq
                v = act[2 * i + 1]
                if v < -1.0 / 3.0:
                    m = _RELEASE
                elif v < 1.0 / 3.0:
                    m = _HOLD
                else:
                    m = _INDEX
                mode[i] = m
                s = se[i]
                # m1_reconnect
                if s != _DEAD:
                    if m == _RELEASE:
                        se[i] = _REL
                    elif m == _INDEX and (s == _STUCK or s == _REL):
                        ai = a_rule
                        if ai > amax[i]:
                            ai = amax[i]
                        if ai > ae[i]:
                            ae[i] = ai
                        h = H_old - 2.0 * r * ae[i]
                        if ae[i] == amax[i] and h >= h_align:
                            se[i] = _DEAD
                            al[i] = M1_ALPHA_ALIGN
                        else:
                            se[i] = _ENG
                            kk = int(abs(h) * 1e12) & (MEMO_SLOTS - 1)
                            if memo[0, kk] == h:
                                al[i] = memo[1, kk]
                            else:
                                al[i] = m1_alpha(h, r)
                                memo[0, kk] = h
                                memo[1, kk] = al[i]
                # m1_move
                if se[i] == _ENG:
                    phi0 = 2.0 * al[i] + M1_DPHI_ATTACH * ae[i]
                    h = H_new - 2.0 * r * ae[i]
                    if m == _HOLD and ae[i] < amax[i] and h >= h_re:
                        se[i] = _STUCK
                        al[i] = M1_ALPHA_RE
                    else:
                        while h >= h_re and ae[i] < amax[i]:
                            ae[i] += 1
                            h -= 2.0 * r
                        if ae[i] == amax[i] and h >= h_align:
                            se[i] = _DEAD
                            al[i] = M1_ALPHA_ALIGN
                        else:
                            kk = int(abs(h) * 1e12) & (MEMO_SLOTS - 1)
                            if memo[0, kk] == h:
                                al[i] = memo[1, kk]
                            else:
                                al[i] = m1_alpha(h, r)
                                memo[0, kk] = h
                                memo[1, kk] = al[i]
                    if se[i] == _ENG:
                        dphi = 2.0 * al[i] + M1_DPHI_ATTACH * ae[i] - phi0
                        W += abs(tq) * dphi
                # m1_forces
                st = se[i]
                if st == _ENG:
                    h = H_new - 2.0 * r * ae[i]
                    kk = int(abs(h) * 1e12) & (MEMO_SLOTS - 1)
                    if memo[2, kk] == h:
                        g = memo[3, kk]
                    else:
                        g = m1_unit_force(h, r, mu)
                        memo[2, kk] = h
                        memo[3, kk] = g
                    f = tq / r * g
                    if f > fmax:
                        f = fmax
                    elif f < -fmax:
                        f = -fmax
                    fm[i] = f
                    F += f
                else:
                    fm[i] = 0.0
                n_eng += st == _ENG
                all_dead = all_dead and st == _DEAD
                phase_n[i] = al[i] / M1_ALPHA_ALIGN if st != _REL else 0.0
                att_n[i] = ae[i] / att_scale
            finish_step(e, F, W, True, n_eng, all_dead, H, t, stall, task, payload, w_energy,
                        dH, n, tau, r, max_steps, stall_limit, stroke, cycle, fscale, rew,
                        rforce, renergy, force, work, moved, term, trunc, glob)  # fmt: skip
            write_obs(obs[e], phase_n, att_n, fmod[e], status[e], fscale, glob)
            continue
        decode_action(actions[e], tau, torque, mode)
        m1_reconnect(H[e], a[e], status[e], alpha[e], amax, mode, r, h0, h_align, memo)
        mv = True
        if task == TASK_LIFT:
            f0 = m1_forces(H[e], a[e], status[e], torque, r, tau, mu, cap, fmod[e], memo)
            mv = f0 >= payload
        W = 0.0
        if mv:
            nmov[e] += 1
            H[e] = H0[e] + nmov[e] * dH
            W = m1_move(H[e], a[e], status[e], alpha[e], amax, mode, torque, r, h0, h_align, memo)
        F = m1_forces(H[e], a[e], status[e], torque, r, tau, mu, cap, fmod[e], memo)
        n_eng = 0
        all_dead = True
        for i in range(n):
            st = status[e, i]
            n_eng += st == _ENG
            all_dead = all_dead and st == _DEAD
            phase_n[i] = alpha[e, i] / M1_ALPHA_ALIGN if st != _REL else 0.0
            att_n[i] = a[e, i] / att_scale
        finish_step(
            e,
            F,
            W,
            mv,
            n_eng,
            all_dead,
            H,
            t,
            stall,
            task,
            payload,
            w_energy,
            dH,
            n,
            tau,
            r,
            max_steps,
            stall_limit,
            stroke,
            cycle,
            fscale,
            rew,
            rforce,
            renergy,
            force,
            work,
            moved,
            term,
            trunc,
            glob,
        )
        write_obs(obs[e], phase_n, att_n, fmod[e], status[e], fscale, glob)


@njit(cache=True)
def m1_env_step(
    actions,
    H,
    H0,
    nmov,
    t,
    stall,
    a,
    status,
    alpha,
    fmod,
    amax,
    torque,
    mode,
    phase_n,
    att_n,
    glob,
    memo,
    r,
    tau,
    mu,
    cap,
    h0,
    h_align,
    dH,
    task,
    payload,
    w_energy,
    max_steps,
    stall_limit,
    stroke,
    cycle,
    fscale,
    att_scale,
    obs,
    rew,
    rforce,
    renergy,
    force,
    work,
    moved,
    term,
    trunc,
):
    """One env step of every copy, serially (see :func:`m1_env_range`)."""
    m1_env_range(
        0,
        H.shape[0],
        actions,
        H,
        H0,
        nmov,
        t,
        stall,
        a,
        status,
        alpha,
        fmod,
        amax,
        torque,
        mode,
        phase_n,
        att_n,
        glob,
        memo,
        r,
        tau,
        mu,
        cap,
        h0,
        h_align,
        dH,
        task,
        payload,
        w_energy,
        max_steps,
        stall_limit,
        stroke,
        cycle,
        fscale,
        att_scale,
        obs,
        rew,
        rforce,
        renergy,
        force,
        work,
        moved,
        term,
        trunc,
    )


@njit(cache=True, parallel=True)
def m1_env_step_par(
    actions,
    H,
    H0,
    nmov,
    t,
    stall,
    a,
    status,
    alpha,
    fmod,
    amax,
    torque2,
    mode2,
    phase_n2,
    att_n2,
    glob2,
    memo2,
    r,
    tau,
    mu,
    cap,
    h0,
    h_align,
    dH,
    task,
    payload,
    w_energy,
    max_steps,
    stall_limit,
    stroke,
    cycle,
    fscale,
    att_scale,
    obs,
    rew,
    rforce,
    renergy,
    force,
    work,
    moved,
    term,
    trunc,
):
    """One env step of every copy, chunks of copies in parallel (prange).

    Scratch arrays carry one row per chunk; every copy is advanced by :func:`m1_env_range`
    exactly as in the serial :func:`m1_env_step` (copies are independent: same numbers).
    """
    nch = torque2.shape[0]
    N = H.shape[0]
    for ch in prange(nch):
        lo = ch * N // nch
        hi = (ch + 1) * N // nch
        m1_env_range(
            lo,
            hi,
            actions,
            H,
            H0,
            nmov,
            t,
            stall,
            a,
            status,
            alpha,
            fmod,
            amax,
            torque2[ch],
            mode2[ch],
            phase_n2[ch],
            att_n2[ch],
            glob2[ch],
            memo2[ch],
            r,
            tau,
            mu,
            cap,
            h0,
            h_align,
            dH,
            task,
            payload,
            w_energy,
            max_steps,
            stall_limit,
            stroke,
            cycle,
            fscale,
            att_scale,
            obs,
            rew,
            rforce,
            renergy,
            force,
            work,
            moved,
            term,
            trunc,
        )


@njit(cache=True)
def m3_env_range(
    lo,
    hi,
    actions,
    H,
    H0,
    nmov,
    t,
    stall,
    att,
    status,
    alpha,
    fmod,
    torque,
    mode,
    phase_n,
    att_n,
    glob,
    s,
    c,
    sb,
    cb,
    eff,
    taus,
    ang,
    gmemo,
    r,
    tau,
    mu,
    cap,
    k,
    s_min,
    dH,
    task,
    payload,
    w_energy,
    max_steps,
    stall_limit,
    stroke,
    cycle,
    fscale,
    att_scale,
    obs,
    rew,
    rforce,
    renergy,
    force,
    work,
    moved,
    term,
    trunc,
):
    """One env step of copies lo .. hi-1 of the pump (M-III column)."""
    n = att.shape[1]
    for e in range(lo, hi):
        decode_action(actions[e], tau, torque, mode)
        m3_reconnect(mode, status[e])
        mv = True
        if task == TASK_LIFT:
            m3_geometry_memo(m3_top_h(H[e], r), r, k, s_min, s, c, sb, cb, ang, gmemo)
            f0 = m3_wall_force(
                status[e], eff, torque, taus, s, c, sb, cb, r, k, mu, cap, tau, fmod[e]
            )
            mv = f0 >= payload
        W = 0.0
        if mv:
            nmov[e] += 1
            H[e] = H0[e] + nmov[e] * dH
        W = m3_update(
            H[e],
            r,
            k,
            s_min,
            mode,
            status[e],
            alpha[e],
            att[e],
            s,
            c,
            sb,
            cb,
            eff,
            torque,
            mv,
            ang,
            gmemo,
        )
        F = m3_wall_force(status[e], eff, torque, taus, s, c, sb, cb, r, k, mu, cap, tau, fmod[e])
        n_eng = 0
        for i in range(n):
            st = status[e, i]
            n_eng += st == _ENG
            phase_n[i] = 1.0 if st == _STUCK else alpha[e, i] / M3_ALPHA_MAX
            att_n[i] = att[e, i] / att_scale
        finish_step(
            e,
            F,
            W,
            mv,
            n_eng,
            False,
            H,
            t,
            stall,
            task,
            payload,
            w_energy,
            dH,
            n,
            tau,
            r,
            max_steps,
            stall_limit,
            stroke,
            cycle,
            fscale,
            rew,
            rforce,
            renergy,
            force,
            work,
            moved,
            term,
            trunc,
            glob,
        )
        write_obs(obs[e], phase_n, att_n, fmod[e], status[e], fscale, glob)


@njit(cache=True)
def m3_env_step(
    actions,
    H,
    H0,
    nmov,
    t,
    stall,
    att,
    status,
    alpha,
    fmod,
    torque,
    mode,
    phase_n,
    att_n,
    glob,
    s,
    c,
    sb,
    cb,
    eff,
    taus,
    ang,
    gmemo,
    r,
    tau,
    mu,
    cap,
    k,
    s_min,
    dH,
    task,
    payload,
    w_energy,
    max_steps,
    stall_limit,
    stroke,
    cycle,
    fscale,
    att_scale,
    obs,
    rew,
    rforce,
    renergy,
    force,
    work,
    moved,
    term,
    trunc,
):
    """One env step of every copy, serially (see :func:`m3_env_range`)."""
    m3_env_range(
        0,
        H.shape[0],
        actions,
        H,
        H0,
        nmov,
        t,
        stall,
        att,
        status,
        alpha,
        fmod,
        torque,
        mode,
        phase_n,
        att_n,
        glob,
        s,
        c,
        sb,
        cb,
        eff,
        taus,
        ang,
        gmemo,
        r,
        tau,
        mu,
        cap,
        k,
        s_min,
        dH,
        task,
        payload,
        w_energy,
        max_steps,
        stall_limit,
        stroke,
        cycle,
        fscale,
        att_scale,
        obs,
        rew,
        rforce,
        renergy,
        force,
        work,
        moved,
        term,
        trunc,
    )


@njit(cache=True, parallel=True)
def m3_env_step_par(
    actions,
    H,
    H0,
    nmov,
    t,
    stall,
    att,
    status,
    alpha,
    fmod,
    torque2,
    mode2,
    phase_n2,
    att_n2,
    glob2,
    s2,
    c2,
    sb2,
    cb2,
    eff2,
    taus2,
    ang2,
    gmemo2,
    r,
    tau,
    mu,
    cap,
    k,
    s_min,
    dH,
    task,
    payload,
    w_energy,
    max_steps,
    stall_limit,
    stroke,
    cycle,
    fscale,
    att_scale,
    obs,
    rew,
    rforce,
    renergy,
    force,
    work,
    moved,
    term,
    trunc,
):
    """One env step of every copy, chunks of copies in parallel (prange).

    Scratch arrays carry one row per chunk; every copy is advanced by :func:`m3_env_range`
    exactly as in the serial :func:`m3_env_step` (copies are independent: same numbers).
    """
    nch = torque2.shape[0]
    N = H.shape[0]
    for ch in prange(nch):
        lo = ch * N // nch
        hi = (ch + 1) * N // nch
        m3_env_range(
            lo,
            hi,
            actions,
            H,
            H0,
            nmov,
            t,
            stall,
            att,
            status,
            alpha,
            fmod,
            torque2[ch],
            mode2[ch],
            phase_n2[ch],
            att_n2[ch],
            glob2[ch],
            s2[ch],
            c2[ch],
            sb2[ch],
            cb2[ch],
            eff2[ch],
            taus2[ch],
            ang2[ch],
            gmemo2[ch],
            r,
            tau,
            mu,
            cap,
            k,
            s_min,
            dH,
            task,
            payload,
            w_energy,
            max_steps,
            stall_limit,
            stroke,
            cycle,
            fscale,
            att_scale,
            obs,
            rew,
            rforce,
            renergy,
            force,
            work,
            moved,
            term,
            trunc,
        )


@njit(cache=True)
def reset_envs(
    mask,
    H0s,
    kind,
    H,
    H0,
    nmov,
    t,
    stall,
    cum_work,
    att,
    status,
    alpha,
    fmod,
    amax,
    r,
    h0,
    h_align,
    k,
    s_min,
    s,
    c,
    sb,
    cb,
    phase_n,
    att_n,
    glob,
    stroke,
    cycle,
    fscale,
    att_scale,
    task,
    payload,
    obs,
):
    """Reset every copy e with mask[e] to the index-rule configuration at H0s[e] (m)."""
    n = att.shape[1]
    for e in range(H.shape[0]):
        if not mask[e]:
            continue
        Hs = H0s[e]
        H[e] = Hs
        H0[e] = Hs
        nmov[e] = 0
        t[e] = 0
        stall[e] = 0
        cum_work[e] = 0.0
        if kind == 1:
            m1_init(Hs, att[e], status[e], alpha[e], fmod[e], amax, r, h0, h_align)
            for i in range(n):
                phase_n[i] = alpha[e, i] / M1_ALPHA_ALIGN
        else:
            m3_geometry(m3_top_h(Hs, r), r, k, s_min, s, c, sb, cb)
            for i in range(n):
                status[e, i] = _ENG
                fmod[e, i] = 0.0
                att[e, i] = 0
                alpha[e, i] = math.atan2(s[i], c[i])
                phase_n[i] = alpha[e, i] / M3_ALPHA_MAX
        for i in range(n):
            att_n[i] = att[e, i] / att_scale
        glob[0] = min(max(Hs / stroke, 0.0), 1.0)
        glob[1] = (Hs - math.floor(Hs / cycle) * cycle) / cycle
        glob[2] = 0.0
        glob[3] = 0.0
        glob[4] = _clip1(payload / (n * fscale)) if task == TASK_LIFT else 0.0
        glob[5] = 0.0
        write_obs(obs[e], phase_n, att_n, fmod[e], status[e], fscale, glob)


#: below this many copies env_step stays serial (thread start-up would cost more)
PARALLEL_MIN_ENVS = 256


def parallel_chunks(n_envs: int) -> int:
    """Number of chunks of copies for the parallel env step: Numba's thread count for
    ``n_envs >= PARALLEL_MIN_ENVS`` (1 = serial). Results do not depend on it."""
    import numba

    if n_envs < PARALLEL_MIN_ENVS:
        return 1
    return max(1, min(int(numba.get_num_threads()), n_envs))


# --- scene parameters ------------------------------------------------------------------
#: scene -> its keyword arguments (ranges and defaults: catomenv.defaults.BACKEND_SCENE)
SCENE_KWARGS = {k: tuple(v) for k, v in BACKEND_SCENE.items()}


def scene_params(scene: str, kw: dict, dem: bool = False) -> dict:
    """Validate the scene keyword arguments (ConfigError naming the kwarg and its range).

    :func:`catomenv.defaults.backend_kwargs` plus, for the M-I scenes, ``amax``: the
    reattachments available to each active module (int64, (n_active,)).
    """
    p = backend_kwargs(scene, kw, dem=dem)
    if scene == "square":
        pp = 2 if p["window"] == 1 else 3
        n_x = 2 * p["Nx"] * (p["Nx"] + 1)
        rows = -(-(p["Nz"] - 1) // pp)
        p["amax"] = np.repeat(1 + pp * np.arange(rows, dtype=np.int64), n_x)
    elif scene == "primitive":
        p["amax"] = np.array([p["n_reattach"]], dtype=np.int64)
    return p


class Scales(NamedTuple):
    """Normalisation scales of a scene, the same for every fidelity (see ActuatorBackend)."""

    stroke: float  # m, elongation at full extension
    cycle: float  # m, elongation of one cycle (2r)
    phase_scale: float  # rad, |phase| / phase_scale <= 1 over one attachment
    attachment_scale: float  # -, attachment indices are normalised by this
    force_scale: float  # N, typical magnitude of one module's contact force
    dphi_cycle: float  # rad, rolling angle of one module over one cycle (Eq. (8))


def scene_scales(scene: str, p: dict) -> Scales:
    """The :class:`Scales` of ``scene`` with validated parameters ``p`` (:func:`scene_params`).

    M-I (square, primitive): stroke ``2 r a_max + 2 (sqrt 3 - 1) r`` (the last row's
    deactivation, Eq. (5)), phase scale the alignment angle pi/3, force scale 8 tau/r.
    Pump: stroke ``2 r n_cycles``, phase scale arcsin(1/sqrt 3), force scale
    ``4 tau/r max(1, Nz/2)``.
    """
    r, tau = p["r"], p["tau"]
    if scene == "pump":
        n = p["Nz"]
        return Scales(2.0 * r * p["n_cycles"], 2.0 * r, M3_ALPHA_MAX, float(p["n_cycles"] + 1),
                      4.0 * tau / r * max(1.0, 0.5 * n), M3_DPHI_CYCLE)  # fmt: skip
    amax = int(p["amax"].max())
    return Scales(2.0 * r * amax + M1_H_ALIGN_UNIT * r, 2.0 * r, M1_ALPHA_ALIGN,
                  float(max(amax, 1)), 8.0 * tau / r, M1_DPHI_ATTACH)  # fmt: skip


class AnalyticBackend(ActuatorBackend):
    """Rigid quasi-static backend for ``scene`` in {"square", "pump", "primitive"}.

    Parameters (keyword, SI): square: ``Nz`` (2-512, default 8), ``Nx`` (1-64, default 2),
    ``window`` (1 single, 2 double; p = 2 or 3 in Eq. (4)); primitive: ``n_reattach``
    (reattachments available before the last fixed module, default 1); pump: ``Nz``
    (modules in the column, default 10), ``n_cycles`` (stroke in cycles of 2r, default 2).
    All: ``mu`` (friction coefficient, square/primitive [0, 1] default 0.1, pump [0, 0.3]
    default 0.04), ``E`` (Pa, accepted for interface compatibility; rigid modules ignore
    it), ``r`` (m), ``tau`` (N m), ``force_cap`` (per-module force cap in tau/r, default 20).
    ``n_envs`` independent copies are held and stepped together by :meth:`env_step`.
    """

    fidelity = "analytic"

    def __init__(self, scene: str, n_envs: int = 1, **kwargs):
        self.scene = scene
        self.params = p = scene_params(scene, kwargs)
        self.n_envs = check_int("n_envs", n_envs, 1, 1 << 22)
        self.r, self.tau, self.mu = p["r"], p["tau"], p["mu"]
        self.cap = p["force_cap"]
        r = self.r
        sc = scene_scales(scene, p)
        self.stroke, self.cycle, self.phase_scale = sc.stroke, sc.cycle, sc.phase_scale
        self.attachment_scale, self.force_scale, self.dphi_cycle = sc[3:]
        if scene in ("square", "primitive"):
            self.kind = 1
            self.amax = p["amax"]
            self.n_active = int(self.amax.shape[0])
            self.h0 = H0_UNIT * r
            self.h_align = M1_H_ALIGN_UNIT * r
        else:
            self.kind = 3
            self.n_active = p["Nz"]
            self.s_min = float(m3_s_min(K3))
        N, n = self.n_envs, self.n_active
        self.H = np.zeros(N)
        self.H0 = np.zeros(N)  # elongation at reset (m); H = H0 + nmov * dH in env_step
        self.nmov = np.zeros(N, dtype=np.int64)
        self.t = np.zeros(N, dtype=np.int64)
        self.stall = np.zeros(N, dtype=np.int64)
        self.att = np.zeros((N, n), dtype=np.int64)
        self.status = np.zeros((N, n), dtype=np.int8)
        self.alpha = np.zeros((N, n))
        self.fmod = np.zeros((N, n))
        self.cum_work = np.zeros(N)
        # scratch (one env at a time inside the kernels)
        self._torque = np.zeros(n)
        self._mode = np.zeros(n, dtype=np.int8)
        self._phase_n = np.zeros(n)
        self._att_n = np.zeros(n)
        self._glob = np.zeros(N_GLOBAL_FEATURES)
        self._s, self._c = np.zeros(n), np.zeros(n)
        self._sb, self._cb = np.zeros(n), np.zeros(n)
        self._eff = np.zeros(n, dtype=np.bool_)
        self._taus = np.zeros(n)
        self._memo = new_memo()
        self._scratch1 = (self._torque, self._mode, self._phase_n, self._att_n, self._glob)
        self._ang = np.zeros(n)
        self._gmemo = new_geometry_memo(n)
        if self.kind == 1:
            self._scratch1 += (self._memo,)
        else:
            self._scratch1 += (self._s, self._c, self._sb, self._cb, self._eff, self._taus)
            self._scratch1 += (self._ang, self._gmemo)
        # many copies: chunks of copies stepped in parallel, one scratch row per chunk
        self._nch = parallel_chunks(N)
        self._scratch2 = tuple(
            np.ascontiguousarray(np.broadcast_to(x, (self._nch,) + x.shape)).copy()
            for x in self._scratch1
        )
        # interface controls (copy 0)
        self._ctl_torque = np.zeros(n)
        self._ctl_mode = np.zeros(n, dtype=np.int8)
        self.n_obs = N_MODULE_FEATURES * n + N_GLOBAL_FEATURES
        self.obs = np.zeros((N, self.n_obs), dtype=np.float32)
        self.rew = np.zeros(N)
        self.rforce = np.zeros(N)
        self.renergy = np.zeros(N)
        self.force = np.zeros(N)
        self.work = np.zeros(N)
        self.moved = np.zeros(N, dtype=np.bool_)
        self.term = np.zeros(N, dtype=np.bool_)
        self.trunc = np.zeros(N, dtype=np.bool_)
        self._dummy_amax = np.zeros(n, dtype=np.int64)
        self.dH_iface = -1.0
        self.configure_task()
        self.reset_copies(np.ones(N, dtype=np.bool_), np.zeros(N))

    # -- task (env layer) ----------------------------------------------------------------
    def configure_task(
        self,
        task: str = "push",
        dH: float | None = None,
        payload: float = 0.0,
        w_energy: float = 0.0,
        max_steps: int = 1 << 30,
        stall_limit: int = 8,
    ) -> None:
        """Task parameters used by :meth:`env_step` (validated by the env layer)."""
        self.task = TASK_LIFT if task == "lift" else TASK_PUSH
        self.dH = self.cycle / ENV_STEPS_PER_CYCLE if dH is None else float(dH)
        self.payload = float(payload)
        self.w_energy = float(w_energy)
        self.max_steps = int(max_steps)
        self.stall_limit = int(stall_limit)

    def reset_copy(self, e: int, elongation: float = 0.0) -> None:
        """Reset copy ``e`` to the index-rule configuration at ``elongation`` (m)."""
        mask = np.zeros(self.n_envs, dtype=np.bool_)
        mask[e] = True
        H0s = np.zeros(self.n_envs)
        H0s[e] = elongation
        self.reset_copies(mask, H0s)

    def reset_copies(self, mask: np.ndarray, elongations: np.ndarray) -> None:
        """Reset every copy ``e`` with ``mask[e]`` to ``elongations[e]`` (m), one kernel call."""
        el = np.asarray(elongations, dtype=np.float64)
        if np.any(mask & ((el < 0.0) | (el >= self.stroke) | ~np.isfinite(el))):
            raise ConfigError(f"elongation out of range; allowed [0, {self.stroke!r}) m")
        self.dH_iface = -1.0
        reset_envs(
            mask,
            el,
            self.kind,
            self.H,
            self.H0,
            self.nmov,
            self.t,
            self.stall,
            self.cum_work,
            self.att,
            self.status,
            self.alpha,
            self.fmod,
            getattr(self, "amax", self._dummy_amax),
            self.r,
            getattr(self, "h0", 0.0),
            getattr(self, "h_align", 0.0),
            K3,
            getattr(self, "s_min", 0.0),
            self._s,
            self._c,
            self._sb,
            self._cb,
            self._phase_n,
            self._att_n,
            self._glob,
            self.stroke,
            self.cycle,
            self.force_scale,
            self.attachment_scale,
            self.task,
            self.payload,
            self.obs,
        )

    def env_step(self, actions: np.ndarray) -> None:
        """Advance every copy by one env step with flat actions (n_envs, 2 n_active).

        Results are left in ``obs``, ``rew``, ``rforce``, ``renergy``, ``force``, ``work``,
        ``moved``, ``term``, ``trunc`` (arrays of length n_envs).
        """
        par = self._nch > 1
        scr = self._scratch2 if par else self._scratch1
        if self.kind == 1:
            (m1_env_step_par if par else m1_env_step)(
                actions,
                self.H,
                self.H0,
                self.nmov,
                self.t,
                self.stall,
                self.att,
                self.status,
                self.alpha,
                self.fmod,
                self.amax,
                *scr,
                self.r,
                self.tau,
                self.mu,
                self.cap,
                self.h0,
                self.h_align,
                self.dH,
                self.task,
                self.payload,
                self.w_energy,
                self.max_steps,
                self.stall_limit,
                self.stroke,
                self.cycle,
                self.force_scale,
                self.attachment_scale,
                self.obs,
                self.rew,
                self.rforce,
                self.renergy,
                self.force,
                self.work,
                self.moved,
                self.term,
                self.trunc,
            )
        else:
            (m3_env_step_par if par else m3_env_step)(
                actions,
                self.H,
                self.H0,
                self.nmov,
                self.t,
                self.stall,
                self.att,
                self.status,
                self.alpha,
                self.fmod,
                *scr,
                self.r,
                self.tau,
                self.mu,
                self.cap,
                K3,
                self.s_min,
                self.dH,
                self.task,
                self.payload,
                self.w_energy,
                self.max_steps,
                self.stall_limit,
                self.stroke,
                self.cycle,
                self.force_scale,
                self.attachment_scale,
                self.obs,
                self.rew,
                self.rforce,
                self.renergy,
                self.force,
                self.work,
                self.moved,
                self.term,
                self.trunc,
            )
        self.cum_work += self.work

    # -- ActuatorBackend interface (copy 0) ---------------------------------------------
    def reset(self, seed: int | None = None, elongation: float = 0.0) -> None:
        self._ctl_torque[:] = 0.0
        self._ctl_mode[:] = RECONNECT_INDEX_RULE
        self.reset_copy(0, elongation)

    def set_controls(self, torque: np.ndarray, reconnect: np.ndarray) -> None:
        torque = np.asarray(torque, dtype=np.float64).reshape(-1)
        reconnect = np.asarray(reconnect).reshape(-1)
        if torque.shape[0] != self.n_active or reconnect.shape[0] != self.n_active:
            raise ConfigError(f"torque and reconnect need {self.n_active} entries")
        if not np.all(np.isfinite(torque)):
            raise ConfigError("torque contains NaN or inf")
        if not np.all(np.isin(reconnect, (_INDEX, _HOLD, _RELEASE))):
            raise ConfigError("reconnect entries must be RECONNECT_INDEX_RULE, HOLD or RELEASE")
        self._ctl_torque[:] = torque
        self._ctl_mode[:] = reconnect.astype(np.int8)

    def _advance(self, dH: float, payload: float | None) -> tuple[float, bool]:
        dH = check_real("dH", dH, 0.0, self.cycle / 2.0, unit="m")
        tq, md = self._ctl_torque, self._ctl_mode
        H = float(self.H[0])
        a, st, al, fm = self.att[0], self.status[0], self.alpha[0], self.fmod[0]
        mv = True
        if self.kind == 1:
            m1_reconnect(H, a, st, al, self.amax, md, self.r, self.h0, self.h_align, self._memo)
            if payload is not None:
                f0 = m1_forces(H, a, st, tq, self.r, self.tau, self.mu, self.cap, fm, self._memo)
                mv = f0 >= payload
            W = 0.0
            if mv and dH > 0.0:
                H = self._grid_advance(dH)
                W = m1_move(
                    H, a, st, al, self.amax, md, tq, self.r, self.h0, self.h_align, self._memo
                )
            F = m1_forces(H, a, st, tq, self.r, self.tau, self.mu, self.cap, fm, self._memo)
        else:
            m3_reconnect(md, st)
            args = (self._s, self._c, self._sb, self._cb)
            m3_geometry(m3_top_h(H, self.r), self.r, K3, self.s_min, *args)
            if payload is not None:
                f0 = m3_wall_force(
                    st,
                    self._eff,
                    tq,
                    self._taus,
                    *args,
                    self.r,
                    K3,
                    self.mu,
                    self.cap,
                    self.tau,
                    fm,
                )
                mv = f0 >= payload
            if mv and dH > 0.0:
                H = self._grid_advance(dH)
            W = m3_update(
                H,
                self.r,
                K3,
                self.s_min,
                md,
                st,
                al,
                a,
                *args,
                self._eff,
                tq,
                mv and dH > 0.0,
                self._ang,
                self._gmemo,
            )
            F = m3_wall_force(
                st, self._eff, tq, self._taus, *args, self.r, K3, self.mu, self.cap, self.tau, fm
            )
        self.H[0] = H
        self.cum_work[0] += W
        return float(F), bool(mv)

    def _grid_advance(self, dH: float) -> float:
        """H of copy 0 after one more increment dH: H0 + n dH while dH repeats (no drift)."""
        if dH != self.dH_iface:
            self.H0[0] = self.H[0]
            self.nmov[0] = 0
            self.dH_iface = dH
        self.nmov[0] += 1
        return float(self.H0[0] + self.nmov[0] * dH)

    def quasi_static_step(self, dH: float) -> float:
        return self._advance(dH, None)[0]

    def lift_step(self, dH: float, payload: float) -> tuple[float, bool]:
        payload = check_real("payload", payload, 0.0, None, unit="N")
        return self._advance(dH, payload)

    @property
    def elongation(self) -> float:
        return float(self.H[0])

    def module_state(self) -> dict[str, np.ndarray]:
        st = self.status[0].copy()
        if self.kind == 1:
            phase = np.where(st == STATUS_RELEASED, 0.0, self.alpha[0])
        else:
            phase = np.where(st == STATUS_STUCK, M3_ALPHA_MAX, self.alpha[0])
        return {
            "phase": phase,
            "attachment": self.att[0].copy(),
            "contact_force": self.fmod[0].copy(),
            "status": st,
            "working": st == STATUS_ENGAGED,
        }

    def torque_work(self) -> float:
        return float(self.cum_work[0])
