"""The DEM fidelities' jam reference (:func:`catomenv.envs.reference.rule_force` at one
elongation) as scalar Numba kernels.

The env step of the DEM fidelities compares the measured wall force with the rigid model's
force of the paper's rule at the new elongation (the ``jammed`` and ``wedged`` flags).
Through :mod:`catomenv.analytic`, vectorised NumPy code called with one elongation, that
cost 0.2-0.5 ms per env step (pump Nz = 4 to 10), 10-15 % of a dynamic pump step. These
kernels evaluate the same formulas for one elongation with the very operations of
:mod:`catomenv.analytic` in its order (only + - * / sqrt, floor, mod, min and max: no
transcendental function, so no library can round differently), hence the same numbers bit
for bit (tested against ``rule_force`` on dense grids of elongations, frictions and sizes,
including the wedged ``inf``). The constants that :mod:`catomenv.analytic` computes with
transcendental functions (``k**-2``, ``s_min`` of Eq. (28), ``h0``, the M-I range) are
taken from it, not recomputed. Where NumPy would refuse the input (a local displacement
outside its range, a non-finite elongation) the kernel returns NaN and
:class:`RuleForce` calls :func:`~catomenv.envs.reference.rule_force` itself, so errors are
unchanged.

* :func:`pump_rule_force`: Eqs. (6)-(7), (25)-(32) (``analytic.pump_force``);
* :func:`mi_force`: Eqs. (16)-(18) (``analytic.f_I``, lifting, k of the scene);
* :func:`square_rule_force`: Eqs. (1)-(5) (``analytic.square_force``);
* :func:`primitive_rule_force`: the M-I primitive under the index rule.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .. import analytic as A
from .._numba import KERNEL, invalidate_stale_kernels

invalidate_stale_kernels()


@njit(**KERNEL)
def pump_rule_force(H, r, tau, nz, mu, k, kinv2, s_min, s, c, sb, cb):
    """Force (N) of a pump column of nz modules at elongation H (m) under the paper's rule
    (lifting, every module at tau): ``analytic.pump_force``, ``inf`` where wedged. s, c,
    sb, cb (nz,) are scratch (sin, cos of alpha_i and beta_i)."""
    h = (H + r) % (2.0 * r) - r  # Eq. (7), np.mod
    if not (h >= -r * (1 + 1e-12) and h <= r * (1 + 1e-12)):
        return math.nan
    # Eqs. (27)-(29), analytic.pump_angles
    smax = 1.0 / (2.0 * k)
    top = nz - 1
    s[top] = min(max(h / (2.0 * k * r), -1.0 / (2.0 * k)), smax)
    c[top] = math.sqrt(1.0 - s[top] * s[top])
    sb[top] = 1.0
    cb[top] = 0.0
    for i in range(top, 0, -1):
        w = 1.0 / k if s[i] < s_min else 0.0
        x1 = 2.0 - c[i]
        x2 = w + s[i]
        x = math.sqrt(x1 * x1 + x2 * x2)
        a = (x * x + 1.0 - kinv2) / (2.0 * x)
        b = math.sqrt(max(1.0 - a * a, 0.0))
        c[i - 1] = (a * x1 + b * x2) / x
        s[i - 1] = (a * x2 - b * x1) / x
        sb[i - 1] = k * (w + s[i] - s[i - 1])
        cb[i - 1] = k * (2.0 - c[i] - c[i - 1])
    # Eq. (25) with the sliding signs of Eqs. (30)-(32), analytic.pump_normal_forces
    prev = 0.0
    wedged = False
    e_prev = 1.0
    Ni = 0.0
    for i in range(nz):
        sp = sb[i] * c[i] - cb[i] * s[i]
        cp = cb[i] * c[i] + sb[i] * s[i]
        if i < top:
            spp_next = sb[i] * c[i + 1] + cb[i] * s[i + 1]
            sin_sum = s[i] * c[i + 1] + c[i] * s[i + 1]
            vbar = 2.0 * (spp_next - sp + k * sin_sum) / spp_next
            e = 1.0 if vbar > 0.0 else -1.0
        else:
            e = 1.0
        num = tau / r
        if i > 0:
            spp = sb[i - 1] * c[i] + cb[i - 1] * s[i]
            cpp = cb[i - 1] * c[i] - sb[i - 1] * s[i]
            num = num + prev * (k * spp + e_prev * mu * (k * cpp + 1.0))
        den = k * sp + e * mu * (k * cp + 1.0)
        wedged = wedged or den <= 0.0
        Ni = num / (den if den > 0.0 else 1.0)
        if tau > 0.0:
            wedged = wedged or Ni <= 0.0
        else:
            Ni = Ni if (Ni >= 0.0 or Ni != Ni) else 0.0  # np.maximum(Ni, 0)
        if wedged:
            Ni = math.inf
        prev = 0.0 if wedged else Ni
        e_prev = e
    return Ni


@njit(**KERNEL)
def mi_force(h, r, tau, mu, k, kinv2, lo, hi):
    """Lifting force f_I^+ (N) of one M-I primitive at local displacement h (m), Eq. (16)
    (``analytic.f_I``, eps = +1); NaN outside [lo, hi] (the range ``analytic`` refuses)."""
    tol = 1e-9 * r
    if not (h >= lo - tol and h <= hi + tol):
        return math.nan
    hh = min(max(h, lo), hi)
    xi = (2.0 * r + hh) / (2.0 * k * r)  # Eqs. (17)-(18), analytic._mi_trig
    x = math.sqrt(1.0 + xi * xi)
    a = (x * x + 1.0 - kinv2) / (2.0 * x)
    b = math.sqrt(max(1.0 - a * a, 0.0))
    ca = (a + b * xi) / x
    sa = (a * xi - b) / x
    cb = k * (1.0 - ca)
    sb = k * (xi - sa)
    s1 = sb * ca - cb * sa
    c1 = cb * ca + sb * sa
    if hh >= hi:
        s1 = 0.0
    num = sb + mu * cb
    den = mu * (1.0 + k * c1) + k * s1
    wedged = num <= 0.0 or den <= 0.0
    if tau == 0.0:
        return math.inf if wedged else 0.0
    return math.inf if wedged else (tau / r) * num / den


@njit(**KERNEL)
def square_rule_force(H, r, tau, nz, nx_, mu, window, h0, kinv2, lo, hi):
    """Force (N) of the square actuator (nz x nx_, window 1 single / 2 double) at
    elongation H (m) under the paper's rule: Eq. (1) with the groups of Eqs. (2)-(5)
    (``analytic.square_force``, lifting); NaN where ``analytic`` refuses."""
    if not H >= 0.0 or not math.isfinite(H):
        return math.nan
    p = 2 if window == 1 else 3
    nx = 2 * nx_ * (nx_ + 1)
    rows0 = -(-(nz - 1) // p)
    u = H / (2.0 * r)
    left = np.int64(math.floor((u + p - 1.0) / p))
    n1 = nx * max(rows0 - left, 0)
    t = (u - 1.0) - p * (left - 1)
    in2 = left >= 1 and left <= rows0 and t < math.sqrt(3.0) - 1.0
    n2 = nx if in2 else 0
    c0 = h0 / (2.0 * r)
    F = 0.0
    if n1 > 0:
        f = mi_force(2.0 * r * ((u + c0) % 1.0 - c0), r, tau, mu, 1.0, kinv2, lo, hi)
        F += n1 * f
    if n2 > 0:
        f = mi_force(2.0 * r * (t if in2 else u % 1.0), r, tau, mu, 1.0, kinv2, lo, hi)
        F += n2 * f
    return F


@njit(**KERNEL)
def primitive_rule_force(H, r, tau, mu, amax, h0, kinv2, lo, hi):
    """Force (N) of the M-I primitive at elongation H (m) under the index rule: the
    attachment floor((H + h0)/2r), at most amax, 0 once deactivated past the last one
    (``reference.rule_force``)."""
    if not math.isfinite(H):
        return math.nan
    a = min(math.floor((H + h0) / (2.0 * r)), float(amax))
    h = H - 2.0 * r * a
    if a == amax and h >= hi:
        return 0.0
    return mi_force(min(max(h, lo), hi), r, tau, mu, 1.0, kinv2, lo, hi)


class RuleForce:
    """``rule_force(scene, p, H)`` at one elongation H (m) through the kernels, N.

    The constants of ``p`` (:func:`catomenv.fidelity.analytic_backend.scene_params`) are
    resolved once. Where a kernel returns NaN (input :mod:`catomenv.analytic` refuses)
    :func:`catomenv.envs.reference.rule_force` itself is called.
    """

    def __init__(self, scene: str, p: dict):
        self.scene, self.p = scene, p
        r, tau, mu = float(p["r"]), float(p["tau"]), float(p["mu"])
        lo, hi = A.h_range_I(r, A.K_SQUARE)
        mi = (float(A.h0(r)), float(A.K_SQUARE**-2), float(lo), float(hi))
        if scene == "pump":
            n = int(p["Nz"])
            self._args = (r, tau, n, mu, float(A.K_PUMP), float(A.K_PUMP**-2),
                          float(A.pump_s_min(A.K_PUMP)), np.zeros(n), np.zeros(n),
                          np.zeros(n), np.zeros(n))  # fmt: skip
            self._fn = pump_rule_force
        elif scene == "square":
            self._args = (r, tau, int(p["Nz"]), int(p["Nx"]), mu, int(p["window"])) + mi
            self._fn = square_rule_force
        else:
            self._args = (r, tau, mu, int(p["n_reattach"])) + mi
            self._fn = primitive_rule_force

    def __call__(self, H: float) -> float:
        f = self._fn(float(H), *self._args)
        if f != f:
            from .reference import rule_force

            return float(rule_force(self.scene, self.p, H)[0])
        return f
