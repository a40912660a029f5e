"""Rigid planar linkage reference for quasi-static, frictionless actuation primitives.

Pure numpy, SI units (m, N, N m, rad). Used as the rigid reference of the primitives
M-I..M-V of Sec. 2.2 (Fig. 2) where the paper has no closed form (M-II, M-IV, M-V); it
reproduces the paper's closed forms Eq. (16) (M-I, mu = 0) and Eqs. (25)-(26) (M-III,
mu = 0) to rounding (tests/scenes/test_primitives_m2_m5.py).

Model (motion in the x-z plane; angles counter-clockwise from +x, i.e. about -y):

* Every active module ``i`` is weakly attached to one *pivot* of a named frame (the centre
  of the fixed module(s) it rolls on) and orbits it at the planar distance ``arm = 2kr``:
  ``X_i = P_i + o(frame_i, h) + arm_i (cos theta_i, sin theta_i)``. It rolls on the pivot
  without slip, so its rotation is ``phi_i = 2 theta_i`` + const (whatever k: the contact
  point is halfway between the two centres; the DEM confirms slope 2.0000). Frames only
  translate: ``o(frame, h) = h * direction`` for the moved frame, 0 for the others.
* Every other contact is frictionless and closed, a distance constraint ``g_c = 0``:
  active-active (``|X_i - X_j| - d``), active-frame sphere (``|X_i - Q - o| - d``) or
  active-flat wall (``n . (X_i - Q - o) - d``, n the unit normal towards the active).
* Torques ``tau_i`` (N m, counter-clockwise positive) are the only loads.

Equilibrium (principle of virtual work): the torques' generalized forces ``2 tau_i`` on
``theta_i`` are balanced by the contact forces ``N_c >= 0`` (compression),
``2 tau + J^T N = 0`` with ``J = dg/dtheta``, together with ``g(theta, h) = 0``. With as many
contacts as actives (``m = n``, kinematically determinate) this is Newton on g plus a linear
solve for N; with fewer (``m < n``) the configuration at a given h is also fixed by the
torque balance (a stationary point of ``V = -sum tau_i phi_i`` on the constraint manifold).
The force the mechanism exerts on the moved frame along ``direction`` is, by virtual work,

    F(h) = sum_i tau_i dphi_i/dh = 2 sum_i tau_i dtheta_i/dh = sum_c N_c dg_c/dh,

computed both ways (:meth:`Linkage.solve` returns the multiplier form, :meth:`Linkage.path`
also the central difference of the torque work). Stability: all ``N_c > 0`` (unilateral
contacts stay closed) and, for ``m < n``, the Hessian ``-sum_c N_c d2g_c/dtheta2`` of the
Lagrangian positive definite on the null space of J (a constrained minimum of V).

Limits: one attachment range only (no reattachment to the next fixed module, no
deactivation), no friction, rigid bodies. :func:`instantaneous_force` is the velocity-level
form of the same principle for mechanisms that are mobile only instantaneously (M-V: two
no-slip contacts).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .errors import CatomenvError, ConfigError

__all__ = ["Orbit", "Contact", "Linkage", "LinkageSolution", "instantaneous_force"]


@dataclass(frozen=True)
class Orbit:
    """An active module rolling without slip on the pivot ``pivot`` (x, z; m) of ``frame``.

    ``arm`` (m) is the planar distance 2kr to the pivot, ``tau`` (N m) the torque,
    counter-clockwise in the x-z plane (about -y) positive.
    """

    frame: str
    pivot: tuple
    arm: float
    tau: float


@dataclass(frozen=True)
class Contact:
    """A frictionless closed contact of active ``i`` (distance ``dist``, m).

    ``kind = "active"``: with active ``j``; ``"sphere"``: with the point ``point`` (x, z; m)
    of ``frame``; ``"wall"``: with the line through ``point`` of ``frame`` whose unit normal
    ``normal`` points towards the active (a flat bounding wall, Eq. (26)).
    """

    kind: str
    i: int
    j: int = -1
    frame: str = ""
    point: tuple = (0.0, 0.0)
    normal: tuple = (0.0, 1.0)
    dist: float = 0.0


@dataclass
class LinkageSolution:
    """Equilibrium at one h: theta (rad), positions (n, 2; m), contact forces N (N, + =
    compression), force F on the moved frame (N), reduced-Hessian eigenvalues (N m; empty
    when determinate) and ``stable``."""

    h: float
    theta: np.ndarray
    pos: np.ndarray
    N: np.ndarray
    F: float
    hessian_eigs: np.ndarray = field(default_factory=lambda: np.zeros(0))
    stable: bool = True


class Linkage:
    """Rigid planar linkage of :class:`Orbit` actives and :class:`Contact` constraints.

    ``moved`` names the frame displaced by h (m) along the unit vector ``direction``
    (default vertical). See the module docstring for the equations.
    """

    def __init__(self, orbits, contacts, moved: str, direction=(0.0, 1.0)):
        self.orbits = list(orbits)
        self.contacts = list(contacts)
        self.moved = str(moved)
        d = np.asarray(direction, dtype=float)
        if d.shape != (2,) or not np.isclose(np.linalg.norm(d), 1.0):
            raise ConfigError("direction must be a unit 2-vector (x, z)")
        self.direction = d
        n, m = len(self.orbits), len(self.contacts)
        if n == 0:
            raise ConfigError("a linkage needs at least one active module (Orbit)")
        if m > n:
            raise ConfigError(
                f"{m} contacts for {n} actives: over-constrained (use instantaneous_force)"
            )
        for c in self.contacts:
            if c.kind not in ("active", "sphere", "wall"):
                raise ConfigError(f"Contact.kind must be active | sphere | wall, got {c.kind!r}")
            if not (0 <= c.i < n) or (c.kind == "active" and not (0 <= c.j < n and c.j != c.i)):
                raise ConfigError(f"contact indices out of range 0..{n - 1}: {c}")
        self.P = np.array([o.pivot for o in self.orbits], dtype=float).reshape(n, 2)
        self.L = np.array([o.arm for o in self.orbits], dtype=float)
        self.tau = np.array([o.tau for o in self.orbits], dtype=float)
        self.moves = np.array([o.frame == self.moved for o in self.orbits])
        self.scale = float(np.max(self.L))  # length unit of the Newton iteration
        self.tau_scale = float(np.max(np.abs(self.tau))) or 1.0

    # ------------------------------------------------------------------ kinematics
    def positions(self, theta, h: float) -> np.ndarray:
        """Centres X_i (n, 2; m) at orbit angles theta (rad) and displacement h (m)."""
        t = np.asarray(theta, dtype=float)
        X = self.P + self.L[:, None] * np.stack([np.cos(t), np.sin(t)], axis=1)
        X = X + np.outer(self.moves, self.direction) * h
        return X

    def _offset(self, frame: str, h: float) -> np.ndarray:
        return self.direction * h if frame == self.moved else np.zeros(2)

    def constraints(self, theta, h: float):
        """(g, J, dg/dh): constraint values (m), dg/dtheta (m, (m, n)) and dg/dh (-)."""
        t = np.asarray(theta, dtype=float)
        X = self.positions(t, h)
        dX = self.L[:, None] * np.stack([-np.sin(t), np.cos(t)], axis=1)  # dX_i/dtheta_i
        vX = np.outer(self.moves, self.direction)  # dX_i/dh
        n, m = len(self.orbits), len(self.contacts)
        g = np.zeros(m)
        J = np.zeros((m, n))
        gh = np.zeros(m)
        for k, c in enumerate(self.contacts):
            i = c.i
            if c.kind == "active":
                d = X[i] - X[c.j]
                dist = float(np.hypot(*d))
                u = d / dist
                g[k] = dist - c.dist
                J[k, i] += u @ dX[i]
                J[k, c.j] -= u @ dX[c.j]
                gh[k] = u @ (vX[i] - vX[c.j])
                continue
            q = np.asarray(c.point, dtype=float) + self._offset(c.frame, h)
            vq = self.direction if c.frame == self.moved else np.zeros(2)
            if c.kind == "sphere":
                d = X[i] - q
                dist = float(np.hypot(*d))
                u = d / dist
                g[k] = dist - c.dist
            else:
                u = np.asarray(c.normal, dtype=float)
                g[k] = u @ (X[i] - q) - c.dist
            J[k, i] = u @ dX[i]
            gh[k] = u @ (vX[i] - vq)
        return g, J, gh

    # ------------------------------------------------------------------ equilibrium
    def _kkt(self, z, h):
        n = len(self.orbits)
        t, Nh = z[:n], z[n:]
        g, J, _ = self.constraints(t, h)
        # 2 tau + J^T N = 0 and g = 0, made dimensionless (lengths / scale, N scale/tau_s)
        return np.concatenate(
            [2.0 * self.tau / self.tau_scale + (J / self.scale).T @ Nh, g / self.scale]
        )

    def solve(self, h: float, theta0, tol: float = 1e-14, max_iter: int = 60) -> LinkageSolution:
        """Equilibrium at h (m) by Newton from theta0 (rad); see the module docstring."""
        n = len(self.orbits)
        t0 = np.asarray(theta0, dtype=float).reshape(n)
        _, J0, _ = self.constraints(t0, h)
        Nh0, *_ = np.linalg.lstsq((J0 / self.scale).T, -2.0 * self.tau / self.tau_scale, rcond=None)
        z = np.concatenate([t0, Nh0])
        eps = 1e-7
        for _ in range(max_iter):
            R = self._kkt(z, h)
            if np.max(np.abs(R)) < tol:
                break
            K = np.empty((z.size, z.size))
            for q in range(z.size):
                dz = np.zeros(z.size)
                dz[q] = eps
                K[:, q] = (self._kkt(z + dz, h) - self._kkt(z - dz, h)) / (2 * eps)
            step = np.linalg.solve(K, -R)
            z = z + step
            if np.max(np.abs(step)) < 1e-15:
                break
        R = self._kkt(z, h)
        if not np.max(np.abs(R)) < 1e-10:
            raise CatomenvError(f"linkage: no equilibrium found at h = {h:.6g} m (|R| = {R!r})")
        t = z[:n]
        N = z[n:] * self.tau_scale / self.scale
        _, J, gh = self.constraints(t, h)
        F = float(N @ gh)
        eigs = self._reduced_hessian(t, N, h, J)
        stable = bool(np.all(N > 0.0) and np.all(eigs > 0.0))
        return LinkageSolution(float(h), t, self.positions(t, h), N, F, eigs, stable)

    def _reduced_hessian(self, t, N, h, J):
        """Eigenvalues (N m) of -sum_c N_c d2g_c/dtheta2 on null(J) (empty if m = n)."""
        n, m = J.shape[1], J.shape[0]
        if m >= n:
            return np.zeros(0)
        eps = 1e-6
        H = np.zeros((n, n))
        for q in range(n):
            dt = np.zeros(n)
            dt[q] = eps
            Jp = self.constraints(t + dt, h)[1]
            Jm = self.constraints(t - dt, h)[1]
            H[:, q] = -(N @ (Jp - Jm)) / (2 * eps)
        H = 0.5 * (H + H.T)
        _, s, vt = np.linalg.svd(J)
        Z = vt[m:].T
        return np.linalg.eigvalsh(Z.T @ H @ Z)

    def path(self, hs, theta0, dh_fd: float | None = None) -> dict:
        """Equilibria along hs (m, in order) by continuation from theta0 (rad).

        Returns arrays ``h``, ``theta`` (k, n), ``N`` (k, m), ``F`` (N, multiplier form),
        ``F_fd`` (N, central difference ``sum_i tau_i dphi_i/dh`` with step dh_fd, default
        1e-6 of the arm), ``stable`` (k,), ``min_eig`` (k,; +inf when determinate).
        """
        hs = np.asarray(hs, dtype=float).ravel()
        dh = dh_fd if dh_fd is not None else 1e-6 * self.scale
        t = np.asarray(theta0, dtype=float)
        out = {"theta": [], "N": [], "F": [], "F_fd": [], "stable": [], "min_eig": []}
        for h in hs:
            s = self.solve(h, t)
            sp = self.solve(h + dh, s.theta)
            sm = self.solve(h - dh, s.theta)
            work = 2.0 * self.tau @ (sp.theta - sm.theta)
            out["theta"].append(s.theta)
            out["N"].append(s.N)
            out["F"].append(s.F)
            out["F_fd"].append(work / (2 * dh))
            out["stable"].append(s.stable)
            out["min_eig"].append(float(s.hessian_eigs.min()) if s.hessian_eigs.size else math.inf)
            t = s.theta
        res = {k: np.array(v) for k, v in out.items()}
        res["h"] = hs
        return res


def instantaneous_force(X, taus, rolls, slides):
    """Force (N) on a moved frame of an instantaneously mobile planar mechanism.

    Velocity-level virtual work, ``F v_frame = sum_i tau_i omega_i``: unknowns are the
    velocities (vx, vz, omega) of the actives at centres ``X`` (n, 2; m); each entry of
    ``rolls`` = (i, frame_velocity (2,), contact offset (2,) from X_i, m) is a no-slip
    contact (the active's contact point moves with the frame: 2 equations), each entry of
    ``slides`` = (i, j or -1, frame_velocity, unit normal from the other body to i) a
    frictionless contact (no normal approach: 1 equation). The moved frame has unit speed
    (1 m/s) along the force direction, the others are at rest: pass their velocities as
    ``frame_velocity``. ``taus`` (N m, counter-clockwise). The velocities must be unique;
    returns ``(F, v)`` with v (n, 3) (m/s, m/s, rad/s).
    """
    X = np.asarray(X, dtype=float).reshape(-1, 2)
    n = X.shape[0]
    rows, rhs = [], []
    for i, vf, off in rolls:
        off = np.asarray(off, dtype=float)
        vf = np.asarray(vf, dtype=float)
        # v_i + omega_i x off = vf ; omega ccw: omega x (ox, oz) = omega (-oz, ox)
        for comp, lever in ((0, -off[1]), (1, off[0])):
            row = np.zeros(3 * n)
            row[3 * i + comp] = 1.0
            row[3 * i + 2] = lever
            rows.append(row)
            rhs.append(vf[comp])
    for i, j, vf, nrm in slides:
        nrm = np.asarray(nrm, dtype=float)
        row = np.zeros(3 * n)
        row[3 * i : 3 * i + 2] = nrm
        b = float(nrm @ np.asarray(vf, dtype=float))
        if j >= 0:
            row[3 * j : 3 * j + 2] -= nrm
            b = 0.0
        rows.append(row)
        rhs.append(b)
    A = np.array(rows)
    b = np.array(rhs)
    if A.shape[0] < 3 * n or np.linalg.matrix_rank(A) < 3 * n:
        raise CatomenvError("instantaneous_force: the velocities are not unique (mechanism)")
    v, *_ = np.linalg.lstsq(A, b, rcond=None)
    if np.max(np.abs(A @ v - b)) > 1e-9 * max(1.0, float(np.max(np.abs(b)))):
        raise CatomenvError("instantaneous_force: incompatible velocity constraints (locked)")
    v = v.reshape(n, 3)
    taus = np.asarray(taus, dtype=float).reshape(n)
    return float(taus @ v[:, 2]), v
