"""Self-checking quasi-static measurement: a converged force at every point, or a status
saying why not (Sec. 4.1, Fig. 7, with per-point refinement).

:func:`measure_point` is the API: it measures one increment of the loading program with
the driver's settings and reads the point's diagnostics (:mod:`catomenv.measure.diagnose`).
Points whose diagnostics are clean are not re-measured: the easy cases cost one increment
plus the diagnostics (about 1-2 % of it), bit for bit the fixed program's force. Where the
diagnostics say the force may not be the quasi-static one (friction not mobilised where
the mechanism slides, the relaxation not converged, or more than one equilibrium):

1. **re-approach** (:meth:`QuasiStaticDriver.reapproach`, up to ``reapproaches`` times):
   from the point's end state, the released modules that touch nothing are stopped, the
   wall backs off by ``back_creeps`` final approaches and creeps back, at about a third
   of an increment's cost. Accepted on diagnostics clean at a quarter of the tolerance
   (the deficit bounds the error only to order one). This is what most flagged
   points need: in Fig. 8 after the first deactivation the released modules (free
   spheres) drift through the windows at the speed they came free with -- the local
   damping acts on forces, and none acts on them -- and hit the frames; each impact rings
   the structure and leaves the pushed contacts at 0.1-0.8 of mu Fn, +3..17 % on the
   lifting force. One re-approach with them stopped gave Eq. (1) within 2e-4 at five
   such points (3.6-4.8 r; without stopping them two or three of the five were hit
   again); in the whole 200 MPa curve 31 of the 33 refined points were refined by
   re-approaches (median 2e-4 from Eq. (1) after the first deactivation). Skipped where
   nothing touches the wall or the equilibrium range is
   unbounded away from the limit state (a strut: a self-stress the increment's path set);
   given up after one that reproduced the force without mobilising friction;
2. **slower re-measurements** of the same increment from the same starting state
   (:meth:`Refinement.approach`: a slower move, a longer and slower final approach, tighter
   equilibrium tolerances; the drifting released modules stopped at the start), until two
   successive settings agree within the tolerance, or the levels or the step budget run
   out (the held-out 4x2 square's strut at 3.3 r goes to Eq. (1) at the second).

Two successive settings (re-approaches included) that end in a contact set without a limit
state make a point indeterminate (:func:`limit_open`; the lattice positions of Fig. 8).

Status of a point (:data:`STATUSES`):

* ``converged`` -- clean diagnostics at the first setting (estimate: the friction deficit);
* ``refined`` -- re-approached or re-measured, with clean diagnostics at the last setting
  (estimate: its friction deficit, plus the distance to the range's limit end where the
  range is wider than the tolerance);
* ``indeterminate`` -- the settings do not agree and the final contact set admits a range
  of equilibrium wall forces wider than the tolerance (a point inside a friction cone, as
  at the straight pump column): the force depends on the loading path, and ``force`` is
  NaN (the program's value is kept in ``measured``);
* ``wedged`` -- a yield point at which the compressed structure did not yield but stored
  the wall's work elastically (the rigid model's infinite yield force, Appendix A.1.2);
* ``jammed`` -- nothing touches the wall: the force is 0 because the actuator stopped
  short of the wall, not because it balances it;
* ``locked`` -- friction that the mechanism does not mobilise holds (the deficit stays
  above the tolerance), but a slower setting reproduced the force within the tolerance
  and the wall force is the only equilibrium of the final contact set
  (:attr:`PointDiagnostics.unique`: no self-equilibrated contact forces change it), so
  the sticking friction cannot change the force: it is the quasi-static force of that
  state (estimate: the settings' deviation). Whether the loading history should have
  reached that state (a friction lock, a self-stress left by a reconnection) is a
  question about the history, not the point;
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

STATUSES = ("converged", "refined", "locked", "indeterminate", "wedged", "jammed", "budget")
#: the statuses of a point the program certifies (its force within the tolerance)
CERTIFIED = ("converged", "refined")


@dataclass(frozen=True)
class Refinement:
    """Settings of the per-point refinement (see the module docstring).

    ``tolerance`` (-): two successive settings agree when their forces differ by at most
    ``tolerance * max(|F|, tau/r)``; the diagnostics trigger a refinement when the
    friction deficit or the equilibrium range exceeds it. ``reapproaches``: re-approaches
    of the end state first (the j-th, j = 0, 1, ..., over ``back_creeps`` final approaches
    in ``creep_steps * creep_factor**j`` steps), accepted when clean at
    ``reapproach_tol_factor * tolerance``. ``max_levels``: slower re-measurements
    after them. ``budget`` (-): the point's steps may not exceed ``budget`` times those of
    its first measurement. Re-measurement level k multiplies the move speed by
    ``speed_factor**k``, the final approach's length and steps by ``creep_factor**k`` and
    the equilibrium tolerances by ``tol_factor**k``.
    """

    tolerance: float = PROGRAM["tolerance"].default
    max_levels: int = PROGRAM["max_refinements"].default
    budget: float = PROGRAM["refine_budget"].default
    speed_factor: float = REFINEMENT["speed_factor"].default
    creep_factor: float = REFINEMENT["creep_factor"].default
    tol_factor: float = REFINEMENT["tol_factor"].default
    reapproaches: int = PROGRAM["reapproaches"].default
    back_creeps: float = REFINEMENT["back_creeps"].default
    reapproach_tol_factor: float = REFINEMENT["reapproach_tol_factor"].default

    def __post_init__(self):
        PROGRAM["tolerance"].check("tolerance", self.tolerance)
        if not self.tolerance > 0.0:
            raise ConfigError(f"tolerance must be > 0 for a Refinement, got {self.tolerance!r}")
        PROGRAM["max_refinements"].check("max_levels", self.max_levels)
        PROGRAM["reapproaches"].check("reapproaches", self.reapproaches)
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
                      reapproaches=int(getattr(p, "reapproaches", PROGRAM["reapproaches"].default)),
                      budget=float(p.refine_budget))  # fmt: skip


def settings(approach) -> dict:
    """The numerical settings of a measurement, for the CSV (SI / units of s0);
    ``reapproach`` 1 for a re-approach of the end state, 0 for an increment."""
    return {
        "speed_m_per_s": float(approach.speed),
        "creep_s0": float(approach.creep_s0),
        "creep_steps": int(approach.creep_steps),
        "unbalanced_tol": float(approach.unbalanced_tol),
        "reapproach": 0,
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


def clean_estimate(force: float, d: PointDiagnostics, tol: float, floor: float,
                   lifting: bool) -> float | None:
    """The error estimate (-) of a setting whose diagnostics say its force is the
    quasi-static one, None if they do not.

    Clean: the relaxation converged, friction is mobilised (deficit <= tol) and either the
    equilibrium range is narrower than tol (estimate: the deficit) or the force sits at
    the range's limit end, the lower for lifting and the upper for yield, with the deficit
    and the distance to that end together below tol (estimate: their sum;
    :meth:`PointDiagnostics.limit_gap`).
    """
    if not d.relaxed or d.friction_deficit > tol:
        return None
    if d.range_width(force, floor) <= tol:
        return d.friction_deficit
    est = d.friction_deficit + d.limit_gap(force, floor, lifting)
    return est if est <= tol else None


def limit_open(d: PointDiagnostics, lifting: bool) -> bool:
    """The equilibrium range is unbounded on the limit side (below a lifting point, above
    a yield point): a self-stress that friction carries at any size moves the wall force
    towards the limit without motion, so the contact set has no limit state."""
    if d.unique:
        return False
    return d.range_lo_N == -math.inf if lifting else d.range_hi_N == math.inf


def _jam(p, d: PointDiagnostics, tol: float, floor: float) -> bool:
    """Nothing touches the wall and the force is zero (within tol tau/r)."""
    return d.wall_contacts == 0 and abs(p.force) <= tol * floor


class _Ladder:
    """The settings measured for one point and the rules that end its refinement."""

    def __init__(self, tol: float, floor: float, lifting: bool):
        self.tol, self.floor, self.lifting = tol, floor, lifting
        self.forces: list[float] = []
        self.deficits: list[float] = []
        self.jams: list[bool] = []
        self.wide_agree: list[bool] = []  # agrees with the previous setting, range > tol

    def add(self, p, d: PointDiagnostics) -> float:
        """Record a setting; return its deviation from the nearest earlier one (-)."""
        tol, floor = self.tol, self.floor
        dev = [abs(p.force - f) / max(abs(p.force), floor) for f in self.forces]
        agrees = bool(dev) and d.relaxed and dev[-1] <= tol
        self.wide_agree.append(agrees and d.range_width(p.force, floor) > tol)
        self.jams.append(_jam(p, d, tol, floor))
        self.forces.append(p.force)
        self.deficits.append(d.friction_deficit)
        self.dev = dev
        self.agrees = agrees
        return dev[-1] if dev else 0.0

    def verdict(self, p, d: PointDiagnostics):
        """(status, estimate) that ends the refinement at this setting, or None."""
        tol = self.tol
        clean = clean_estimate(p.force, d, tol, self.floor, self.lifting)
        if clean is not None:
            return "refined", clean  # the evidence that accepts a point at the first setting
        if d.relaxed and min(self.dev) <= tol and d.friction_deficit <= tol:
            # the settings agree, friction is mobilised and yet the contact set admits a
            # range of equilibria: slower settings do not narrow it
            return "indeterminate", min(self.dev)
        if len(self.wide_agree) >= 2 and self.wide_agree[-1] and self.wide_agree[-2]:
            # three successive settings give the same force and the range stays wider than
            # the tolerance
            return "indeterminate", self.dev[-1]
        if self.agrees and (
            abs(self.deficits[-1] - self.deficits[-2]) <= tol * max(self.deficits[-2:])
        ):
            # the slower move reproduced the force and the unmobilised friction: the state
            # this increment starts from holds it, re-measuring the increment cannot release
            # it (budget, or indeterminate if wide)
            return "budget", max(self.dev[-1], d.friction_deficit)
        return None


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
    lifting = dz >= 0
    snap = _snapshot(drv) if ref.max_levels > 0 else None
    n0 = drv.steps
    p = drv.increment(dz)
    d = diagnose(drv, p.force, p.unbalanced, p.converged)
    first_steps = max(p.steps, 1)
    history = [(0, p.force, p.steps, d.friction_deficit, d.range_width(p.force, floor))]
    level, status, used = 0, "converged", settings(base)
    estimate = clean_estimate(p.force, d, tol, floor, lifting)
    if getattr(p, "wedged", False):
        status, estimate = "wedged", d.friction_deficit
    elif estimate is None:
        status, estimate = "budget", d.friction_deficit
        # the rules that end the refinement compare increments (the first setting and the
        # slower re-measurements): a re-approach ends near the state its increment made
        ladder = _Ladder(tol, floor, lifting)
        ladder.add(p, d)
        done = False

        def over(cost):  # would a setting of about this cost exceed the point's budget?
            return drv.steps - n0 + cost > ref.budget * first_steps

        opened = [limit_open(d, lifting)]  # per setting, re-approaches included

        def record(q, dq, sett):
            nonlocal p, d, level, used
            p, d, used = q, dq, sett
            opened.append(limit_open(dq, lifting))
            level = len(history)
            history.append((level, q.force, q.steps, dq.friction_deficit,
                            dq.range_width(q.force, floor)))  # fmt: skip

        # 1. re-approaches of the end state: a fraction of an increment's cost, and enough
        # where an impact or the ringing of the fast move left friction inside the cones
        # of a mechanism (Fig. 8 after the first deactivation); accepted on clean
        # diagnostics only. Not tried where nothing touches the wall, or where the contact
        # set has an equilibrium range unbounded on the side away from the limit state (a
        # strut: a self-stress set by the increment's path that only a slower increment
        # undoes); given up after one that reproduced the previous force without
        # mobilising friction, or ended unbounded on the other side. Two successive
        # settings (re-approach or increment) that end in a contact set without a limit
        # state make the point indeterminate (the lattice positions of Fig. 8: pinched
        # modules)
        length = ref.back_creeps * drv.creep
        prev = p.force
        tries = ref.reapproaches
        strut = not math.isfinite(d.range_width(p.force, floor)) and not limit_open(d, lifting)
        if strut or _jam(p, d, tol, floor):
            tries = 0
        for j in range(tries):
            n_steps = int(round(drv.creep_steps * ref.creep_factor**j))
            if over(2 * n_steps):
                break
            q = drv.reapproach(dz, length, n_steps)
            dq = diagnose(drv, q.force, q.unbalanced, q.converged)
            record(q, dq, {**settings(base), "creep_s0": base.creep_s0 * ref.back_creeps,
                           "creep_steps": int(round(base.creep_steps * ref.creep_factor**j)),
                           "reapproach": 1})  # fmt: skip
            estimate = dq.friction_deficit
            clean = clean_estimate(q.force, dq, tol * ref.reapproach_tol_factor, floor, lifting)
            if clean is not None:
                status, estimate, done = "refined", clean, True
                break
            if opened[-1] and opened[-2]:
                status, estimate, done = "indeterminate", abs(q.force - prev) / max(
                    abs(q.force), floor), True  # fmt: skip
                break
            if opened[-1]:
                prev = q.force
                continue  # a second one tells whether the contact set stays without one
            same = abs(q.force - prev) <= tol * max(abs(q.force), floor)
            if same or not math.isfinite(dq.range_width(q.force, floor)) or _jam(q, dq, tol, floor):
                break
            prev = q.force
        # 2. slower re-measurements of the increment from its start
        last_cost = first_steps
        try:
            for k in range(1, ref.max_levels + 1):
                if done:
                    break
                # level k costs about level k - 1 times the move's slow-down
                if over(last_cost / ref.speed_factor):
                    break
                _restore(drv, snap)
                drv.stop_free_released()
                drv.approach = ref.approach(base, k)
                q = drv.increment(dz)
                last_cost = q.steps
                record(q, diagnose(drv, q.force, q.unbalanced, q.converged),
                       settings(drv.approach))  # fmt: skip
                estimate = ladder.add(p, d)
                if ladder.jams[-1]:
                    if ladder.jams[-2]:
                        break  # nothing touches the wall at two settings: jammed (below)
                    continue
                v = ladder.verdict(p, d)
                if v is None and opened[-1] and opened[-2]:
                    # two successive settings end in a contact set without a limit state
                    v = ("indeterminate", ladder.dev[-1])
                if v is not None:
                    status, estimate = v
                    break
        finally:
            drv.approach = base
        width = d.range_width(p.force, floor)
        if status == "budget" and width > tol:
            status = "indeterminate"
        elif status == "budget" and d.unique and d.relaxed and ladder.agrees:
            # the last setting reproduced the previous one's force and the contact set's
            # equilibrium is unique: the unmobilised friction cannot change the force
            status, estimate = "locked", ladder.dev[-1]
        if status == "indeterminate":
            estimate = max(estimate, width)
    # nothing touches the wall: a zero force because the actuator stopped short of it (a
    # jam that every setting tried reproduces: slower ones are tried first, as for a lock)
    if status in ("converged", "refined", "locked", "budget") and d.wall_contacts == 0:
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
    p.settings = used
    p.diagnostics = d
    p.history = history
    return p
