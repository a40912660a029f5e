# ruff: noqa: F405  (Yade names from `from yade import *`: O, Vector3, CohFrictMat, engines)
# Shared part of the Yade reference scripts beside it (not a script: ``yade -x`` runs the
# others). Imported by them as ``import _shared`` after
#     sys.path.insert(0, os.path.dirname(os.path.abspath(sys.argv[0])))
# (``yade -x SCRIPT`` sets sys.argv[0] to the script's path but does not put its folder on
# sys.path). System Python inside Yade 2023.02a, no catomenv. SI units, z vertical.
#
# * read_params / write_result: the JSON files named by $CATOMENV_YADE_PARAMS and
#   $CATOMENV_YADE_OUT (catomenv.bench._yade.run_yade_script);
# * set_bond: bond or break one interaction (the index rule's primitive);
# * CatomenvScene: a catomenv Scene exported by catomenv.bench._yade.scene_params built in
#   Yade -- bodies, CohFrictMat materials, strong / weak bonds, the index rule of Sec. 3.3,
#   torques, the measured wall (see scene_points.py for the scene keys).
import json
import math
import os
import sys

from yade import *  # noqa: F401,F403  (O, utils, Vector3, CohFrictMat, engines)
from yade import utils
from yade.minieigenHP import Vector3


def read_params():
    """The parameter dict of $CATOMENV_YADE_PARAMS (or argv[1]); {} if none."""
    path = os.environ.get("CATOMENV_YADE_PARAMS") or (sys.argv[1] if len(sys.argv) > 1 else "")
    if not path:
        return {}
    with open(path) as f:
        return json.load(f)


def write_result(result):
    """Write ``result`` as JSON to $CATOMENV_YADE_OUT (or argv[2]; stdout if none), atomically."""
    path = os.environ.get("CATOMENV_YADE_OUT") or (sys.argv[2] if len(sys.argv) > 2 else "")
    text = json.dumps(result, indent=1, sort_keys=True)
    if not path:
        print(text)
        return
    with open(path + ".tmp", "w") as f:
        f.write(text)
    os.replace(path + ".tmp", path)


def yade_version():
    import yade.config

    return yade.config.version


def set_bond(i, want):
    """Bond (initCohesion, the law re-creates the cohesion) or break interaction ``i``
    (cohesionBroken, adhesions 0) so that it is bonded iff ``want``."""
    ph = i.phys
    if want and ph.cohesionBroken and not ph.initCohesion:
        ph.initCohesion = True
    elif not want and not ph.cohesionBroken:
        ph.cohesionBroken = True
        ph.normalAdhesion = 0.0
        ph.shearAdhesion = 0.0


BLOCK = "xyzXYZ"


