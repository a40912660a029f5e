"""``solver="implicit"``: one loading increment of Sec. 4.1 solved as an equilibrium.

The explicit program (:meth:`catomenv.measure.quasistatic.QuasiStaticDriver.increment`)
reaches each increment's quasi-static state by damped relaxation: a fast move, two
relaxations, a slow final approach and an average, 5,600-12,000 DEM steps. Here the wall
moves by the increment in ``substeps`` equal sub-increments, and the equilibrium of each
is solved directly by Newton-Raphson on the kernels' own contact law
(:mod:`catomenv.physics.implicit`): the state reached is the end of the monotone loading
path the relaxation program approximates (every sliding contact at its Coulomb limit in
the direction of the increment, the others stuck), and the measured force is the wall's
reaction at that exact equilibrium (no average).

Between sub-increments, as in the explicit program: the Sec. 3.3 index rule (applied at
every evaluation of the law), the deactivation of modules past the end of their line
(then the structure is solved again at the same wall position), a Verlet rebuild when a
body moved more than half the skin. A sub-increment whose Newton solve fails (no
convergence, a singular tangent, a line search that cannot decrease the residual) is
solved again from rest by pseudo-transient continuation (once per increment), then
halved, down to ``implicit_max_depth`` halvings (8 by default: the fallback's fast move
should cover as little of the path as possible, because a module it carries onto new
partners keeps the overlap of that move as a self-stress in its new weak bonds, see
:data:`catomenv.defaults.PROGRAM`); one that still fails falls back to the explicit
program for the rest of the increment, from the sub-increment's start state, and the
point says so (``solver_status = "fallback"``, counted in ``fallbacks``). A dynamic body
that touches nothing and carries no load is held where it is (quasi-statically at rest,
as :meth:`~catomenv.measure.quasistatic.QuasiStaticDriver.stop_free_released` does); one
that carries a load has no equilibrium (status ``unheld``: fallback).

Costs are counted in evaluations of the contact law over all rows (``Point.steps``): the
same kernel pass as one explicit DEM step's law, so the explicit and the implicit step
counts compare work directly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..physics.implicit import (
    ACTIVE_SET,
    CONVERGED,
    F_FRAC,
    F_FRIC,
    I_NBREAK,
    STATUS_NAMES,
    TOO_FAR,
    assume_closed,
    make_work,
    max_moved2,
    motion_rate,
    newton_solve,
    release_opened,
    restore_start,
    save_start,
    settle_at_rest,
    slip_changes,
)
from ..physics.layout import A_FRAC, A_FRIC, S_NBREAK, S_NSTEPS
from ..physics.step import bind


@dataclass
class SolveStats:
    """Evidence of one implicit increment (SI; see the module docstring).

    status: "converged" (every sub-increment), "fallback" (a sub-increment failed and the
    explicit program finished the increment) or "failed" (the fallback did not converge
    either); ratio: the largest scaled out-of-balance load of the last solve (-);
    iterations, evaluations: Newton iterations and law evaluations summed over the
    sub-increments; substeps: sub-increments solved (after halvings); halvings: line
    search halvings; fallbacks: 1 if the explicit program finished the increment;
    relax_steps: its DEM steps; releases: active-set rounds (assumed-closed contacts let
    go); slip_changes: contacts that changed between stick and slip; dead_centre:
    halvings at a module's dead centre; pseudo: pseudo-transient solves (after a failed
    Newton solve); failure: the first failing sub-increment's status name.
    """

    status: str = "converged"
    ratio: float = 0.0
    iterations: int = 0
    evaluations: int = 0
    substeps: int = 0
    halvings: int = 0
    fallbacks: int = 0
    relax_steps: int = 0
    releases: int = 0
    slip_changes: int = 0
    dead_centre: int = 0
    pseudo: int = 0
    failure: str = ""
    history: list = field(default_factory=list)

    def as_dict(self) -> dict:
        """The stats as plain Python values (``info["solver"]`` of an env step)."""
        return {
            "name": "implicit",
            "status": self.status,
            "ratio": float(self.ratio),
            "iterations": int(self.iterations),
            "evaluations": int(self.evaluations),
            "substeps": int(self.substeps),
            "halvings": int(self.halvings),
            "fallbacks": int(self.fallbacks),
            "relax_steps": int(self.relax_steps),
            "releases": int(self.releases),
            "slip_changes": int(self.slip_changes),
            "dead_centre": int(self.dead_centre),
            "pseudo": int(self.pseudo),
            "failure": self.failure,
        }


def crossed_dead_centre(alpha0: np.ndarray, alpha1: np.ndarray) -> bool:
    """Did a module's rolling angle (rad, Eq. (17)) cross zero, the straight-line dead
    centre at which a frictional mechanism can lock (the explicit program stops there,
    pump Nz = 4 at mu = 0.3), within the sub-increment?"""
    ok = np.isfinite(alpha0) & np.isfinite(alpha1)
    return bool(np.any((alpha0[ok] < 0.0) & (alpha1[ok] >= 0.0))
                | np.any((alpha0[ok] > 0.0) & (alpha1[ok] <= 0.0)))


class ImplicitSolver:
    """Implicit increments of a :class:`~catomenv.measure.quasistatic.QuasiStaticDriver`.

    Settings (from the driver's :class:`~catomenv.measure.quasistatic.Approach`):
    ``implicit_tol`` (-), ``implicit_substeps``, ``implicit_max_iter``,
    ``implicit_max_depth``; the differencing steps and the step cap are fixed here
    (:data:`H_X` r, :data:`H_R` rad, :data:`MAX_STEP` r and rad per iteration).
    """

    #: forward-difference step of a translation, in units of the body's radius
    H_X = 1e-9
    #: forward-difference step of a rotation, rad
    H_R = 1e-9
    #: largest move (r) and turn (rad) of a body in one Newton iteration
    MAX_STEP = 0.1
    #: largest connected group of dynamic bodies solved (DOF, 6 per body): the dense LU
    #: of a bigger one costs more than it saves, and on the elastic frames of the square
    #: actuator (36 bodies at 4 x 1) the Newton iteration stalls (its steps shrink to
    #: nothing, ratio ~6 after 20 iterations): such scenes run the explicit program
    MAX_COMPONENT_DOF = 96
    #: longest sub-increment, in units of the smallest radius: a measurement program's
    #: increment (0.6 r on M-I) is cut so that no backward-Euler step rolls a module much
    #: further than an env step (2r/32 = 0.0625 r, one sub-increment); measured against
    #: the converged relaxation (catomenv bench solver --reference), one sub-increment per
    #: env step is within 1.2e-4 on the square actuators
    MAX_PIECE_R = 0.07
    #: halvings of a sub-increment in which a module crosses its dead centre (alpha = 0)
    DEAD_DEPTH = 4
    #: halvings after which a failing sub-increment is solved from rest (no predictor):
    #: past a reconnection the motion of the last increment is the wrong guess
    PREDICT_DEPTH = 1
    #: rounds of the contact active set (assumed-closed rows let go) per sub-increment
    MAX_RELEASES = 8
    #: Verlet rebuilds at a solution's pose per sub-increment (:meth:`_solve_piece`)
    MAX_REBUILDS = 2
    #: pseudo-transient continuation of a sub-increment whose Newton solve failed: the
    #: first diagonal term (times the largest diagonal stiffness) and the iterations
    PTC_SHIFT = 1e-2
    PTC_MAX_ITER = 60

    def __init__(self, driver):
        self.drv = driver
        self._key = None
        self._W = None
        self._solve = None
        self._out = np.zeros(4)
        self._rate = None
        self._slips = 0
        self.last = SolveStats()

    def __getstate__(self) -> dict:
        """Copies (the env's deepcopy of a relaxed driver) drop the compiled entry point
        and the work arrays; they are made again on first use."""
        d = self.__dict__.copy()
        d["_key"], d["_W"], d["_solve"] = None, None, None
        return d



    # ------------------------------------------------------------------ topology
    def _work(self):
        sim = self.drv.sim
        C = sim._C
        b = sim.bodies
        if self._key is not None and self._key[0] is C:
            return self._W
        # a Verlet rebuild makes a new Contacts; the same rows keep the same work arrays
        key = (C, C.n, C.ids.shape[0], hash(C.ids[: C.n].tobytes()), hash(b.dynamic.tobytes()))
        if self._key is None or self._key[1:] != key[1:]:
            self._W = make_work(b.n, C.n, C.ids.shape[0], C.ids, b.dynamic)
        self._key = key
        return self._W

    def _bound(self, B, C, P, S, W):
        """:func:`newton_solve` bound to the argument types once (the types do not change
        with the topology: same dtypes and dimensions)."""
        if self._solve is None:
            self._solve = bind(newton_solve, (B, C, P, S, W, 0.0, 0, 0.0, 0.0, 0.0, 0.0,
                                              self._out))  # fmt: skip
        return self._solve

    # ------------------------------------------------------------------ one solve
    def _solve_piece(self, dz: float, guess: np.ndarray | None,
                     pseudo: bool = False) -> tuple[int, np.ndarray]:
        """Solve the equilibrium after the wall moved by dz (m) from the current state.

        ``pseudo``: by pseudo-transient continuation (:data:`PTC_SHIFT`,
        :data:`PTC_MAX_ITER`; :func:`catomenv.physics.implicit.newton_solve`). A solution
        that moved a body beyond half the Verlet skin is solved again on a list rebuilt at
        the solution's positions (the law is evaluated there: no pair is missed), at most
        :data:`MAX_REBUILDS` times. Returns (status, u). On success the bodies, contacts
        and loads are at the solution (bodies at rest); on failure the start state is
        restored.
        """
        drv, sim = self.drv, self.drv.sim
        sim._coerce_writable()
        self._slips = 0
        half2 = sim._p.half_skin2
        C = sim._C
        if max_moved2(sim.bodies.pos, C.pos_build) > 0.25 * half2:
            sim._rebuild()  # a fresh list before the bodies move by a whole increment
            sim._coerce_writable()
        a = drv.approach
        shift = self.PTC_SHIFT if pseudo else 0.0
        max_iter = self.PTC_MAX_ITER if pseudo else a.implicit_max_iter
        for attempt in range(self.MAX_REBUILDS + 1):
            W = self._work()
            B, C, P, S = sim._B, sim._C, sim._P, sim._S
            save_start(B, C, W)
            W.disp[:] = 0.0
            W.disp[drv._wall, 2] = dz
            W.u[:] = 0.0 if guess is None or guess.shape != W.u.shape else guess
            fn = self._bound(B, C, P, S, W)
            assume_closed(C, W)
            s = self.last
            for _ in range(self.MAX_RELEASES + 1):
                st = fn(B, C, P, S, W, a.implicit_tol, max_iter, self.H_X, self.H_R,
                        self.MAX_STEP, shift, self._out)  # fmt: skip
                it, nev, ratio, halv = self._out
                s.iterations += int(it)
                s.evaluations += int(nev)
                s.halvings += int(halv)
                s.ratio = float(ratio)
                sim._R.status[S_NSTEPS] += int(nev)  # keys the observation caches
                # the contacts assumed closed that the solution opens are let go, and
                # the equilibrium is solved again from there (active set)
                if st != CONVERGED or not release_opened(C.n, C.meta, W.closed):
                    break
                s.releases += 1
            else:
                st = ACTIVE_SET  # the active set did not settle
            if st != CONVERGED:
                restore_start(B, C, W)
                return st, W.u
            # a body beyond half the Verlet skin from the last build may have missed a
            # pair: rebuild at the solution's pose (the start's live rows are kept) and
            # solve again from the start with the solution as the guess
            d2 = max_moved2(B.pos, C.pos_build)
            if d2 <= half2:
                self._slips = slip_changes(C, P, W, 1e-6)
                break
            end = (B.pos.copy(), B.quat.copy())
            guess = W.u.copy()
            restore_start(B, C, W)
            if attempt == self.MAX_REBUILDS:
                return TOO_FAR, W.u  # halve the sub-increment
            B.pos[:] = end[0]
            B.quat[:] = end[1]
            sim._rebuild()
            sim._coerce_writable()
            B = sim._B
            B.pos[:] = W.pos0  # back to the start pose, on the list of the end pose
            B.quat[:] = W.quat0
        settle_at_rest(sim.bodies.vel, sim.bodies.angvel)
        sim._R.acc[A_FRIC] += W.floats[F_FRIC]  # the law's dissipations at the solution
        sim._R.acc[A_FRAC] += W.floats[F_FRAC]
        sim._R.status[S_NBREAK] += int(W.ints[I_NBREAK])
        return CONVERGED, W.u.copy()

    def _restore_piece(self) -> None:
        """Back to the start of the last solved sub-increment (its saved state)."""
        sim = self.drv.sim
        restore_start(sim._B, sim._C, self._W)

    # ------------------------------------------------------------------ predictor
    def _pose(self):
        b = self.drv.sim.bodies
        return b.pos.copy(), b.quat.copy()

    def _record_rate(self, pose0, dz: float) -> None:
        """The bodies' motion per metre of wall motion over the last increment (the
        secant predictor of the next one): displacement (m/m) and rotation vector (rad/m)
        of every dynamic body from ``pose0`` to now."""
        if dz == 0.0:
            return
        W = self._work()
        b = self.drv.sim.bodies
        x0, q0 = pose0
        self._rate = motion_rate(W.body, x0, q0, b.pos, b.quat, dz)

    def _guess(self, d: float):
        if d == 0.0 or self._rate is None:
            return None
        W = self._work()
        if self._rate.shape != W.u.shape:
            return None
        return self._rate * d

    # ------------------------------------------------------------------ an increment
    def increment(self, dz: float) -> SolveStats:
        """One increment of the program with its equilibrium solved (module docstring).

        The wall moves by dz (m) in ``implicit_substeps`` sub-increments; each starts
        from the secant predictor (the bodies' motion per metre of wall motion over the
        last increment, scaled) and is solved with the contacts of its start assumed
        closed until the solution opens them (:func:`catomenv.physics.implicit.
        assume_closed`); without a predictor (the first increment of a run) from rest. A
        sub-increment whose Newton solve fails is solved by pseudo-transient continuation
        (:data:`PTC_SHIFT`, once per increment); where it still fails after
        ``implicit_max_depth`` halvings, the explicit program runs the increment (the
        rest of it). ``dz = 0``: the equilibrium at the current wall position. Updates
        ``drv.dH`` and ``drv.steps`` (DEM steps plus law evaluations). Returns the
        :class:`SolveStats`.
        """
        drv = self.drv
        a = drv.approach
        self.last = stats = SolveStats()
        drv.mark_reference()
        pose0 = self._pose()
        W = self._work()
        big = int(6 * np.max(np.diff(W.comp_ptr))) if W.comp_ptr.size > 1 else 0
        if big > self.MAX_COMPONENT_DOF:  # see MAX_COMPONENT_DOF: the program itself
            stats.failure = "too_large"
            stats.fallbacks = 1
            n0 = drv.steps
            if dz != 0.0:
                p = drv.relax_increment(dz)
                ok, ub = p.converged, p.unbalanced
            else:
                _, ok, ub = drv.relax_equilibrium()
            stats.relax_steps = drv.steps - n0
            stats.status = "fallback" if ok else "failed"
            stats.ratio = float(ub)
            return stats
        rad = drv.sim.bodies.radius
        r = float(rad[rad > 0].min())
        n = max(1, int(a.implicit_substeps), int(math.ceil(abs(dz) / (self.MAX_PIECE_R * r))))
        n = n if dz != 0.0 else 1
        pieces = [(dz / n, 0)] * n
        done = 0.0
        while pieces:
            d, depth = pieces.pop(0)
            alpha0 = drv.rolling_angles_now().copy()
            guess = self._guess(d) if depth <= self.PREDICT_DEPTH else None
            if stats.dead_centre:
                guess = None
            st, u = self._solve_piece(d, guess)
            if st != CONVERGED and st != TOO_FAR and self.PTC_MAX_ITER > 0 and \
                    stats.pseudo == 0:
                # the branch of the equilibrium ends here: follow the structure by
                # pseudo-transient continuation to the equilibrium beyond
                if not stats.failure:
                    stats.failure = STATUS_NAMES[st]
                st, u = self._solve_piece(d, None, pseudo=True)
                stats.pseudo += 1
            if st == CONVERGED and d != 0.0 and depth < self.DEAD_DEPTH and \
                    crossed_dead_centre(alpha0, drv.rolling_angles_now()):
                # a module crossed the straight line: approach it in shorter pieces,
                # solved from rest (where it locks, only a solve without the predictor's
                # motion finds the lock)
                self._restore_piece()
                stats.dead_centre += 1
                pieces[:0] = [(0.5 * d, depth + 1), (0.5 * d, depth + 1)]
                continue
            if st != CONVERGED:
                if not stats.failure:
                    stats.failure = STATUS_NAMES[st]
                if depth < a.implicit_max_depth and d != 0.0:
                    pieces[:0] = [(0.5 * d, depth + 1), (0.5 * d, depth + 1)]
                    continue
                p_rest = self._pose()
                self._fallback(dz - done, stats)
                self._record_rate(p_rest, dz - done)
                break
            stats.substeps += 1
            stats.slip_changes += self._slips
            done += d
            drv.dH += d
            # deactivation past the line's end, then the same wall position again
            for _ in range(drv.scene.n_active + 1):
                if not drv.check_deactivation():
                    break
                st, u = self._solve_piece(0.0, None)
                if st != CONVERGED:
                    stats.failure = stats.failure or STATUS_NAMES[st]
                    self._fallback(dz - done, stats)
                    pieces = []
                    break
        if stats.fallbacks == 0:
            self._record_rate(pose0, dz)
        drv.steps += stats.evaluations
        return stats

    def _fallback(self, rest: float, stats: SolveStats) -> None:
        """The explicit program for the rest of the increment (m) from the current state
        (the start of the failed sub-increment), its final approach solved.

        Where the equilibrium branch of the sub-increment ends (a module snaps over to a
        new partner, a jam) the structure moves dynamically: the program's fast move of
        ``rest - creep`` and its coarse relaxation find the new configuration; the last
        ``creep`` metres, its final approach, fine relaxation and average, are then one
        Newton solve from rest (the contacts are established, the solve converges as
        in a smooth increment). If that solve fails too, the program's own final approach
        finishes (:meth:`~catomenv.measure.quasistatic.QuasiStaticDriver.creep_move`, fine
        relaxation, average). ``rest = 0``: the coarse relaxation, then the solve.
        """
        drv = self.drv
        a = drv.approach
        stats.fallbacks += 1
        n0 = drv.steps
        sgn = 1.0 if rest >= 0 else -1.0
        creep = min(drv.creep, abs(rest))
        drv.move(rest - sgn * creep if abs(rest) > creep else 0.0)
        drv.relax(10.0 * a.unbalanced_tol, 10.0 * a.force_rtol)
        stats.relax_steps += drv.steps - n0
        st, _ = self._solve_piece(sgn * creep, None)
        if st == CONVERGED:
            drv.dH += sgn * creep
            stats.status = "fallback"
            return
        n1 = drv.steps
        drv.mark_reference()
        if creep > 0.0:
            drv.creep_move(sgn * creep, drv.creep_steps)
        _, ok, ub = drv.relax_equilibrium()
        stats.relax_steps += drv.steps - n1
        stats.status = "fallback" if ok else "failed"
        stats.ratio = float(ub)


__all__ = ["ImplicitSolver", "SolveStats"]
