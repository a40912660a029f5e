# ruff: noqa: F821  (Yade globals: O, utils, Vector3, CohFrictMat, engines, version)
# Yade reference on ANY catomenv scene: the bodies, materials, bonds, indexes, torques and
# kinematic walls come from the params JSON (catomenv.bench._yade.scene_points exports a
# catomenv Scene), so both codes run the same scene by construction. Force program of
# Sec. 4.1 / Fig. 7 per point dH_i: the kinematic upper-wall bodies move to dH_i with
# v = v_max sin^2(pi t/T) over `move_steps` steps, stop, relax until unbalancedForce <
# relax_tol, and the vertical force on them is averaged over `avg_steps` steps.
#
# Run:  CATOMENV_YADE_PARAMS=p.json CATOMENV_YADE_OUT=o.json yade -j1 -n -x scene_points.py
# Self-contained: system Python inside Yade 2023.02a, no catomenv. SI units, z vertical.
#
# Scene keys (one entry per body unless said otherwise): pos (n x 3, m), radius (m),
# mass (kg), young (Pa), ks_ratio, friction (mu), role (0 fixed, 1 active), material,
# index, dynamic (bool), blocked (bit mask x y z X Y Z = 1 2 4 8 16 32), torque (n x 3,
# N m, permanent), bond (M x M: 0 none, 1 weak, 2 strong), upper (ids of the kinematic
# bodies of the measured wall).
# Materials: one CohFrictMat per (catomenv material, body properties); momentRotationLaw
# on the materials that form strong pairs, off on the others (a weak bond: normal + shear
# cohesion, free rolling and twisting); isCohesive only on materials of cohering pairs.
# After the first step (setCohesionNow on touching
# pairs) a bond survives iff the pair may bond: strong pairs of fixed modules by
# material, weak pairs by material and the index rule of Sec. 3.3 (an active coheres
# with a neighbour only if it has the highest index among all its neighbours), both ways.
# The index rule is applied in Python every `reconnect_every` steps.
# Collision masks: dynamic bodies 3, kinematic wall bodies 2, other kinematic bodies 1,
# so kinematic-kinematic pairs of the two walls (the pump's device and its walls) never
# interact (catomenv's DEMParams.skip_kinematic_pairs).
import json
import math
import os
import sys
import time

from yade import utils  # noqa: F401  (also a global in yade -x)


def read_params():
    path = os.environ.get("CATOMENV_YADE_PARAMS") or (sys.argv[1] if len(sys.argv) > 1 else "")
    if not path:
        return {}
    with open(path) as f:
        return json.load(f)


def write_result(result):
    path = os.environ.get("CATOMENV_YADE_OUT") or (sys.argv[2] if len(sys.argv) > 2 else "")
    text = json.dumps(result, indent=1, sort_keys=True)
    if not path:
        print(text)
        return
    with open(path + ".tmp", "w") as f:
        f.write(text)
    os.replace(path + ".tmp", path)


P = {
    "damping": 0.3,
    "cohesion": 1e12,
    "dH_points": [],
    "move_steps": 40000,
    "relax_tol": 1e-4,
    "check_every": 50,
    "min_relax_steps": 200,
    "max_relax_steps": 400000,
    "avg_steps": 100,
    "dt_factor": 0.3,
    "reconnect_every": 1,
    "detection_factor": 1.001,
    "dump_contacts": False,
}
P.update(read_params())
S = P["scene"]
n = len(S["pos"])
role, mat, index = S["role"], S["material"], S["index"]
dyn, bond = S["dynamic"], S["bond"]
upper = [int(b) for b in S["upper"]]
upper_set = set(upper)
strong_mats = {a for a in range(len(bond)) for b in range(len(bond)) if bond[a][b] == 2}
# materials in no cohering pair (the pump's device) are not cohesive: setCohesionNow of the
# first step would otherwise bond them across the detection margin (0.1 % of a 1e4 r
# device is 10 r) and kick their neighbours in that step
cohesive_mats = {a for a in range(len(bond)) for b in range(len(bond)) if bond[a][b] != 0}

mats = {}


def material(b):
    key = (mat[b], S["young"][b], S["ks_ratio"][b], S["friction"][b], S["radius"][b],
           S["mass"][b])  # fmt: skip
    if key not in mats:
        r = S["radius"][b]
        rho = S["mass"][b] / (4.0 / 3.0 * math.pi * r**3)
        mats[key] = O.materials.append(
            CohFrictMat(
                young=S["young"][b],
                poisson=S["ks_ratio"][b],
                frictionAngle=math.atan(S["friction"][b]),
                density=rho,
                isCohesive=mat[b] in cohesive_mats,
                momentRotationLaw=mat[b] in strong_mats,
                normalCohesion=P["cohesion"],
                shearCohesion=P["cohesion"],
                label=f"m{len(mats)}",
            )
        )
    return mats[key]


BLOCK = "xyzXYZ"
ids = []
for b in range(n):
    s = utils.sphere(tuple(S["pos"][b]), S["radius"][b], material=material(b), fixed=not dyn[b])
    s.mask = 3 if dyn[b] else (2 if b in upper_set else 1)
    if dyn[b] and S["blocked"][b]:
        s.state.blockedDOFs = "".join(c for k, c in enumerate(BLOCK) if S["blocked"][b] & (1 << k))
    ids.append(O.bodies.append(s))
assert ids == list(range(n))
actives = [b for b in range(n) if role[b] == 1]
for b in actives:
    O.forces.setPermT(b, Vector3(*S["torque"][b]))


