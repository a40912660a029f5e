# ruff: noqa: F821  (Yade globals: O, utils, Vector3, CohFrictMat, engines, version)
# Yade reference: force-elongation points of the Nz x 1 single-window square linear actuator
# (paper Sec. 2.3.1, Fig. 3-4, force program of Sec. 4.1 / Fig. 7), compared with Eq. (1).
#
# Run:  CATOMENV_YADE_PARAMS=p.json CATOMENV_YADE_OUT=o.json yade -j1 -n -x square_actuator.py
# System Python inside Yade 2023.02a, no catomenv (read_params / write_result: _shared.py).
# SI units, z vertical.
#
# Scene (lattice spacing d = 2r, Nx = 1, so 3 x 3 modules wide and Nz + 2 high; see
# docs/yade-reference.md):
#   frame E ("even", moves): centre line (0, 0, z d), z = 1..Nz, and top plane z = Nz + 1
#            (3 x 3). Non-dynamic, moved up by TranslationEngine.
#   frame O ("odd", static): ring (the 8 positions around the centre) z = 1..Nz, minus the
#            windows, and bottom plane z = 0 (3 x 3). Non-dynamic.
#   windows: the 4 face positions (+-d, 0), (0, +-d) at z_w = Nz, Nz - 2, ... >= 2
#            (ceil((Nz-1)/2) rows, p = 2); each holds an active module (dynamic, CohFrictMat
#            momentRotationLaw=False) with the permanent torque tau * (z x n), n the unit
#            vector from the centre line to the module, so it rolls DOWN along the centre
#            line and pushes frame O down / frame E up (mechanism M-I mirrored, Fig. 21).
#   bonds: E-E and O-O pairs strong (cohesive, momentRotationLaw=True; irrelevant for the
#            non-dynamic frames but present); an active module is weakly bonded (normal +
#            shear cohesion, free rolling) to centre-line modules only, by the paper's index
#            rule (Sec. 3.3): centre-line module at level z has index Nz + 1 - z, all other
#            modules 0; an active module coheres with a centre-line neighbour only if that
#            neighbour has the highest index among all its current neighbours. The rule is
#            applied in Python every `reconnect_every` steps (break: cohesionBroken = True,
#            normalAdhesion = shearAdhesion = 0; set: initCohesion = True).
#   dynamic_frames (default False): the centre-line and ring modules are dynamic (free
#            spheres held by their strong bonds, as in catomenv's scene) and only the two
#            planes are kinematic (bottom fixed, top moved); the frames then deform elastically.
#   All materials: E = young, poisson (= ks/kn) = ks_ratio, frictionAngle = atan(mu),
#   density from m = 0.69 ug; Cundall damping; dt = dt_factor * PWaveTimeStep().
# Force program per point dH_i (Fig. 7): frame E moves up to dH_i (v = v_max sin^2(pi t/T)
# over `move_steps` steps), stops, relaxes until unbalancedForce < relax_tol, and the vertical
# force on frame E is averaged over `avg_steps` steps (lifting force). Optionally (do_yield)
# E then moves down by `down_step`, relaxes and is measured again (yield force).
import math
import os
import sys
import time

from yade import utils  # noqa: F401  (also a global in yade -x)

sys.path.insert(0, os.path.dirname(os.path.abspath(sys.argv[0])))
from _shared import read_params, set_bond, write_result  # noqa: E402

SQRT3 = math.sqrt(3.0)


def f_I(h, r, tau, mu, eps, k=1.0):
    """Eq. (16) with Eqs. (17)-(18) (N); None where wedged (Eqs. 19-20)."""
    xi = (2.0 * r + h) / (2.0 * k * r)
    x = math.sqrt(1.0 + xi * xi)
    a = (x * x + 1.0 - 1.0 / (k * k)) / (2.0 * x)
    b = math.sqrt(max(0.0, 1.0 - a * a))
    ca = a / x + b * xi / x
    sa = a * xi / x - b / x
    cb = k * (1.0 - ca)
    sb = k * (xi - sa)
    s_ba = sb * ca - cb * sa
    c_ba = cb * ca + sb * sa
    num = tau * (sb + eps * mu * cb) / r
    den = eps * mu * (1.0 + k * c_ba) + k * s_ba
    if num <= 0.0 or den <= 0.0:
        return None
    return num / den


