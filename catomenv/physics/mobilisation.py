"""Friction mobilisation and slip of the contacts, read from a final state (diagnostics).

Two small kernels over the live contacts (as returned by
:meth:`catomenv.physics.Simulation.contacts`), used by the self-checking measurement
(:mod:`catomenv.measure.diagnose`):

* :func:`contact_slip` -- the tangential relative displacement of the two material points
  that touch at a contact now, since a reference state (positions and orientations saved
  by the driver, e.g. at the start of a final approach), m. Rolling without slip gives 0
  (to second order in the rotation); sliding gives the slip vector of body j relative to
  body i. Sign: the friction force on j (``+Fs``, Yade's convention, ``contact.py``)
  opposes a sliding slip, ``Fs . s < 0``.
* :func:`friction_mobilisation` -- ``|Fs| / (mu Fn)`` of every frictional contact (1 at
  the Coulomb limit, NaN where it is not defined: bonded, not compressed or mu = 0), and
  the elastic slip length ``mu Fn / ks`` (m), the tangential spring stretch at the limit.

Units SI; ``mu = min(mu_i, mu_j)`` and ``ks = ks_ratio kn``, ``kn = 2 E1R1E2R2/(E1R1+E2R2)``
as Yade's Ip2 (``contact.pair_stiffness``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def _rotate(q, x, y, z, conj):
    """Rotate (x, y, z) by the unit quaternion q = (w, a, b, c) (by its conjugate if conj)."""
    w, a, b, c = q[0], q[1], q[2], q[3]
    if conj:
        a, b, c = -a, -b, -c
    # t = 2 q_v x v ; v' = v + w t + q_v x t
    tx = 2.0 * (b * z - c * y)
    ty = 2.0 * (c * x - a * z)
    tz = 2.0 * (a * y - b * x)
    return (
        x + w * tx + (b * tz - c * ty),
        y + w * ty + (c * tx - a * tz),
        z + w * tz + (a * ty - b * tx),
    )


@njit(cache=True)
def contact_slip(pos, quat, pos0, quat0, radius, ci, cj, normal, overlap):
    """(k, 3) m: tangential slip of body j relative to body i at each contact since the
    reference state (pos0, quat0), measured between the material points that touch now.

    The contact point is ``x_c = x_i + (R_i - un/2) n``; each body's material point there
    is carried back to the reference state by the body's rigid motion, and the slip is
    the tangential part (w.r.t. the current normal n) of ``p_i0 - p_j0``: the displacement
    of j's point minus that of i's.
    """
    k = ci.shape[0]
    out = np.zeros((k, 3))
    for c in range(k):
        i = ci[c]
        j = cj[c]
        nx, ny, nz = normal[c, 0], normal[c, 1], normal[c, 2]
        d = radius[i] - 0.5 * overlap[c]
        xc = pos[i, 0] + d * nx
        yc = pos[i, 1] + d * ny
        zc = pos[i, 2] + d * nz
        # body i: body-frame vector of the contact point, then back to the reference pose
        bx, by, bz = _rotate(quat[i], xc - pos[i, 0], yc - pos[i, 1], zc - pos[i, 2], True)
        rx, ry, rz = _rotate(quat0[i], bx, by, bz, False)
        pix, piy, piz = pos0[i, 0] + rx, pos0[i, 1] + ry, pos0[i, 2] + rz
        bx, by, bz = _rotate(quat[j], xc - pos[j, 0], yc - pos[j, 1], zc - pos[j, 2], True)
        rx, ry, rz = _rotate(quat0[j], bx, by, bz, False)
        pjx, pjy, pjz = pos0[j, 0] + rx, pos0[j, 1] + ry, pos0[j, 2] + rz
        sx, sy, sz = pix - pjx, piy - pjy, piz - pjz
        sn = sx * nx + sy * ny + sz * nz
        out[c, 0] = sx - sn * nx
        out[c, 1] = sy - sn * ny
        out[c, 2] = sz - sn * nz
    return out


@njit(cache=True)
def friction_mobilisation(fn, fs, kind, ci, cj, friction, young, ks_ratio, radius, no_bond):
    """(mobilisation, slip_length): ``|Fs|/(mu Fn)`` (-) of each frictional contact (kind
    ``no_bond``, Fn > 0, mu > 0; NaN otherwise) and ``mu Fn / ks`` (m; 0 where undefined)."""
    k = fn.shape[0]
    mob = np.full(k, np.nan)
    lam = np.zeros(k)
    for c in range(k):
        if kind[c] != no_bond or not fn[c] > 0.0:
            continue
        i = ci[c]
        j = cj[c]
        mu = min(friction[i], friction[j])
        if not mu > 0.0:
            continue
        s = math.sqrt(fs[c, 0] ** 2 + fs[c, 1] ** 2 + fs[c, 2] ** 2)
        mob[c] = s / (mu * fn[c])
        a = young[i] * radius[i] * ks_ratio[i]
        b = young[j] * radius[j] * ks_ratio[j]
        ks = 2.0 * a * b / (a + b) if a > 0.0 and b > 0.0 else 0.0
        lam[c] = mu * fn[c] / ks if ks > 0.0 else 0.0
    return mob, lam
