"""Self-checking quasi-static measurement: a converged force at every point, or a status
saying why not (Sec. 4.1, Fig. 7, with per-point refinement).

:func:`measure_point` is the API: it measures one increment of the loading program with
the driver's settings, reads the point's diagnostics (:mod:`catomenv.measure.diagnose`)
and, where they say the force may not be the quasi-static one (friction not mobilised
where the mechanism slides, the relaxation not converged, or more than one equilibrium),
re-measures the same increment from the same starting state with slower settings
(:meth:`Refinement.approach`: a slower move, a longer and slower final approach, tighter
equilibrium tolerances) until two successive settings agree within the tolerance, or the
levels or the step budget run out. Points whose diagnostics are clean are not
re-measured: the easy cases cost one increment plus the diagnostics.

Status of a point (:data:`STATUSES`):

* ``converged`` -- clean diagnostics at the first setting (estimate: the friction deficit);
* ``refined`` -- re-measured; the last two settings agree within the tolerance (estimate:
  their relative difference);
* ``indeterminate`` -- the settings do not agree and the final contact set admits a range
  of equilibrium wall forces wider than the tolerance (a point inside a friction cone, as
  at the straight pump column): the force depends on the loading path, and ``force`` is
  NaN (the program's value is kept in ``measured``);
* ``wedged`` -- a yield point at which the compressed structure did not yield but stored
  the wall's work elastically (the rigid model's infinite yield force, Appendix A.1.2);
* ``jammed`` -- nothing touches the wall: the force is 0 because the actuator stopped
  short of the wall, not because it balances it;
* ``budget`` -- the settings do not agree and the levels or steps ran out.

The driver continues from the state of the last setting measured. Units SI.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, replace

from ..defaults import PROGRAM, REFINEMENT
from ..errors import ConfigError
from .diagnose import PointDiagnostics, diagnose

STATUSES = ("converged", "refined", "indeterminate", "wedged", "jammed", "budget")


@dataclass(frozen=True)
class Refinement:
    """Settings of the per-point refinement (see the module docstring).

    ``tolerance`` (-): two successive settings agree when their forces differ by at most
    ``tolerance * max(|F|, tau/r)``; the diagnostics trigger a refinement when the
    friction deficit or the equilibrium range exceeds it. ``max_levels``: refinement
    levels after the first measurement. ``budget`` (-): the point's steps may not exceed
    ``budget`` times those of its first measurement. Level k multiplies the move speed by
    ``speed_factor**k``, the final approach's length and steps by ``creep_factor**k`` and
    the equilibrium tolerances by ``tol_factor**k``.
    """

    tolerance: float = PROGRAM["tolerance"].default
    max_levels: int = PROGRAM["max_refinements"].default
    budget: float = PROGRAM["refine_budget"].default
    speed_factor: float = REFINEMENT["speed_factor"].default
    creep_factor: float = REFINEMENT["creep_factor"].default
    tol_factor: float = REFINEMENT["tol_factor"].default

    def __post_init__(self):
        PROGRAM["tolerance"].check("tolerance", self.tolerance)
        if not self.tolerance > 0.0:
            raise ConfigError(f"tolerance must be > 0 for a Refinement, got {self.tolerance!r}")
        PROGRAM["max_refinements"].check("max_levels", self.max_levels)
        PROGRAM["refine_budget"].check("budget", self.budget)
        for key in REFINEMENT:
            REFINEMENT[key].check(key, getattr(self, key))

    def approach(self, base, level: int):
        """The :class:`Approach` of refinement ``level`` (0: ``base`` itself)."""
        if level == 0:
            return base
        c = self.creep_factor**level
        t = self.tol_factor**level
        return replace(
            base,
            speed=base.speed * self.speed_factor**level,
            creep_s0=base.creep_s0 * c,
            creep_steps=int(round(base.creep_steps * c)),
            unbalanced_tol=max(base.unbalanced_tol * t, 1e-7),
            force_rtol=max(base.force_rtol * t, 1e-7),
            max_relax_steps=int(base.max_relax_steps * c),
        )


def refinement_from_program(p) -> Refinement | None:
    """The :class:`Refinement` of a :class:`catomenv.config.ProgramConfig` (None when
    ``program.tolerance`` is 0: the fixed program, no diagnostics)."""
    tol = float(getattr(p, "tolerance", 0.0))
    if tol <= 0.0:
        return None
    return Refinement(tolerance=tol, max_levels=int(p.max_refinements),
                      budget=float(p.refine_budget))  # fmt: skip


def settings(approach) -> dict:
    """The numerical settings of a measurement, for the CSV (SI / units of s0)."""
    return {
        "speed_m_per_s": float(approach.speed),
        "creep_s0": float(approach.creep_s0),
        "creep_steps": int(approach.creep_steps),
        "unbalanced_tol": float(approach.unbalanced_tol),
    }


def _snapshot(drv):
    return (copy.deepcopy(drv.sim), drv.dH, drv.released.copy(), drv.reference_pose)


def _restore(drv, snap) -> None:
    sim, dH, released, pose = snap
    drv.sim = copy.deepcopy(sim)
    drv.dH = dH
    drv.released[:] = released
    drv.reference_pose = pose
    drv._wall_checked = False


def _needs_refinement(p, d: PointDiagnostics, tol: float, floor: float) -> bool:
    return (not d.relaxed) or d.friction_deficit > tol or d.range_width(p.force, floor) > tol


def measure_point(drv, dz: float, refinement: Refinement | None = None):
    """Move the wall of ``drv`` (:class:`QuasiStaticDriver`) by ``dz`` (m; > 0 lifting,
    < 0 yield) and measure the force to ``refinement.tolerance``; returns the
    :class:`catomenv.measure.quasistatic.Point` with ``status``, ``estimate`` (-),
    ``level``, ``settings``, ``diagnostics`` (a :class:`PointDiagnostics`) and ``history``
    (one ``(level, force N, steps, friction deficit, equilibrium range width)`` per
    setting measured) filled in.

    ``point.force`` is the quasi-static force (N; NaN if indeterminate), ``point.measured``
    the program's value at the last setting, ``point.steps`` every DEM step spent on the
    point (refinements included). The driver's approach is restored afterwards.
    """
    ref = refinement or Refinement()
    base = drv.approach
    floor = drv.scene.tau / drv.scene.r
    tol = ref.tolerance
    snap = _snapshot(drv) if ref.max_levels > 0 else None
    n0 = drv.steps
    p = drv.increment(dz)
    d = diagnose(drv, p.force, p.unbalanced, p.converged)
    first_steps = max(p.steps, 1)
    history = [(0, p.force, p.steps, d.friction_deficit, d.range_width(p.force, floor))]
    level, status, estimate = 0, "converged", d.friction_deficit
    if getattr(p, "wedged", False):
        status = "wedged"
    elif _needs_refinement(p, d, tol, floor):
        status = "budget"
        forces = [p.force]
        last_cost = first_steps
        try:
            for k in range(1, ref.max_levels + 1):
                # level k costs about level k - 1 times the move's slow-down
                if drv.steps - n0 + last_cost / ref.speed_factor > ref.budget * first_steps:
                    break
                _restore(drv, snap)
                drv.approach = ref.approach(base, k)
                p = drv.increment(dz)
                last_cost = p.steps
                d = diagnose(drv, p.force, p.unbalanced, p.converged)
                width = d.range_width(p.force, floor)
                history.append((k, p.force, p.steps, d.friction_deficit, width))
                level = k
                # agreement with the previous setting or with an earlier one
                dev = [abs(p.force - f) / max(abs(p.force), floor) for f in forces]
                estimate = dev[-1]
                jam = d.wall_contacts == 0 and abs(p.force) <= tol * floor
                if d.relaxed and min(dev) <= tol and not jam:
                    estimate = min(dev)
                    if width <= tol:
                        status = "refined"
                        break
                    if d.friction_deficit <= tol:
                        # the settings agree, friction is mobilised and yet the contact
                        # set admits a range of equilibria: slower settings do not narrow it
                        status = "indeterminate"
                        break
                    # else friction is still not mobilised (a contact sticking inside its
                    # cone): a slower approach may make it slide and the point unique
                forces.append(p.force)
        finally:
            drv.approach = base
        width = d.range_width(p.force, floor)
        if status == "budget" and width > tol:
            status = "indeterminate"
        if status == "indeterminate":
            estimate = max(estimate, width)
    # nothing touches the wall: a zero force because the actuator stopped short of it (a
    # jam that every setting tried reproduces: slower ones are tried first, as for a lock)
    if status in ("converged", "refined", "budget") and d.wall_contacts == 0:
        if abs(p.force) <= tol * floor:
            status = "jammed"
            estimate = 0.0
    p.steps = drv.steps - n0
    p.measured = p.force
    if status == "indeterminate":
        p.force = math.nan
    p.status = status
    p.estimate = float(estimate)
    p.level = level
    p.settings = settings(ref.approach(base, level))
    p.diagnostics = d
    p.history = history
    return p