def square_force(dH, r, tau, Nz, mu, eps, Nx=1, p=2):
    """Eq. (1) with Eqs. (2)-(5): overall force (N) at elongation dH (m); None if wedged."""
    nx = 2 * Nx * (Nx + 1)
    rows0 = -(-(Nz - 1) // p)
    u = dH / (2.0 * r)
    left = int(math.floor((u + p - 1.0) / p))
    n1 = nx * max(rows0 - left, 0)
    g2 = int(math.floor(((u + p - SQRT3) % p) / (p + 1.0 - SQRT3)))
    n2 = nx * g2 if left <= rows0 else 0
    h0 = (3.0 - math.sqrt(4.0 * SQRT3 - 3.0)) * r
    h1 = (dH + h0) % (2.0 * r) - h0
    h2 = dH % (2.0 * r)
    F = 0.0
    for n, h in ((n1, h1), (n2, h2)):
        if n > 0:
            f = f_I(h, r, tau, mu, eps)
            if f is None:
                return None, n1, n2
            F += n * f
    return F, n1, n2


P = {
    "Nz": 4,
    "mu": 0.0,
    "young": 1e8,
    "ks_ratio": 0.3,
    "damping": 0.3,
    "radius": 65e-6,
    "mass": 0.69e-9,
    "tau": 16e-12,
    "cohesion": 1e12,
    "dH_points": None,  # list of dH (m); default n_points evenly in dH_range
    "n_points": 24,
    "dH_range": None,  # [lo, hi] m; default [0.05 r, 3.3 r]
    "down_step": None,  # m; default 1e-4 r
    "move_steps": 40000,
    "down_steps": 4000,
    "relax_tol": 1e-4,
    "check_every": 50,
    "min_relax_steps": 200,
    "max_relax_steps": 400000,
    "avg_steps": 100,
    "dt_factor": 0.3,
    "do_yield": False,
    "reconnect_every": 1,
    "detection_factor": 1.001,
    "dynamic_frames": False,
}
P.update(read_params())

r = P["radius"]
d = 2.0 * r
tau = P["tau"]
mu = P["mu"]
Nz = int(P["Nz"])
DYN = bool(P["dynamic_frames"])
rho = P["mass"] / (4.0 / 3.0 * math.pi * r**3)
phi = math.atan(mu)


def cmat(label, mrl):
    return O.materials.append(
        CohFrictMat(
            young=P["young"],
            poisson=P["ks_ratio"],
            frictionAngle=phi,
            density=rho,
            isCohesive=True,
            momentRotationLaw=mrl,
            normalCohesion=P["cohesion"],
            shearCohesion=P["cohesion"],
            label=label,
        )
    )


mE, mO, mA = cmat("E", True), cmat("O", True), cmat("A", False)
faces = [(1, 0), (-1, 0), (0, 1), (0, -1)]
ring = [(i, j) for i in (-1, 0, 1) for j in (-1, 0, 1) if (i, j) != (0, 0)]
windows = [Nz - 2 * j for j in range(-(-(Nz - 1) // 2))]
E, Oids, actives, plane = [], [], [], []
index = {}
for i in (-1, 0, 1):
    for j in (-1, 0, 1):
        Oids.append(O.bodies.append(utils.sphere((i * d, j * d, 0), r, material=mO, fixed=True)))
        E.append(
            O.bodies.append(utils.sphere((i * d, j * d, (Nz + 1) * d), r, material=mE, fixed=True))
        )
        plane.append(E[-1])
center = {}
for z in range(1, Nz + 1):
    b = O.bodies.append(utils.sphere((0, 0, z * d), r, material=mE, fixed=not DYN))
    E.append(b)
    center[b] = z
    index[b] = Nz + 1 - z
    for i, j in ring:
        if (i, j) in faces and z in windows:
            a = O.bodies.append(utils.sphere((i * d, j * d, z * d), r, material=mA))
            actives.append(a)
            O.forces.setPermT(a, Vector3(-j * tau, i * tau, 0))  # tau * (z x n)
        else:
            Oids.append(
                O.bodies.append(utils.sphere((i * d, j * d, z * d), r, material=mO, fixed=not DYN))
            )
Eset, Oset, Aset = set(E), set(Oids), set(actives)
DRIVEN = plane if DYN else E  # kinematic bodies moved by dH
ref = {b: Vector3(O.bodies[b].state.pos) for b in DRIVEN}


def should_cohere(i1, i2):
    """Fixed-fixed pairs of one frame: strong bonds (material pair rule, no indices)."""
    return (i1 in Eset and i2 in Eset) or (i1 in Oset and i2 in Oset)


def reconnect():
    """Index rule of Sec. 3.3 for every active module (centre line coheres with actives)."""
    for a in actives:
        inter = O.interactions.withBody(a)
        if not inter:
            continue
        others = [(i, i.id2 if i.id1 == a else i.id1) for i in inter]
        top = max(index.get(o, 0) for _, o in others)
        for i, o in others:
            set_bond(i, o in center and index[o] == top)


fac = P["detection_factor"]
ig2 = Ig2_Sphere_Sphere_ScGeom6D(interactionDetectionFactor=fac)
bo1 = Bo1_Sphere_Aabb(aabbEnlargeFactor=fac)
ip2 = Ip2_CohFrictMat_CohFrictMat_CohFrictPhys(setCohesionNow=True, setCohesionOnNewContacts=False)
lift = TranslationEngine(ids=DRIVEN, translationAxis=(0, 0, 1), velocity=0.0)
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
for i in O.interactions:
    if i.isReal and not should_cohere(i.id1, i.id2) and not ((i.id1 in Aset) or (i.id2 in Aset)):
        i.phys.cohesionBroken = True
        i.phys.normalAdhesion = 0.0
        i.phys.shearAdhesion = 0.0
reconnect()
n_strong = sum(1 for i in O.interactions if i.isReal and not i.phys.cohesionBroken)
weak0 = sorted(
    [
        [a, o]
        for a in actives
        for i in O.interactions.withBody(a)
        for o in [i.id2 if i.id1 == a else i.id1]
        if not i.phys.cohesionBroken
    ]
)
REC = int(P["reconnect_every"])


def step():
    O.step()
    if O.iter % REC == 0:
        reconnect()


def relax():
    n = 0
    ce = int(P["check_every"])
    while n < P["min_relax_steps"] or utils.unbalancedForce() > P["relax_tol"]:
        for _ in range(ce):
            step()
        n += ce
        if n >= P["max_relax_steps"]:
            return -n
    return n


def frame_fz(ids):
    return sum(O.forces.f(b)[2] for b in ids)


def average_force():
    sE = sO = 0.0
    for _ in range(int(P["avg_steps"])):
        step()
        sE += frame_fz(E)
        sO += frame_fz(Oids)
    n = int(P["avg_steps"])
    return sE / n, sO / n


def current_dH():
    b = DRIVEN[-1]
    return O.bodies[b].state.pos[2] - ref[b][2]


def move_to(dH, steps):
    dz = dH - current_dH()
    T = steps * O.dt
    vmax = 2.0 * dz / T
    for j in range(steps):
        lift.velocity = vmax * math.sin(math.pi * (j + 0.5) * O.dt / T) ** 2
        step()
    lift.velocity = 0.0
    for b in DRIVEN:
        O.bodies[b].state.vel = Vector3(0, 0, 0)
        O.bodies[b].state.pos = ref[b] + Vector3(0, 0, dH)


if P["dH_points"] is not None:
    dHs = [float(x) for x in P["dH_points"]]
else:
    lo, hi = P["dH_range"] if P["dH_range"] is not None else (0.05 * r, 3.3 * r)
    n = int(P["n_points"])
    dHs = [lo + (hi - lo) * i / max(1, n - 1) for i in range(n)]
down = P["down_step"] if P["down_step"] is not None else 1e-4 * r


def rel(x, ref_):
    return None if (x is None or ref_ is None or ref_ == 0.0) else (x - ref_) / ref_


initial_relax = relax()
points = []
t_all = time.perf_counter()
for dH in dHs:
    t0 = time.perf_counter()
    it0 = O.iter
    move_to(dH, int(P["move_steps"]))
    nr = relax()
    fE, fO = average_force()
    an, n1, n2 = square_force(current_dH(), r, tau, Nz, mu, 1.0)
    weak = sum(1 for a in actives for i in O.interactions.withBody(a) if not i.phys.cohesionBroken)
    pt = {
        "dH_m": current_dH(),
        "dH_over_2r": current_dH() / d,
        "lifting_N": fE,
        "force_on_O_N": fO,
        "analytic_lifting_N": an,
        "n1": n1,
        "n2": n2,
        "rel_dev_lifting": rel(fE, an),
        "relax_steps_lifting": nr,
        "weak_bonds": weak,
        "wall_s_lifting": time.perf_counter() - t0,
    }
    if P["do_yield"]:
        t1 = time.perf_counter()
        move_to(dH - down, int(P["down_steps"]))
        ny = relax()
        yE, _ = average_force()
        ay, _, _ = square_force(current_dH(), r, tau, Nz, mu, -1.0)
        pt.update(
            {
                "dH_yield_m": current_dH(),
                "yield_N": yE,
                "analytic_yield_N": ay,
                "rel_dev_yield": rel(yE, ay),
                "relax_steps_yield": ny,
                "wall_s_yield": time.perf_counter() - t1,
            }
        )
    pt["wall_s"] = time.perf_counter() - t0
    pt["steps"] = O.iter - it0
    points.append(pt)
wall = time.perf_counter() - t_all
devs = [abs(p["rel_dev_lifting"]) for p in points if p["rel_dev_lifting"] is not None]
write_result(
    {
        "points": points,
        "n_points": len(points),
        "n_bodies": len(O.bodies),
        "n_active": len(actives),
        "windows_z": windows,
        "n_bonds_initial": n_strong,
        "weak_bonds_initial": weak0,
        "max_abs_rel_dev_lifting": max(devs) if devs else None,
        "wall_s": wall,
        "wall_s_per_point": wall / max(1, len(points)),
        "steps_total": O.iter,
        "initial_relax_steps": initial_relax,
        "dt_s": O.dt,
        "yade_version": version,
        "params": P,
    }
)