class CatomenvScene:
    """A catomenv scene in O: materials, bodies, torques and the bond rules.

    ``S``: the scene dict (catomenv.bench._yade.scene_params); ``cohesion`` (Pa): normal and
    shear cohesion of the bonds. Materials: one CohFrictMat per (catomenv material, body
    properties); momentRotationLaw on the materials that form strong pairs, off on the
    others (a weak bond: normal + shear cohesion, free rolling and twisting); isCohesive only
    on materials of cohering pairs. Collision masks: dynamic bodies 3, kinematic wall bodies
    2, other kinematic bodies 1, so kinematic-kinematic pairs of the two walls (the pump's
    device and its walls) never interact (catomenv's DEMParams.skip_kinematic_pairs).
    """

    def __init__(self, S, cohesion):
        self.S = S
        self.n = len(S["pos"])
        self.role, self.mat, self.index = S["role"], S["material"], S["index"]
        self.dyn, self.bond = S["dynamic"], S["bond"]
        self.upper = [int(b) for b in S["upper"]]
        upper_set = set(self.upper)
        bond = self.bond
        nm = len(bond)
        self.strong_mats = {a for a in range(nm) for b in range(nm) if bond[a][b] == 2}
        # materials in no cohering pair (the pump's device) are not cohesive: setCohesionNow
        # of the first step would otherwise bond them across the detection margin (0.1 % of
        # a 1e4 r device is 10 r) and kick their neighbours in that step
        self.cohesive_mats = {a for a in range(nm) for b in range(nm) if bond[a][b] != 0}
        self.cohesion = cohesion
        self._mats = {}
        ids = []
        for b in range(self.n):
            s = utils.sphere(tuple(S["pos"][b]), S["radius"][b], material=self._material(b),
                             fixed=not self.dyn[b])  # fmt: skip
            s.mask = 3 if self.dyn[b] else (2 if b in upper_set else 1)
            if self.dyn[b] and S["blocked"][b]:
                s.state.blockedDOFs = "".join(
                    c for k, c in enumerate(BLOCK) if S["blocked"][b] & (1 << k)
                )
            ids.append(O.bodies.append(s))
        assert ids == list(range(self.n))
        self.ids = ids
        self.actives = [b for b in range(self.n) if self.role[b] == 1]
        for b in self.actives:
            O.forces.setPermT(b, Vector3(*S["torque"][b]))

    def _material(self, b):
        S, mat = self.S, self.mat
        key = (mat[b], S["young"][b], S["ks_ratio"][b], S["friction"][b], S["radius"][b],
               S["mass"][b])  # fmt: skip
        if key not in self._mats:
            r = S["radius"][b]
            rho = S["mass"][b] / (4.0 / 3.0 * math.pi * r**3)
            self._mats[key] = O.materials.append(
                CohFrictMat(
                    young=S["young"][b],
                    poisson=S["ks_ratio"][b],
                    frictionAngle=math.atan(S["friction"][b]),
                    density=rho,
                    isCohesive=mat[b] in self.cohesive_mats,
                    momentRotationLaw=mat[b] in self.strong_mats,
                    normalCohesion=self.cohesion,
                    shearCohesion=self.cohesion,
                    label=f"m{len(self._mats)}",
                )
            )
        return self._mats[key]

    # ------------------------------------------------------------- bond rules (Sec. 3.3)
    def can_attach(self, a, o, top_a):
        """A fixed module attaches by material; an active one also needs o to have the
        highest index among all its neighbours."""
        if self.bond[self.mat[a]][self.mat[o]] == 0:
            return False
        if self.role[a] == 1:
            return self.index[o] == top_a
        return True

    def top_index(self, a):
        index = self.index
        return max((index[i.id2 if i.id1 == a else i.id1] for i in O.interactions.withBody(a)
                    if i.isReal), default=-1)  # fmt: skip

    def want_bond(self, i, tops):
        a, o = i.id1, i.id2
        role = self.role
        if role[a] == 0 and role[o] == 0:
            return self.bond[self.mat[a]][self.mat[o]] == 2
        ta = tops.get(a) if role[a] == 1 else None
        to = tops.get(o) if role[o] == 1 else None
        return self.can_attach(a, o, ta) and self.can_attach(o, a, to)

    set_bond = staticmethod(set_bond)

    def reconnect(self):
        """Apply the index rule to every contact of an active module."""
        tops = {a: self.top_index(a) for a in self.actives}
        seen = set()
        for a in self.actives:
            for i in O.interactions.withBody(a):
                if not i.isReal or (i.id1, i.id2) in seen:
                    continue
                seen.add((i.id1, i.id2))
                self.set_bond(i, self.want_bond(i, tops))

    def engines(self, damping, detection_factor, extra=()):
        """O.engines for the scene (``extra`` engines before the integrator); returns the
        (Ig2, Bo1, TranslationEngine of the wall) to adjust after the first step."""
        ig2 = Ig2_Sphere_Sphere_ScGeom6D(interactionDetectionFactor=detection_factor)
        bo1 = Bo1_Sphere_Aabb(aabbEnlargeFactor=detection_factor)
        ip2 = Ip2_CohFrictMat_CohFrictMat_CohFrictPhys(setCohesionNow=True,
                                                       setCohesionOnNewContacts=False)  # fmt: skip
        lift = TranslationEngine(ids=self.upper, translationAxis=(0, 0, 1), velocity=0.0)
        O.engines = [
            ForceResetter(),
            InsertionSortCollider([bo1]),
            InteractionLoop([ig2], [ip2], [Law2_ScGeom6D_CohFrictPhys_CohesionMoment()]),
            lift,
            *extra,
            NewtonIntegrator(damping=damping),
        ]
        return ig2, bo1, lift

    def first_step(self, ig2, bo1):
        """One step (setCohesionNow on the touching pairs), then the detection margin off and
        every bond set by the rules (a bond survives iff the pair may bond)."""
        O.step()
        ig2.interactionDetectionFactor = 1.0
        bo1.aabbEnlargeFactor = 1.0
        tops0 = {a: self.top_index(a) for a in self.actives}
        for i in O.interactions:
            if i.isReal:
                self.set_bond(i, self.want_bond(i, tops0))

    def wall_fz(self):
        """Vertical force on the measured wall's bodies, N (+ = pushing it up)."""
        return sum(O.forces.f(b)[2] for b in self.upper)

    def weak_bonds(self):
        return sum(1 for a in self.actives for i in O.interactions.withBody(a)
                   if i.isReal and not i.phys.cohesionBroken)  # fmt: skip
