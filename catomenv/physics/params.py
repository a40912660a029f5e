"""DEM parameters (a small frozen, validated record) and the critical time step."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError
from ..validation import check_int, check_real


@dataclass(frozen=True)
class DEMParams:
    """Numerical parameters of :class:`catomenv.physics.Simulation` (SI units).

    dt : float or None, s
        Time step. None: ``dt_safety * Simulation.critical_dt``, the smaller of Yade's
        PWaveTimeStep (:func:`critical_dt`) and the bond-rotation limit
        (:func:`rotational_dt`). A dt above ``Simulation.critical_dt`` is refused.
    dt_safety : float in (0, 1]
        Safety factor applied to the P-wave estimate when dt is None.
    damping : float in [0, 1)
        Cundall non-viscous damping coefficient of NewtonIntegrator (``damping``).
    detect_tol : float in [0, 0.1], relative to the smaller radius
        Pairs closer than ``r_i + r_j + detect_tol * min(r_i, r_j)`` count as touching when
        the simulation is created (initial bonds of exactly touching lattices, as Yade's
        one-step enlarged interactionDetectionFactor + setCohesionNow).
    verlet_skin : float in (detect_tol, 1], relative to the smallest radius
        Verlet list cut-off beyond contact; the list is rebuilt when some body moved more
        than half of it since the last build.
    max_contacts_per_body : int in [1, 1000]
        Initial contact-array capacity per body (the arrays grow when needed, never drop).
    watchdog : bool
        Stop with InstabilityError on non-finite or runaway motion (|v| dt or |w| dt r above
        ``watchdog_max_disp`` * r in one step).
    watchdog_max_disp : float in (0, 1]
        See ``watchdog``.
    alpha_kr, alpha_ktw : float >= 0
        Yade's CohFrictMat alphaKr, alphaKtw: kr = R1 R2 ks alpha_kr, ktw = R1 R2 ks alpha_ktw.
    track_energy : bool
        Keep the energy ledger (a few per-body dot products per step).
    max_initial_overlap : float in [0, 1], relative to the smaller radius
        Largest initial overlap accepted between two bodies of which one is dynamic (a
        larger one would start the run with a violent repulsion); overlaps between
        kinematic bodies are ignored. See ``Simulation.initial_overlap``.
    skip_kinematic_pairs : bool
        Give no contact row to a pair of two kinematic (``dynamic=False``) FIXED bodies.
        Such a pair cannot change the motion of any body (both move as prescribed), so the
        dynamics are bit-identical; what changes: its force is missing from the contact
        forces of those bodies (``body_forces``, ``reaction_force`` of a group that touches
        another kinematic group, e.g. the strong bonds inside a kinematic column or between
        two kinematic frames), from ``contacts()``, ``stress()`` and ``unbalanced_force``'s
        mean contact force, and its elastic energy and the matching kinematic work leave
        the energy ledger (the balance still closes). Pairs with an ACTIVE module are kept
        (they count for the index rule of Sec. 3.3). Default False (Yade's behaviour).
    """

    dt: float | None = None
    dt_safety: float = 0.3
    damping: float = 0.3
    detect_tol: float = 1e-3
    verlet_skin: float = 0.05
    max_contacts_per_body: int = 16
    watchdog: bool = True
    watchdog_max_disp: float = 0.1
    alpha_kr: float = 2.0
    alpha_ktw: float = 2.0
    track_energy: bool = True
    max_initial_overlap: float = 0.01
    skip_kinematic_pairs: bool = False

    def __post_init__(self):
        if self.dt is not None:
            check_real("DEMParams.dt", self.dt, 0.0, None, lo_open=True, unit="s")
        check_real("DEMParams.dt_safety", self.dt_safety, 0.0, 1.0, lo_open=True)
        check_real("DEMParams.damping", self.damping, 0.0, 1.0, hi_open=True)
        check_real("DEMParams.detect_tol", self.detect_tol, 0.0, 0.1)
        check_real("DEMParams.verlet_skin", self.verlet_skin, 0.0, 1.0, lo_open=True)
        if not self.verlet_skin > self.detect_tol:
            raise ConfigError(
                f"DEMParams.verlet_skin = {self.verlet_skin!r} must exceed "
                f"DEMParams.detect_tol = {self.detect_tol!r} (both relative to r)"
            )
        check_int("DEMParams.max_contacts_per_body", self.max_contacts_per_body, 1, 1000)
        for name in ("watchdog", "track_energy", "skip_kinematic_pairs"):
            if not isinstance(getattr(self, name), (bool, np.bool_)):
                raise ConfigError(f"DEMParams.{name} must be True or False")
        check_real("DEMParams.watchdog_max_disp", self.watchdog_max_disp, 0.0, 1.0, lo_open=True)
        check_real("DEMParams.alpha_kr", self.alpha_kr, 0.0, 1e6)
        check_real("DEMParams.alpha_ktw", self.alpha_ktw, 0.0, 1e6)
        check_real("DEMParams.max_initial_overlap", self.max_initial_overlap, 0.0, 1.0)


def critical_dt(bodies) -> float:
    """Yade's ``PWaveTimeStep``: min over spheres of R / sqrt(E / rho), rho = m / (4/3 pi R^3), s.

    The P-wave estimate (``preprocessing/dem/Shop_01.cpp``); for the catoms (R = 65 um,
    E = 100 MPa, m = 0.69 ug) it is 1.592e-7 s. Simulation refuses a dt above it.
    """
    r = np.asarray(bodies.radius, dtype=np.float64)
    if r.size == 0:
        raise ConfigError("critical_dt needs at least one body")
    rho = np.asarray(bodies.mass) / (4.0 / 3.0 * math.pi * r**3)
    return float(np.min(r / np.sqrt(np.asarray(bodies.young) / rho)))


def rotational_dt(inertia, dynamic, blocked, bond_i, bond_j, k_rot) -> float:
    """Leapfrog limit of the bond rotations, s: min over bodies of sqrt(2 I_i / S_i).

    A strong bond adds bending and twisting springs (kr, ktw, N m/rad) on the rotations.
    Gershgorin's bound on the rotational block of the stiffness matrix gives
    w^2 <= 2 S_i / I_i with S_i the sum of max(kr, ktw) over the strong bonds of body i;
    the checkerboard mode (neighbours turning in opposite senses) of a bonded lattice
    reaches it, and leapfrog needs w dt < 2. For catoms this is 0.965 x the P-wave
    estimate in a cubic packing (6 bonds) and 0.682 x in a close-packed one (12 bonds).
    Only dynamic bodies with a free rotation count; inf when there is no strong bond.
    ``bond_i``, ``bond_j``: body ids of the strong bonds; ``k_rot``: max(kr, ktw) of each.
    """
    n = len(inertia)
    s = np.zeros(n)
    np.add.at(s, np.asarray(bond_i, dtype=np.int64), k_rot)
    np.add.at(s, np.asarray(bond_j, dtype=np.int64), k_rot)
    free = np.asarray(dynamic, dtype=bool) & ((np.asarray(blocked) & 56) != 56) & (s > 0)
    if not np.any(free):
        return math.inf
    return float(np.min(np.sqrt(2.0 * np.asarray(inertia)[free] / s[free])))
