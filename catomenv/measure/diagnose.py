"""Evidence carried by every measured point: friction mobilisation, balance, uniqueness.

Read from the final state of a quasi-static increment (:meth:`QuasiStaticDriver.increment`):

* **friction mobilisation** of every frictional contact that carries force (Fn above
  ``FN_FLOOR * tau/r``) and touches a dynamic body: ``m = |Fs|/(mu Fn)`` (1 at the
  Coulomb limit), and its slip over the final approach
  (:func:`catomenv.physics.mobilisation.contact_slip`). The rigid formulas (Appendix)
  describe monotone sliding: every such contact of the paper's mechanisms slides at the
  limit against its slip. A contact below the limit (``m < 1 - SLIDING_TOL``) or whose
  friction points *along* its slip (reversed: it slipped back at the end) holds friction
  the mechanism does not mobilise. ``friction_deficit`` sums what is missing,
  ``(mu Fn - F_t,opposing)`` over those contacts, relative to the wall force (floor
  ``tau/r``): a bound of order one on the relative force error it causes, used as the
  trigger and error estimate of the refinement (:mod:`catomenv.measure.adaptive`).
  A released module (deactivated at the end of its line: a free sphere, no torque, no
  bond) is not part of the mechanism: where it did not slip it is carried along by its
  neighbours and its friction sticks without any lock, so those contacts are left out
  (whether their friction could change the wall force is what the uniqueness analysis
  says: the released module is one of its free bodies). Counting them flagged points
  whose force was Eq. (1) within 1e-4 with a "deficit" of 8-13 % (Fig. 8 after the
  first deactivation); a released module's contact that slipped is counted;
* the **unbalanced-force ratio** reached and whether the relaxation met its criterion;
* **uniqueness**: the range of equilibrium wall forces of the final contact set
  (:func:`catomenv.measure.equilibrium.equilibrium_range`);
* the **wall contacts**: how many live contacts of the measured wall carry force (0 with
  a zero force: the actuator no longer touches the wall, status ``jammed``).

SI units; ratios are dimensionless.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from ..defaults import DIAGNOSTICS
from ..physics.mobilisation import contact_slip, friction_mobilisation
from ..physics.state import ACTIVE, NO_BOND
from .equilibrium import SLIDING_TOL, equilibrium_range

#: frictional contacts with Fn below FN_FLOOR * tau/r are ignored (N per N;
#: :data:`catomenv.defaults.DIAGNOSTICS`)
FN_FLOOR = DIAGNOSTICS["fn_floor"].default


@dataclass
class PointDiagnostics:
    """Diagnostics of one measured point (see the module docstring); SI, ratios (-)."""

    n_friction: int = 0  # frictional contacts carrying force
    mobilisation_min: float = math.nan  # min |Fs|/(mu Fn) over them
    n_unmobilised: int = 0  # below the limit, 1 - SLIDING_TOL
    n_reversed: int = 0  # friction along the slip of the final approach
    friction_deficit: float = 0.0  # unmobilised friction / max(|F|, tau/r)
    unbalanced: float = math.nan  # unbalanced-force ratio reached
    relaxed: bool = True  # the equilibrium criterion was met
    wall_contacts: int = 0  # live contacts of the wall with Fn > 0
    unique: bool = True  # the wall force is the only equilibrium of the contact set
    range_lo_N: float = math.nan  # range of equilibrium wall forces, N (lower bound of it)
    range_hi_N: float = math.nan
    n_free: int = 0  # self-equilibrated force systems that change the wall force

    def as_dict(self) -> dict:
        return asdict(self)

    def range_width(self, force: float, floor: float) -> float:
        """Width of the equilibrium range relative to max(|force|, floor) (-)."""
        if self.unique:
            return 0.0
        w = self.range_hi_N - self.range_lo_N
        return w / max(abs(force), floor) if math.isfinite(w) else math.inf

    def limit_gap(self, force: float, floor: float, lifting: bool) -> float:
        """Distance of ``force`` (N) from the limit end of the equilibrium range relative
        to max(|force|, floor) (-): the lower end for a lifting point, the upper end for a
        yield point (0 if unique, inf if that end is unbounded).

        Lifting and yield are the two limit states of the actuator's equilibria with
        friction: the lifting force is the smallest wall force the contact set can
        balance with its sliding contacts at the Coulomb limit (below it the actuator
        extends), the yield force the largest (above it the wall pushes it back), and the
        frictionless force lies between them (Fig. 7, Appendix A.1.2). A range that
        reaches past the force only on the other side is the other limit state's, not a
        second lifting (yield) force.
        """
        if self.unique:
            return 0.0
        end = self.range_lo_N if lifting else self.range_hi_N
        if not math.isfinite(end):
            return math.inf
        return max(force - end if lifting else end - force, 0.0) / max(abs(force), floor)


def wall_mask(drv) -> np.ndarray:
    """(n_bodies,) bool: the measured wall, i.e. the upper group and the frame it holds."""
    b = drv.sim.bodies
    fr = b.frame[drv.scene.upper_ids]
    return (b.group == drv.scene.upper_group) | np.isin(b.frame, fr[fr >= 0])


def contact_table(drv, c: dict | None = None) -> dict:
    """Per live contact of ``drv.sim``: ``contacts()`` plus ``mobilisation`` (-, NaN where
    undefined), ``slip_length_m``, ``slip_m`` (k, 3) over the final approach, ``cos_slip``
    (cosine of Fs with the slip; < 0 is friction opposing it) and ``considered`` (a
    frictional contact carrying force with a dynamic body, except a released module's
    contact that did not slip: see the module docstring)."""
    sim = drv.sim
    b = sim.bodies
    c = sim.contacts() if c is None else c
    mob, lam = friction_mobilisation(c["fn"], c["fs"], c["kind"], c["i"], c["j"], b.friction,
                                     b.young, b.ks_ratio, b.radius, int(NO_BOND))  # fmt: skip
    p0, q0 = drv.reference_pose
    s = contact_slip(b.pos, b.quat, p0, q0, b.radius, c["i"], c["j"], c["normal"], c["overlap"])
    sn = np.linalg.norm(s, axis=1)
    fsn = np.linalg.norm(c["fs"], axis=1)
    den = fsn * sn
    cos = np.where(den > 0, np.einsum("ij,ij->i", c["fs"], s) / np.where(den > 0, den, 1.0), 0.0)
    floor = FN_FLOOR * drv.scene.tau / drv.scene.r
    dyn = b.dynamic[c["i"]] | b.dynamic[c["j"]]
    # a released module (a free sphere, Sec. 3.1.1 deactivation) whose contact did not slip
    # is carried along by its neighbours: no mechanism slides there
    rel = np.zeros(b.n, dtype=bool)
    released = getattr(drv, "released", None)
    if released is not None and np.any(released):
        rel[drv.scene.active_ids[released]] = True
    carried = (rel[c["i"]] | rel[c["j"]]) & ~(np.linalg.norm(s, axis=1) > lam)
    considered = np.isfinite(mob) & dyn & (c["fn"] > floor) & ~carried
    return {**c, "mobilisation": mob, "slip_length_m": lam, "slip_m": s, "cos_slip": cos,
            "considered": considered}  # fmt: skip


def diagnose(drv, force: float, unbalanced: float = math.nan, relaxed: bool = True,
             uniqueness: bool = True) -> PointDiagnostics:  # fmt: skip
    """:class:`PointDiagnostics` of the driver's current state, measured ``force`` (N)."""
    sim = drv.sim
    b = sim.bodies
    t = contact_table(drv)
    sel = t["considered"]
    m = t["mobilisation"][sel]
    fn = t["fn"][sel]
    mu = np.minimum(b.friction[t["i"][sel]], b.friction[t["j"][sel]])
    slipped = np.linalg.norm(t["slip_m"][sel], axis=1) > t["slip_length_m"][sel]
    reversed_ = slipped & (t["cos_slip"][sel] > 0.0)
    unmob = m < 1.0 - SLIDING_TOL
    # friction opposing the slip where the contact slipped, else its magnitude
    fsn = np.linalg.norm(t["fs"][sel], axis=1)
    opposing = np.where(slipped, -t["cos_slip"][sel] * fsn, fsn)
    bad = unmob | reversed_
    floor = drv.scene.tau / drv.scene.r
    deficit = float(np.sum((mu * fn - opposing)[bad])) / max(abs(force), floor)
    wm = wall_mask(drv)
    on_wall = (wm[t["i"]] ^ wm[t["j"]]) & (t["fn"] > 0.0)
    d = PointDiagnostics(
        n_friction=int(sel.sum()),
        mobilisation_min=float(m.min()) if m.size else math.nan,
        n_unmobilised=int(unmob.sum()),
        n_reversed=int(reversed_.sum()),
        friction_deficit=max(deficit, 0.0),
        unbalanced=float(unbalanced),
        relaxed=bool(relaxed),
        wall_contacts=int(on_wall.sum()),
    )
    if uniqueness and np.any(b.role[b.dynamic] == ACTIVE):
        slid = ((np.linalg.norm(t["slip_m"], axis=1) > t["slip_length_m"]) & (t["cos_slip"] < 0)
                & (t["kind"] == NO_BOND))  # fmt: skip
        # uniqueness depends on the contact set (which pairs touch, bonded or not, sliding
        # or not): a point whose set equals the previous point's, found unique there, is
        # unique (the easy mid-cycle points skip the analysis)
        free = b.dynamic & (b.role == ACTIVE)
        sel_f = free[t["i"]] | free[t["j"]]
        at_limit = np.isfinite(t["mobilisation"]) & (t["mobilisation"] >= 1.0 - SLIDING_TOL)
        key = np.stack([t["i"], t["j"], t["kind"].astype(np.int64),
                        (slid | at_limit).astype(np.int64)], axis=1)[sel_f]  # fmt: skip
        sig = key[np.lexsort(key.T[::-1])].tobytes() if key.size else b""
        cache = getattr(drv, "_unique_signature", None)
        if cache is not None and cache == sig:
            d.range_lo_N = d.range_hi_N = float(force)
        else:
            er = equilibrium_range(sim, wm, t["mobilisation"], t, slid)
            d.unique = er.unique
            d.range_lo_N = er.lo_N
            d.range_hi_N = er.hi_N
            d.n_free = er.n_free
            drv._unique_signature = sig if er.unique else None
    return d
