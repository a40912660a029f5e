"""Rigid quasi-static model of the paper's actuators (Sec. 3.1 and the Appendix).

Everything here is pure, vectorised numpy in SI units (metres, newtons, newton-metres,
radians). Modules are rigid spheres of radius ``r``; motion is quasi-static (no inertia, no
gravity). Two actuation mechanisms are modelled:

* **M-I** (Appendix A.1, Fig. 21), used by the square linear actuator with ``k = 1``:
  an active module A rolls over a fixed module B and pushes the module C of another
  frame. ``h`` is the local vertical displacement of C: ``h = 0`` when A is level with B
  and C is directly above A (``alpha = 0``). The admissible ``h`` corresponds to
  ``alpha`` in I_alpha^I = [-arcsin(1/2k), arccos(k/(k+1))) (first attachment of A to B up
  to the alignment of B, A and C), see :func:`h_range_I`.
* **M-III** (Appendix A.2, Figs. 22-23), used by the pump actuator with
  ``k = sqrt(3)/2``: a column of ``Nz`` counter-rotating active modules pushes a wall.
  ``h`` in [-r, r) is the height of the top module above the fixed module it rolls on.

Sign conventions
----------------
* ``eps = +1`` (M-I) / ``direction = +1`` (M-III): the structure moves up, with the
  torques; the force is the *lifting force*. ``-1``: it is pushed down against the torques;
  the force is the *yield force* (Appendix A.1.2). ``lifting <= frictionless <= yield``.
* Where the structure is wedged by friction the force is ``inf`` (Eqs. (19)-(21) for M-I;
  a non-positive denominator or normal force in the recursion (25) for M-III).

A module rolling without slip on its fixed neighbour(s) turns by ``2 * d(alpha)``
(whatever ``k``), hence the paper's ``dphi = 2*pi/3`` per cycle of the square actuator
(alpha sweeps 60 deg) and ``4*arcsin(sqrt(3)/3)`` for the pump.
"""

from __future__ import annotations

import math

import numpy as np

from .errors import ConfigError, WedgedError
from .validation import check_choice, check_int, check_real

__all__ = [
    "K_SQUARE",
    "K_PUMP",
    "DPHI_SQUARE",
    "DPHI_PUMP",
    "h0",
    "alpha_range_I",
    "alpha_cycle",
    "h_of_alpha_I",
    "h_range_I",
    "mi_angles",
    "f_I",
    "wedging_alpha_I",
    "h_groups",
    "n_groups",
    "n_active_square",
    "square_force",
    "pump_s_min",
    "pump_angles",
    "pump_sliding_signs",
    "pump_normal_forces",
    "pump_breakpoints",
    "f_III",
    "pump_h",
    "pump_force",
    "sliding_path_I",
    "sliding_path_III",
    "wedging_mu_pump",
    "efficiency",
    "efficiency_square",
    "efficiency_pump",
]

#: planar distance factor of M-I in the square linear actuator (Appendix A)
K_SQUARE = 1.0
#: planar distance factor of M-III in the pump actuator (Appendix A)
K_PUMP = math.sqrt(3.0) / 2.0
#: revolution of an active module per elongation cycle of the square actuator, rad (Sec. 4.2)
DPHI_SQUARE = 2.0 * math.pi / 3.0
#: revolution of an active module per elongation cycle of the pump actuator, rad (Sec. 4.4)
DPHI_PUMP = 4.0 * math.asin(math.sqrt(3.0) / 3.0)

_SQRT3 = math.sqrt(3.0)


# --------------------------------------------------------------------------- validation
def _r(r) -> float:
    return check_real("r", r, 0.0, None, lo_open=True, unit="m")


def _tau(tau) -> float:
    return check_real("tau", tau, unit="N m")


def _mu(mu) -> float:
    return check_real("mu", mu, 0.0, None)


def _k(k) -> float:
    # k > 1/2 so that arcsin(1/2k) exists; k <= 1 keeps A between B and C (Appendix A).
    return check_real("k", k, 0.5, 1.0, lo_open=True)