def can_attach(a, o, top_a):
    """Sec. 3.3: a fixed module attaches by material; an active one also needs o to have
    the highest index among all its neighbours."""
    if bond[mat[a]][mat[o]] == 0:
        return False
    if role[a] == 1:
        return index[o] == top_a
    return True


def top_index(a):
    return max((index[i.id2 if i.id1 == a else i.id1] for i in O.interactions.withBody(a)
                if i.isReal), default=-1)  # fmt: skip


def want_bond(i, tops):
    a, o = i.id1, i.id2
    if role[a] == 0 and role[o] == 0:
        return bond[mat[a]][mat[o]] == 2
    ta = tops.get(a) if role[a] == 1 else None
    to = tops.get(o) if role[o] == 1 else None
    return can_attach(a, o, ta) and can_attach(o, a, to)


def set_bond(i, want):
    ph = i.phys
    if want and ph.cohesionBroken and not ph.initCohesion:
        ph.initCohesion = True
    elif not want and not ph.cohesionBroken:
        ph.cohesionBroken = True
        ph.normalAdhesion = 0.0
        ph.shearAdhesion = 0.0


def reconnect():
    tops = {a: top_index(a) for a in actives}
    seen = set()
    for a in actives:
        for i in O.interactions.withBody(a):
            if not i.isReal or (i.id1, i.id2) in seen:
                continue
            seen.add((i.id1, i.id2))
            set_bond(i, want_bond(i, tops))


fac = P["detection_factor"]
ig2 = Ig2_Sphere_Sphere_ScGeom6D(interactionDetectionFactor=fac)
bo1 = Bo1_Sphere_Aabb(aabbEnlargeFactor=fac)
ip2 = Ip2_CohFrictMat_CohFrictMat_CohFrictPhys(setCohesionNow=True, setCohesionOnNewContacts=False)
lift = TranslationEngine(ids=upper, translationAxis=(0, 0, 1), velocity=0.0)
O.engines = [
    ForceResetter(),
    InsertionSortCollider([bo1]),
    InteractionLoop([ig2], [ip2], [Law2_ScGeom6D_CohFrictPhys_CohesionMoment()]),
    lift,
    NewtonIntegrator(damping=P["damping"]),
]
O.dt = P["dt_factor"] * utils.PWaveTimeStep()
O.step()
ig2.interactionDetectionFactor = 1.0
bo1.aabbEnlargeFactor = 1.0
tops0 = {a: top_index(a) for a in actives}
for i in O.interactions:
    if i.isReal:
        set_bond(i, want_bond(i, tops0))
REC = int(P["reconnect_every"])
ref = {b: Vector3(O.bodies[b].state.pos) for b in upper}


def step():
    O.step()
    if O.iter % REC == 0:
        reconnect()


def relax():
    k = 0
    ce = int(P["check_every"])
    while k < P["min_relax_steps"] or utils.unbalancedForce() > P["relax_tol"]:
        for _ in range(ce):
            step()
        k += ce
        if k >= P["max_relax_steps"]:
            return -k
    return k


def wall_fz():
    return sum(O.forces.f(b)[2] for b in upper)


def average_force():
    s = 0.0
    m = int(P["avg_steps"])
    for _ in range(m):
        step()
        s += wall_fz()
    return s / m


def current_dH():
    b = upper[0]
    return O.bodies[b].state.pos[2] - ref[b][2]


def move_to(dH, steps):
    dz = dH - current_dH()
    T = steps * O.dt
    vmax = 2.0 * dz / T
    for j in range(steps):
        lift.velocity = vmax * math.sin(math.pi * (j + 0.5) * O.dt / T) ** 2
        step()
    lift.velocity = 0.0
    for b in upper:
        O.bodies[b].state.vel = Vector3(0, 0, 0)
        O.bodies[b].state.pos = ref[b] + Vector3(0, 0, dH)


def contact_dump():
    out = []
    for i in O.interactions:
        if not i.isReal:
            continue
        if not (dyn[i.id1] or dyn[i.id2]):
            continue
        ph = i.phys
        fn = ph.normalForce.norm()
        fs = ph.shearForce
        out.append({
            "i": i.id1, "j": i.id2, "bonded": not ph.cohesionBroken,
            "fn_N": fn, "fs_N": [fs[0], fs[1], fs[2]],
            "mobilisation": (fs.norm() / (ph.tangensOfFrictionAngle * fn)
                             if ph.cohesionBroken and fn > 0 and ph.tangensOfFrictionAngle > 0
                             else None),
        })  # fmt: skip
    return out


initial_relax = relax()
points = []
t_all = time.perf_counter()
for dH in P["dH_points"]:
    t0 = time.perf_counter()
    it0 = O.iter
    move_to(float(dH), int(P["move_steps"]))
    nr = relax()
    f = average_force()
    weak = sum(1 for a in actives for i in O.interactions.withBody(a)
               if i.isReal and not i.phys.cohesionBroken)  # fmt: skip
    pt = {
        "dH_m": current_dH(),
        "lifting_N": f,
        "relax_steps": nr,
        "weak_bonds": weak,
        "steps": O.iter - it0,
        "wall_s": time.perf_counter() - t0,
    }
    if P["dump_contacts"]:
        pt["contacts"] = contact_dump()
    points.append(pt)
wall = time.perf_counter() - t_all
write_result(
    {
        "points": points,
        "n_bodies": len(O.bodies),
        "n_active": len(actives),
        "wall_s": wall,
        "wall_s_per_point": wall / max(1, len(points)),
        "steps_total": O.iter,
        "initial_relax_steps": initial_relax,
        "dt_s": O.dt,
        "yade_version": version,
        "params": {k: v for k, v in P.items() if k != "scene"},
    }
)
