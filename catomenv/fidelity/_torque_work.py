"""The torque work of a DEM env step (:meth:`ElasticBackend.torque_work`) per module, in one
Numba call.

``|tau_i| |dphi_i|`` for the modules driven during the step (engaged or idle at its start),
``dphi_i`` the twist of the module's rotation about its torque axis over the step
(:func:`catomenv.fidelity.elastic.twist_angles`, the swing-twist decomposition of
``q1 q0^*``). The NumPy version (the twist, a norm, a where) cost ~40 us per env step; this
kernel does the same operations in the same order (tested bit for bit against it); the sum
over the modules stays NumPy's (its pairwise order).
"""

from __future__ import annotations

import math

from numba import njit

from .._numba import KERNEL, invalidate_stale_kernels

invalidate_stale_kernels()


@njit(**KERNEL)
def twist_angle(q0, q1, axis):
    """Rotation angle (rad, in [-pi, pi)) about the unit ``axis`` (3,) taking the unit
    quaternion q0 to q1 (4, w x y z): ``2 atan2(v . axis, w)`` of ``q1 q0^*``, wrapped."""
    w0, x0, y0, z0 = q0[0], -q0[1], -q0[2], -q0[3]
    w1, x1, y1, z1 = q1[0], q1[1], q1[2], q1[3]
    # np.einsum("ij,ij->i") of three columns sums (x0 + x2) + x1 (NumPy's two-lane SIMD
    # loop); the cross product and the norm are sequential
    w = w1 * w0 - (x1 * x0 + z1 * z0 + y1 * y0)
    # w1 v0 + w0 v1 + v1 x v0
    vx = w1 * x0 + w0 * x1 + (y1 * z0 - z1 * y0)
    vy = w1 * y0 + w0 * y1 + (z1 * x0 - x1 * z0)
    vz = w1 * z0 + w0 * z1 + (x1 * y0 - y1 * x0)
    a = 2.0 * math.atan2(vx * axis[0] + vz * axis[2] + vy * axis[1], w)
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@njit(**KERNEL)
def driven_work(q0, quat, ids, axis, torque0, driven, out):
    """``out[i] = |torque0_i| |dphi_i|`` (J) for the driven modules, 0 for the others:
    ``torque0`` (n, 3) N m the torques at the start of the step, ``q0`` (n, 4) the
    orientations then, ``quat[ids]`` now, ``axis`` (n, 3) the torque axes."""
    for i in range(out.shape[0]):
        if not driven[i]:
            out[i] = 0.0
            continue
        t0, t1, t2 = torque0[i, 0], torque0[i, 1], torque0[i, 2]
        tq = math.sqrt(t0 * t0 + t1 * t1 + t2 * t2)
        out[i] = tq * abs(twist_angle(q0[i], quat[ids[i]], axis[i]))