def _sign(name: str, value) -> int:
    if isinstance(value, bool):
        raise ConfigError(f"{name} must be -1 or +1, got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ConfigError(f"{name} must be -1 or +1, got {value!r}") from None
    return int(check_choice(name, v, (-1.0, 1.0)))


def _window(window) -> int:
    w = check_int("window", window, 1, 2)
    return w


def _array(name: str, x, unit: str = "") -> np.ndarray:
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(f"{name} must be a real number or array, got {x!r}") from None
    if not np.all(np.isfinite(a)):
        raise ConfigError(f"{name} must be finite{(' (' + unit + ')') if unit else ''}")
    return a


def _ret(a: np.ndarray, scalar: bool):
    return float(a) if scalar else a


# ---------------------------------------------------------------- M-I geometry (A.1)
def h0(r=1.0) -> float:
    """h0 = (3 - sqrt(4 sqrt(3) - 3)) r, m (Sec. 3.1.1, after Eq. (3)).

    The vertical travel of the pushed frame between the first attachment of an active
    module to a fixed module (alpha = -30 deg) and the moment it is level with it
    (alpha = 0), i.e. ``-h0`` is the lower end of the M-I displacement range for ``k = 1``.
    """
    return (3.0 - math.sqrt(4.0 * _SQRT3 - 3.0)) * _r(r)


def alpha_range_I(k=K_SQUARE) -> tuple[float, float]:
    """I_alpha^I = [-arcsin(1/2k), arccos(k/(k+1))), rad (Appendix A.1).

    From the first attachment of A to B to the alignment of B, A and C.
    """
    k = _k(k)
    return (-math.asin(1.0 / (2.0 * k)), math.acos(k / (k + 1.0)))


def alpha_cycle(k=K_PUMP) -> tuple[float, float]:
    """[-arcsin(1/2k), arcsin(1/2k)), rad: one rolling cycle between consecutive attachments.

    This is I_alpha^III of Appendix A.2 and, for M-I, the part of I_alpha^I swept by a
    group-1 module of the square actuator between two reattachments (Sec. 3.1.1).
    """
    k = _k(k)
    a = math.asin(1.0 / (2.0 * k))
    return (-a, a)


def h_of_alpha_I(alpha, r=1.0, k=K_SQUARE):
    """Local displacement h(alpha) of M-I, m: the inverse of Eq. (17).

    In units of 2kr, B = (0, 0), A = (cos alpha, sin alpha), C = (1, xi) with |AC| = 1/k
    (Fig. 21(b)), so ``xi = sin(alpha) + sqrt(k^-2 - (1 - cos alpha)^2)`` and
    ``h = 2kr xi - 2r``.
    """
    r = _r(r)
    k = _k(k)
    a = _array("alpha", alpha, "rad")
    xi = np.sin(a) + np.sqrt(np.maximum(k**-2 - (1.0 - np.cos(a)) ** 2, 0.0))
    return _ret(2.0 * k * r * xi - 2.0 * r, np.ndim(alpha) == 0)


def h_range_I(r=1.0, k=K_SQUARE) -> tuple[float, float]:
    """(h_min, h_max), m: the displacement range of M-I matching I_alpha^I (Appendix A.1).

    ``h_min = h(-arcsin(1/2k))`` (equal to ``-h0(r)`` for k = 1) and ``h_max`` the
    alignment of B, A and C, ``(2 sqrt(3) - 2) r`` for k = 1.
    """
    lo, hi = alpha_range_I(k)
    return (h_of_alpha_I(lo, r, k), h_of_alpha_I(hi, r, k))


def _check_h_I(h: np.ndarray, r: float, k: float) -> np.ndarray:
    lo, hi = h_range_I(r, k)
    tol = 1e-9 * r
    if np.any(h < lo - tol) or np.any(h > hi + tol):
        raise ConfigError(
            f"h must lie in [{lo:.6g}, {hi:.6g}] m for M-I with r = {r:g} m, k = {k:g} "
            "(alpha in I_alpha^I, Appendix A.1)"
        )
    return np.clip(h, lo, hi)


def mi_angles(h, r=1.0, k=K_SQUARE):
    """(alpha, beta), rad, of M-I at local displacement h (m): Eqs. (17)-(18).

    ``alpha`` is the angle of B->A above the horizontal, ``beta`` that of A->C.
    ``xi = (2r + h)/2kr``, ``x = sqrt(1 + xi^2)``, ``a = (x^2 + 1 - k^-2)/2x``,
    ``b = sqrt(1 - a^2)``, ``[cos a, sin a] = a/x [1, xi] + b/x [xi, -1]`` (17),
    ``[cos b, sin b] = k [1 - cos a, xi - sin a]`` (18).
    """
    r = _r(r)
    k = _k(k)
    scalar = np.ndim(h) == 0
    hh = _check_h_I(_array("h", h, "m"), r, k)
    ca, sa, cb, sb = _mi_trig(hh, r, k)
    alpha = np.arctan2(sa, ca)
    beta = np.arctan2(sb, cb)
    if scalar:
        return float(alpha), float(beta)
    return alpha, beta


def _mi_trig(h, r, k):
    xi = (2.0 * r + h) / (2.0 * k * r)
    x = np.sqrt(1.0 + xi * xi)
    a = (x * x + 1.0 - k**-2) / (2.0 * x)
    b = np.sqrt(np.maximum(1.0 - a * a, 0.0))
    ca = (a + b * xi) / x
    sa = (a * xi - b) / x
    cb = k * (1.0 - ca)
    sb = k * (xi - sa)
    return ca, sa, cb, sb


def f_I(h, r, tau, mu=0.0, eps=1, k=K_SQUARE):
    """Vertical force f_I (N) of one M-I primitive at local displacement h (m): Eq. (16).

    ``f_I = tau (sin b + eps mu cos b)/r / (eps mu (1 + k cos(b - a)) + k sin(b - a))``
    with alpha, beta from Eqs. (17)-(18). ``eps = +1``: lifting force f_I^+; ``eps = -1``:
    yield force f_I^-. Where the primitive is wedged -- ``tan(beta) <= mu`` (19) or
    ``k sin(b-a)/(1 + k cos(b-a)) <= mu`` (20), i.e. ``alpha >= alpha_0`` (21) -- the
    yield force is ``inf``; the frictionless force is ``inf`` at the alignment of B, A, C.

    Parameters: h (m, scalar or array in :func:`h_range_I`), r (m), tau (N m), mu (-),
    eps (+1 or -1), k (planar distance factor, 1 for the square actuator).
    """
    r = _r(r)
    tau = _tau(tau)
    mu = _mu(mu)
    eps = _sign("eps", eps)
    k = _k(k)
    scalar = np.ndim(h) == 0
    hh = _check_h_I(_array("h", h, "m"), r, k)
    ca, sa, cb, sb = _mi_trig(hh, r, k)
    s1 = sb * ca - cb * sa  # sin(beta - alpha)
    c1 = cb * ca + sb * sa  # cos(beta - alpha)
    # at the alignment (h = h_max, clipped to it) sin(beta - alpha) is 0 by definition; the
    # formula above leaves a ~1e-8 residue (a square root of rounding) there
    s1 = np.where(hh >= h_range_I(r, k)[1], 0.0, s1)
    num = sb + eps * mu * cb  # Eq. (12) / N
    den = eps * mu * (1.0 + k * c1) + k * s1  # Eq. (15) * r / tau * N
    wedged = (num <= 0.0) | (den <= 0.0)  # Eqs. (19), (20)
    with np.errstate(divide="ignore", invalid="ignore"):
        f = np.where(wedged, np.inf, (tau / r) * num / np.where(wedged, 1.0, den))
    if tau == 0.0:
        f = np.where(wedged, np.inf, 0.0)
    return _ret(f, scalar)


def _wedge_lhs(alpha, k):
    """Left-hand side of inequality (20) as a function of alpha (Appendix A.1.2)."""
    ca, sa = np.cos(alpha), np.sin(alpha)
    cb = k * (1.0 - ca)
    sb = np.sqrt(np.maximum(1.0 - cb * cb, 0.0))
    s1 = sb * ca - cb * sa
    c1 = cb * ca + sb * sa
    return k * s1 / (1.0 + k * c1)


def wedging_alpha_I(mu, k=K_SQUARE):
    """alpha_0 (rad) of Eq. (21): for alpha >= alpha_0 the M-I yield force is infinite.

    Solves ``k sin(b0 - a0)/(1 + k cos(b0 - a0)) = mu`` with ``cos b0 = k (1 - cos a0)``
    (Eq. (18)) on I_alpha^I by bisection (the left-hand side decreases monotonically).
    Returns the lower end of I_alpha^I when mu exceeds the left-hand side there (wedged
    everywhere) and the alignment angle for mu = 0. Vectorised over mu.
    """
    k = _k(k)
    scalar = np.ndim(mu) == 0
    m = _array("mu", mu)
    if np.any(m < 0):
        raise ConfigError("mu must be >= 0")
    lo0, hi0 = alpha_range_I(k)
    lo = np.full(m.shape, lo0)
    hi = np.full(m.shape, hi0)
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        g = _wedge_lhs(mid, k) - m
        lo = np.where(g > 0, mid, lo)
        hi = np.where(g > 0, hi, mid)
    out = 0.5 * (lo + hi)
    out = np.where(_wedge_lhs(lo0, k) <= m, lo0, out)
    out = np.where(m == 0, hi0, out)
    return _ret(out, scalar)


# -------------------------------------------------------- square actuator (Sec. 3.1.1)
def h_groups(dH, r):
    """(h1, h2), m: local displacements of groups 1 and 2 at elongation dH (m), Eqs. (2)-(3).

    ``h1 = (dH + h0) mod 2r - h0``, ``h2 = dH mod 2r``.
    """
    r = _r(r)
    scalar = np.ndim(dH) == 0
    d = _array("dH", dH, "m")
    hh0 = h0(r)
    h1 = np.mod(d + hh0, 2.0 * r) - hh0
    h2 = np.mod(d, 2.0 * r)
    return _ret(h1, scalar), _ret(h2, scalar)


def _p(window: int) -> int:
    return 2 if window == 1 else 3


def n_active_square(Nz, Nx, window=1) -> int:
    """Number of active modules of the square actuator at dH = 0 (Eq. (4) at dH = 0).

    ``n_x ceil((Nz - 1)/p)`` with ``n_x = 2 Nx (Nx + 1)`` modules per level.
    """
    Nz = check_int("Nz", Nz, 1)
    Nx = check_int("Nx", Nx, 1)
    p = _p(_window(window))
    return 2 * Nx * (Nx + 1) * (-(-(Nz - 1) // p))


def _square_state(d, r, Nz, Nx, window):
    """n1, n2, h1, h2 at elongations d (m), all computed from u = d/2r (Eqs. (2)-(5))."""
    Nz = check_int("Nz", Nz, 1)
    Nx = check_int("Nx", Nx, 1)
    p = _p(_window(window))
    if np.any(d < 0):
        raise ConfigError("dH must be >= 0 m (elongation from the initial configuration)")
    nx = 2 * Nx * (Nx + 1)
    rows0 = -(-(Nz - 1) // p)  # ceil((Nz - 1)/p)
    u = d / (2.0 * r)
    left = np.floor((u + p - 1.0) / p).astype(np.int64)  # rows that left group 1, Eq. (4)
    n1 = nx * np.maximum(rows0 - left, 0)
    # distance travelled past the last fixed module by the row that left last, in 2r:
    # Eq. (5) is n_x [t < sqrt(3) - 1] with t = (u - 1) mod p
    t = (u - 1.0) - p * (left - 1)
    in2 = (left >= 1) & (left <= rows0) & (t < _SQRT3 - 1.0)
    n2 = nx * in2.astype(np.int64)
    c0 = h0(r) / (2.0 * r)
    h1 = 2.0 * r * (np.mod(u + c0, 1.0) - c0)  # Eq. (2)
    h2 = 2.0 * r * np.where(in2, t, np.mod(u, 1.0))  # Eq. (3)
    return n1, n2, h1, h2


def n_groups(dH, r, Nz, Nx, window=1):
    """(n1, n2): numbers of active modules in groups 1 and 2 at elongation dH (m), Eqs. (4)-(5).

    ``n1 = n_x (ceil((Nz-1)/p) - floor((dH/2r + p - 1)/p))``,
    ``n2 = n_x floor(((dH/2r + p - sqrt 3) mod p)/(p + 1 - sqrt 3))``, with
    ``n_x = 2 Nx (Nx + 1)`` and p = 2 (window = 1, single) or 3 (window = 2, double).
    Eq. (5) is evaluated in the equivalent form ``n_x [((dH/2r - 1) mod p) < sqrt 3 - 1]``
    (robust at the boundaries). Beyond the paper's formulas (which describe the working
    range), n1 is clipped at 0 and n2 is 0 once the last row of modules has left group 1
    and deactivated, so the force vanishes at full extension (Sec. 3.1.1). Integers.
    """
    r = _r(r)
    scalar = np.ndim(dH) == 0
    d = _array("dH", dH, "m")
    n1, n2, _, _ = _square_state(d, r, Nz, Nx, window)
    if scalar:
        return int(n1), int(n2)
    return n1, n2


def square_force(dH, r, tau, Nz, Nx, mu=0.0, eps=1, window=1):
    """Overall force F_sq (N) of the square linear actuator at elongation dH (m): Eq. (1).

    ``F_sq = n1 f_I(h1) + n2 f_I(h2)`` with Eqs. (2)-(5) and f_I of Eq. (16), k = 1.
    ``eps = +1`` lifting force, ``-1`` yield force (``inf`` where wedged); ``window = 1``
    single-window (p = 2), ``window = 2`` double-window (p = 3) actuator.
    """
    r = _r(r)
    tau = _tau(tau)
    mu = _mu(mu)
    eps = _sign("eps", eps)
    scalar = np.ndim(dH) == 0
    d = np.atleast_1d(_array("dH", dH, "m"))
    n1, n2, h1, h2 = _square_state(d, r, Nz, Nx, window)
    F = np.zeros(d.shape)
    m1 = n1 > 0
    if np.any(m1):
        F[m1] += n1[m1] * f_I(h1[m1], r, tau, mu, eps, K_SQUARE)
    m2 = n2 > 0
    if np.any(m2):
        F[m2] += n2[m2] * f_I(h2[m2], r, tau, mu, eps, K_SQUARE)
    return float(F[0]) if scalar else F


# ---------------------------------------------------------- M-III geometry (A.2)
def _mapdown(s, c, w, k):
    """One step of Eq. (27): (s_i, c_i, w_i) -> (s_{i-1}, c_{i-1}) in units of 2kr."""
    x1 = 2.0 - c
    x2 = w + s
    x = np.sqrt(x1 * x1 + x2 * x2)
    a = (x * x + 1.0 - k**-2) / (2.0 * x)
    b = np.sqrt(np.maximum(1.0 - a * a, 0.0))
    c_prev = (a * x1 + b * x2) / x
    s_prev = (a * x2 - b * x1) / x
    return s_prev, c_prev


def pump_s_min(k=K_PUMP) -> float:
    """s_min of Eq. (28) (dimensionless): minus s_{i-1} of Eq. (27) with w = 0, s_i = 1/2k."""
    k = _k(k)
    s = 1.0 / (2.0 * k)
    s_prev, _ = _mapdown(np.float64(s), np.sqrt(1.0 - s * s), 0.0, k)
    return float(-s_prev)


def pump_angles(h, r, Nz, k=K_PUMP):
    """Geometry of an M-III column of Nz modules at wall displacement h (m): Eqs. (27)-(29).

    Returns a dict of arrays of shape ``(Nz,) + shape(h)``, index 0 = bottom module A_1:
    ``s, c`` (sin, cos alpha_i), ``w`` (Eq. (28), units of 2kr), ``sb, cb`` (sin, cos
    beta_i; beta_n = pi/2 at the wall), ``sp, cp`` (sin, cos (beta_i - alpha_i)) and
    ``spp, cpp`` (sin, cos (beta_{i-1} + alpha_i), zero for i = 1). ``s_n = h/2kr`` and
    h must lie in [-r, r] (I_alpha^III).
    """
    r = _r(r)
    k = _k(k)
    Nz = check_int("Nz", Nz, 1)
    hh = _array("h", h, "m")
    if np.any(hh < -r * (1 + 1e-12)) or np.any(hh > r * (1 + 1e-12)):
        raise ConfigError(f"h must lie in [-r, r] = [{-r:g}, {r:g}] m (Appendix A.2)")
    shape = (Nz,) + hh.shape
    s = np.empty(shape)
    c = np.empty(shape)
    w = np.zeros(shape)
    sb = np.empty(shape)
    cb = np.empty(shape)
    s[-1] = np.clip(hh / (2.0 * k * r), -1.0 / (2 * k), 1.0 / (2 * k))
    c[-1] = np.sqrt(1.0 - s[-1] ** 2)
    sb[-1] = 1.0
    cb[-1] = 0.0
    smin = pump_s_min(k)
    for i in range(Nz - 1, 0, -1):
        w[i] = np.where(s[i] < smin, 1.0 / k, 0.0)  # Eq. (28)
        s[i - 1], c[i - 1] = _mapdown(s[i], c[i], w[i], k)  # Eq. (27)
        sb[i - 1] = k * (w[i] + s[i] - s[i - 1])  # Eq. (29)
        cb[i - 1] = k * (2.0 - c[i] - c[i - 1])
    sp = sb * c - cb * s
    cp = cb * c + sb * s
    spp = np.zeros(shape)
    cpp = np.zeros(shape)
    spp[1:] = sb[:-1] * c[1:] + cb[:-1] * s[1:]
    cpp[1:] = cb[:-1] * c[1:] - sb[:-1] * s[1:]
    return {"s": s, "c": c, "w": w, "sb": sb, "cb": cb, "sp": sp, "cp": cp, "spp": spp, "cpp": cpp}


def _vbar(g, k):
    """Normalised sliding velocity v_i/(r dalpha_i/dt) between A_i and A_{i+1}, Eq. (32).

    Shape ``(Nz - 1,) + shape(h)``.
    """
    s, c = g["s"], g["c"]
    sin_sum = s[:-1] * c[1:] + c[:-1] * s[1:]  # sin(alpha_i + alpha_{i+1})
    spp_next = g["spp"][1:]
    return 2.0 * (spp_next - g["sp"][:-1] + k * sin_sum) / spp_next


def pump_sliding_signs(h, r, Nz, direction=1, k=K_PUMP):
    """Sliding directions eps_i (int8, shape (Nz,) + shape(h)) of Eqs. (30)-(32).

    ``eps_i = direction * sign(v_i)`` for the pair A_i, A_{i+1} (i < Nz), with v_i of Eq.
    (32) (``v_i <= 0`` counts as -1); for the top module against the wall, whose surface
    always slides backwards past the wall while it climbs, ``eps_n = direction``.
    """
    direction = _sign("direction", direction)
    g = pump_angles(h, r, Nz, k)
    return _signs(g, k, direction)


def _signs(g, k, direction):
    shape = g["s"].shape
    e = np.empty(shape, dtype=np.int8)
    e[-1] = direction
    if shape[0] > 1:
        e[:-1] = np.where(_vbar(g, k) > 0.0, direction, -direction)
    return e


def _check_taus(taus, tau, Nz):
    if taus is None:
        return np.full(Nz, tau)
    t = _array("taus", taus, "N m")
    if t.shape != (Nz,):
        raise ConfigError(f"taus must have length Nz = {Nz} (module 1 = bottom), got {t.shape}")
    return t


def pump_normal_forces(h, r, tau, Nz, mu=0.0, direction=1, taus=None, k=K_PUMP):
    """Normal forces N_i (N), shape (Nz,) + shape(h), of the M-III recursion Eq. (25).

    ``N_i = (tau_i/r + N_{i-1} (k s''_i + eps_{i-1} mu (k c''_i + 1)))
    / (k s'_i + eps_i mu (k c'_i + 1))``, ``N_0 = 0``, ``N_n`` against the wall
    (beta_n = pi/2). Once a denominator is not positive, or a module with tau_i > 0 would
    need a non-positive N_i, the column is wedged and that N_i and all above are ``inf``.
    A module with tau_i <= 0 (per-module ``taus``) whose N_i would be negative loses contact
    with the module above (unilateral contact: N_i = 0), a rigid-model approximation.
    """
    r = _r(r)
    tau = _tau(tau)
    mu = _mu(mu)
    direction = _sign("direction", direction)
    Nz = check_int("Nz", Nz, 1)
    t = _check_taus(taus, tau, Nz)
    g = pump_angles(h, r, Nz, k)
    e = _signs(g, k, direction)
    N = np.empty(g["s"].shape)
    prev = np.zeros(g["s"].shape[1:])
    wedged = np.zeros(prev.shape, dtype=bool)
    for i in range(Nz):
        num = t[i] / r
        if i > 0:
            num = num + prev * (k * g["spp"][i] + e[i - 1] * mu * (k * g["cpp"][i] + 1.0))
        den = k * g["sp"][i] + e[i] * mu * (k * g["cp"][i] + 1.0)
        wedged = wedged | (den <= 0.0)
        with np.errstate(divide="ignore", invalid="ignore"):
            Ni = num / np.where(den > 0.0, den, 1.0)
        if t[i] > 0.0:
            # the module's own torque pushes up, yet equilibrium needs tension: locked
            wedged = wedged | (Ni <= 0.0)
        else:
            # an idle or braking module (learned schedules): the contact above opens
            Ni = np.maximum(Ni, 0.0)
        Ni = np.where(wedged, np.inf, Ni)
        N[i] = Ni
        prev = np.where(wedged, 0.0, Ni)
    return N


def f_III(h, r, tau, Nz, mu=0.0, direction=1, taus=None):
    """Vertical force f_III (N) of an M-III column of Nz modules on its wall: Eqs. (22)-(29).

    ``f_III = N_n`` (26) from the recursion (25) with the geometry (27)-(29) and the
    sliding directions eps_i of Eqs. (30)-(32); k = sqrt(3)/2 (pump actuator). ``h`` (m)
    is the height of the top module above its fixed module, in [-r, r). ``direction = +1``
    the column moves up (lifting force), ``-1`` it is pushed down (yield force); ``inf``
    where wedged. ``taus`` (N m, length Nz, module 1 = bottom) overrides the uniform tau.
    """
    scalar = np.ndim(h) == 0
    N = pump_normal_forces(h, r, tau, Nz, mu, direction, taus, K_PUMP)
    return _ret(N[-1], scalar)


def pump_h(dH, r):
    """Local displacement h (m) of the pump's top module at elongation dH (m): Eq. (7).

    ``h = (dH + r) mod 2r - r``.
    """
    r = _r(r)
    scalar = np.ndim(dH) == 0
    d = _array("dH", dH, "m")
    return _ret(np.mod(d + r, 2.0 * r) - r, scalar)


def pump_force(dH, r, tau, Nz, mu=0.0, direction=1):
    """Overall force F_pump (N) of one pump column at elongation dH (m): Eqs. (6)-(7)."""
    return f_III(pump_h(dH, r), r, tau, Nz, mu, direction)


# ------------------------------------------------------------- sliding paths, wedging
def sliding_path_I(k=K_SQUARE, n=20001) -> float:
    """d_I, sliding path of A on C per cycle over the module circumference (Eq. (33) analogue).

    ``d_I = (1/2 pi) int |v/(r dalpha/dt)| dalpha`` over one rolling cycle
    (:func:`alpha_cycle`), where the sliding velocity between A (turning at 2 dalpha/dt)
    and the non-rotating C is ``v = 2r (dbeta/dt - dalpha/dt)``. For k = 1, d_I ~ 0.33.
    """
    k = _k(k)
    lo, hi = alpha_cycle(k)
    a = np.linspace(lo, hi, n)
    beta = np.arccos(k * (1.0 - np.cos(a)))  # Eq. (18), beta in (0, pi)
    return float(np.sum(np.abs(np.diff(beta - a))) / np.pi)


def _pair_cycle(k, n):
    """Sample a pair (A_1, A_2) over one cycle of the upper module: s_2 in I_alpha^III."""
    smax = 1.0 / (2.0 * k)
    s2 = np.linspace(-smax, smax, n)
    r = 1.0
    return pump_angles(2.0 * k * r * s2, r, 2, k)


def sliding_path_III(k=K_PUMP, n=20001) -> float:
    """d_III of Eq. (33), the sliding path between neighbour modules per cycle, ~0.23.

    ``d_III = (1/2 pi) int_{I_alpha^III} |vbar_i(alpha_i)| d alpha_i`` with vbar of Eq.
    (32), integrated along one cycle of a pair (the reattachment jump of alpha_i excluded).
    """
    k = _k(k)
    g = _pair_cycle(k, n)
    a1 = np.arcsin(g["s"][0])
    vb = _vbar(g, k)[0]
    da = np.diff(a1)
    jump = np.abs(da) > 0.5 * math.asin(1.0 / (2.0 * k))
    vm = 0.5 * (vb[1:] + vb[:-1])
    return float(np.sum(np.where(jump, 0.0, np.abs(vm * da))) / (2.0 * np.pi))


def wedging_mu_pump(k=K_PUMP, n=20001) -> float:
    """mu-bar of the remark in Appendix A.2 (dimensionless), ~0.316 for k = sqrt(3)/2.

    For mu_i < mu-bar every denominator ``k s'_i - mu (k c'_i + 1)`` and every coupling
    ``k s''_i - mu (k c''_i + 1)`` of Eq. (25) stays positive whatever the sliding
    directions, so N_i > 0 for all i: no wedging for any h, column height or direction.
    Computed as the minimum over one pair cycle (and the top module at the wall) of
    ``k s'/(k c' + 1)`` and ``k s''/(k c'' + 1)``.
    """
    k = _k(k)
    g = _pair_cycle(k, n)
    m_den = k * g["sp"] / (k * g["cp"] + 1.0)  # i = 1 (pair) and i = 2 (wall)
    m_cpl = k * g["spp"][1] / (k * g["cpp"][1] + 1.0)
    return float(min(m_den.min(), m_cpl.min()))


# ------------------------------------------------------------------- efficiency (8)-(9)
def efficiency(dH, force_per_module, tau, dphi):
    """eta = W_out / W_in (-), Eqs. (8)-(9), from a sampled force curve (trapezoid rule).

    ``W_out = int F-bar d(dH)`` over the samples (dH in m, increasing; force_per_module =
    lifting force per active module in N) and ``W_in = tau * dphi`` (N m times rad).
    Use ``dphi = DPHI_SQUARE`` (2 pi/3) or ``DPHI_PUMP`` (4 arcsin(sqrt 3/3)).
    """
    d = _array("dH", dH, "m")
    f = _array("force_per_module", force_per_module, "N")
    tau = check_real("tau", tau, 0.0, None, lo_open=True, unit="N m")
    dphi = check_real("dphi", dphi, 0.0, None, lo_open=True, unit="rad")
    if d.ndim != 1 or d.shape != f.shape or d.size < 2:
        raise ConfigError("dH and force_per_module must be 1-D arrays of the same length >= 2")
    if np.any(np.diff(d) <= 0):
        raise ConfigError("dH must be strictly increasing")
    w_out = float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(d)))
    return w_out / (tau * dphi)


_GL_X, _GL_W = np.polynomial.legendre.leggauss(12)


def _integrate_pieces(fun, edges, sub=4):
    """Gauss-Legendre quadrature of fun on each [edges[j], edges[j+1]] (smooth pieces)."""
    e = np.asarray(edges, dtype=float)
    t = np.linspace(0.0, 1.0, sub + 1)
    a = (e[:-1, None] + np.diff(e)[:, None] * t[None, :-1]).ravel()
    b = (e[:-1, None] + np.diff(e)[:, None] * t[None, 1:]).ravel()
    mid = 0.5 * (a + b)
    half = 0.5 * (b - a)
    x = mid[:, None] + half[:, None] * _GL_X[None, :]
    y = fun(x.ravel()).reshape(x.shape)
    return float(np.sum(half[:, None] * _GL_W[None, :] * y))


def efficiency_square(r, tau, Nz, Nx, mu=0.0, window=1):
    """eta of the square linear actuator (-), Eqs. (8)-(9), rigid model.

    ``W_out = int_0^{2r} F_sq^+(dH)/n_active d(dH)`` over the first elongation cycle and
    ``W_in = tau * 2 pi/3`` (Sec. 4.2). The integrand is smooth between the reattachment
    at ``dH = 2r - h0``; it is integrated by Gauss-Legendre on the two pieces. Needs at
    least one active module (Nz >= 2). Equals 1 for mu = 0.
    """
    r = _r(r)
    tau = check_real("tau", tau, 0.0, None, lo_open=True, unit="N m")
    n_act = n_active_square(Nz, Nx, window)
    if n_act == 0:
        raise ConfigError("Nz must be >= 2 so that the square actuator has active modules")
    edges = [0.0, 2.0 * r - h0(r), 2.0 * r * (1 - 1e-15)]
    fun = lambda d: square_force(d, r, tau, Nz, Nx, mu, 1, window) / n_act
    return _integrate_pieces(fun, edges) / (tau * DPHI_SQUARE)


def _pump_state(h, r, Nz, direction):
    g = pump_angles(h, r, Nz, K_PUMP)
    e = _signs(g, K_PUMP, direction).astype(np.int64)
    return np.concatenate([(g["w"] > 0).astype(np.int64), e], axis=0)


def pump_breakpoints(r, Nz, direction=1, n_grid=None):
    """h (m) in (-r, r) where the M-III force jumps: a reattachment (w_i changes, Eq. (28))
    or a sliding direction flips (Eq. (30)). Found on a grid and refined by bisection."""
    r = _r(r)
    Nz = check_int("Nz", Nz, 1)
    direction = _sign("direction", direction)
    n_grid = n_grid or max(400, 40 * Nz)
    h = np.linspace(-r, r, n_grid + 1)[:-1] + r / n_grid
    st = _pump_state(h, r, Nz, direction)
    cells = np.nonzero(np.any(st[:, 1:] != st[:, :-1], axis=0))[0]
    lo, hi = h[cells], h[cells + 1]
    s_lo = st[:, cells]
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        same = np.all(_pump_state(mid, r, Nz, direction) == s_lo, axis=0)
        lo = np.where(same, mid, lo)
        hi = np.where(same, hi, mid)
    return 0.5 * (lo + hi)


def efficiency_pump(r, tau, Nz, mu=0.0):
    """eta of the pump actuator (-), Eqs. (8)-(9) with dphi = 4 arcsin(sqrt 3/3) (Sec. 4.4).

    ``W_out = int_0^{2r} F_pump^+(dH)/Nz d(dH)`` over one cycle (Eqs. (6)-(7)), integrated
    by Gauss-Legendre between the jumps of the sawtooth (:func:`pump_breakpoints`).
    Equals 1 for mu = 0 whatever Nz. Raises WedgedError if the lifting force is infinite
    somewhere (mu far above mu-bar).
    """
    r = _r(r)
    tau = check_real("tau", tau, 0.0, None, lo_open=True, unit="N m")
    Nz = check_int("Nz", Nz, 1)
    mu = _mu(mu)
    br = pump_breakpoints(r, Nz, 1) if (Nz > 1 or mu > 0) else np.empty(0)
    edges = np.concatenate([[-r], np.sort(br), [r * (1 - 1e-15)]])
    fun = lambda h: f_III(h, r, tau, Nz, mu, 1) / Nz
    w = _integrate_pieces(fun, edges)
    if not np.isfinite(w):
        raise WedgedError(f"the pump with Nz = {Nz} is wedged by friction mu = {mu:g} in lifting")
    return w / (tau * DPHI_PUMP)
