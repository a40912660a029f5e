# ruff: noqa: F821  (Yade globals: O, utils, Vector3, CohFrictMat, engines, version)
# Yade reference: force-elongation points of a one-column pump actuator with Nz
# counter-rotating active modules (paper Sec. 2.3.2, Fig. 6, Appendix A.2 / Fig. 22-23,
# force program of Sec. 4.1 / Fig. 7), compared with Eqs. (6)-(7), (25)-(32).
#
# Run:  CATOMENV_YADE_PARAMS=p.json CATOMENV_YADE_OUT=o.json yade -j1 -n -x pump_column.py
# System Python inside Yade 2023.02a, no catomenv (read_params / write_result: _shared.py).
# SI units, z vertical.
#
# Scene (k = sqrt(3)/2, see docs/yade-reference.md):
#   walls: left wall L at x = 0, right wall R at x = 4kr = 2 sqrt(3) r; each wall level j
#     (z = 2r j) is a pair of modules at y = +-r. Non-dynamic; pairs within one wall are
#     strong bonds. Wall module index = its level j (>= 1).
#   column: Nz active modules in the plane y = 0, A_Nz (top) attached to L, alternating
#     downwards (A_i at planar distance 2kr = sqrt(3) r from its wall pair, i.e. touching
#     both modules of the pair, Fig. 6). Initial positions from Eqs. (27)-(29) at h = 0.
#     Torque tau * (n x z) (n: unit vector from the wall to the module), so each module
#     rolls UP its own wall (counter-rotating neighbours, M-III). Active modules attached
#     to L cohere only with L, those attached to R only with R (materials AC, BD of
#     Sec. 3.3); index rule of Sec. 3.3 applied in Python every `reconnect_every` steps:
#     an active module coheres with a wall neighbour only if it has the highest index
#     among all its current neighbours (active modules and the device have index 0).
#   device: a non-dynamic box (half extents 0.6r x 0.3r x 3r) centred in the gap whose
#     bottom face touches the top of A_Nz; frictional (tan phi = mu), non-cohesive,
#     moved up by TranslationEngine. Force = vertical force on the box.
#   All materials: E = young, poisson (= ks/kn) = ks_ratio, frictionAngle = atan(mu),
#   density from m = 0.69 ug; Cundall damping; dt = dt_factor * PWaveTimeStep().
# Force program per point dH_i: the device moves up to dH_i (v = v_max sin^2(pi t/T) over
# `move_steps` steps), stops, relaxes until unbalancedForce < relax_tol, and its vertical
# force is averaged over `avg_steps` steps (lifting force). Optionally (do_yield) it then
# moves down by `down_step`, relaxes and is measured again (yield force).
import math
import os
import sys
import time

from yade import utils  # noqa: F401  (also a global in yade -x)

sys.path.insert(0, os.path.dirname(os.path.abspath(sys.argv[0])))
from _shared import read_params, set_bond, write_result  # noqa: E402

K = math.sqrt(3.0) / 2.0


def mapdown(s, c, w, k=K):
    """Eq. (27): (s_i, c_i, w_i) -> (s_{i-1}, c_{i-1}), lengths in units of 2kr."""
    x1 = 2.0 - c
    x2 = w + s
    x = math.sqrt(x1 * x1 + x2 * x2)
    a = (x * x + 1.0 - 1.0 / (k * k)) / (2.0 * x)
    b = math.sqrt(max(0.0, 1.0 - a * a))
    return (a * x2 - b * x1) / x, (a * x1 + b * x2) / x


def s_min(k=K):
    """Eq. (28) threshold: -s_{i-1} from Eq. (27) with w = 0, s_i = 1/2k."""
    s = 1.0 / (2.0 * k)
    return -mapdown(s, math.sqrt(1.0 - s * s), 0.0, k)[0]


def column_angles(h, r, n, k=K):
    """Eqs. (27)-(29) top-down: lists (index 0 = A_1) of s, c, w, sin/cos beta."""
    s = [0.0] * n
    c = [0.0] * n
    w = [0.0] * n
    sb = [0.0] * n
    cb = [0.0] * n
    s[-1] = h / (2.0 * k * r)
    c[-1] = math.sqrt(1.0 - s[-1] ** 2)
    sb[-1], cb[-1] = 1.0, 0.0  # beta_n = pi/2 against the wall
    sm = s_min(k)
    for i in range(n - 1, 0, -1):
        w[i] = 1.0 / k if s[i] < sm else 0.0
        s[i - 1], c[i - 1] = mapdown(s[i], c[i], w[i], k)
        sb[i - 1] = k * (w[i] + s[i] - s[i - 1])
        cb[i - 1] = k * (2.0 - c[i] - c[i - 1])
    return s, c, w, sb, cb


def f_III(h, r, tau, n, mu, direction, k=K):
    """Eqs. (25)-(26), (30)-(32): force of the column on the wall (N); None if wedged.

    N_i = (tau/r + N_{i-1} (k s''_i + e_{i-1} mu (k c''_i + 1))) / (k s'_i + e_i mu (k c'_i + 1)),
    N_0 = 0, e_i = direction * sign(v_i) with v_i of Eq. (32) (v_i <= 0 counts as -1) for
    i < n and e_n = direction. direction = +1 lifting, -1 yield.
    """
    s, c, w, sb, cb = column_angles(h, r, n, k)
    sp = [sb[i] * c[i] - cb[i] * s[i] for i in range(n)]
    cp = [cb[i] * c[i] + sb[i] * s[i] for i in range(n)]
    spp = [0.0] + [sb[i - 1] * c[i] + cb[i - 1] * s[i] for i in range(1, n)]
    cpp = [0.0] + [cb[i - 1] * c[i] - sb[i - 1] * s[i] for i in range(1, n)]
    e = [direction] * n
    for i in range(n - 1):
        sin_sum = s[i] * c[i + 1] + c[i] * s[i + 1]
        vbar = 2.0 * (spp[i + 1] - sp[i] + k * sin_sum) / spp[i + 1]
        e[i] = direction if vbar > 0.0 else -direction
    N = 0.0
    for i in range(n):
        num = tau / r
        if i > 0:
            num += N * (k * spp[i] + e[i - 1] * mu * (k * cpp[i] + 1.0))
        den = k * sp[i] + e[i] * mu * (k * cp[i] + 1.0)
        if den <= 0.0:
            return None
        N = num / den
        if N <= 0.0:
            return None
    return N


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
    "dH_points": None,
    "n_points": 14,
    "dH_range": None,  # default [0.05 r, 1.9 r]
    "down_step": None,  # default 1e-4 r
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
}
P.update(read_params())

r = P["radius"]
d = 2.0 * r
tau = P["tau"]
mu = P["mu"]
n = int(P["Nz"])
rho = P["mass"] / (4.0 / 3.0 * math.pi * r**3)
phi = math.atan(mu)
kr2 = 2.0 * K * r  # planar module-wall distance


def cmat(label, cohesive, mrl):
    return O.materials.append(
        CohFrictMat(
            young=P["young"],
            poisson=P["ks_ratio"],
            frictionAngle=phi,
            density=rho,
            isCohesive=cohesive,
            momentRotationLaw=mrl,
            normalCohesion=P["cohesion"],
            shearCohesion=P["cohesion"],
            label=label,
        )
    )


mL, mR = cmat("L", True, True), cmat("R", True, True)
mAL, mAR = cmat("AL", True, False), cmat("AR", True, False)
mD = cmat("D", False, False)

# Column geometry at h = 0 (Eqs. 27-29): wall side and level of each module, top-down.
s, c, w, _, _ = column_angles(0.0, r, n)
side = [None] * n  # 0 = left wall, 1 = right wall
lev = [0] * n
side[-1] = 0
lev[-1] = 0
for i in range(n - 1, 0, -1):
    side[i - 1] = 1 - side[i]
    lev[i - 1] = lev[i] - (1 if w[i] > 0 else 0)
shift = 2 - min(lev)  # lowest used level becomes 2, so a level 1 exists below it
lev = [v + shift for v in lev]
top_level = max(lev) + 3
wall_x = (0.0, 4.0 * K * r)
wall_ids = ({}, {})  # side -> {body id: level}
index = {}
for sd, mat in ((0, mL), (1, mR)):
    for j in range(1, top_level + 1):
        for y in (-r, r):
            b = O.bodies.append(utils.sphere((wall_x[sd], y, j * d), r, material=mat, fixed=True))
            wall_ids[sd][b] = j
            index[b] = j
actives = []
side_of = {}
for i in range(n):
    sd = side[i]
    x = wall_x[sd] + (kr2 * c[i] if sd == 0 else -kr2 * c[i])
    z = lev[i] * d + kr2 * s[i]
    a = O.bodies.append(utils.sphere((x, 0, z), r, material=(mAL if sd == 0 else mAR)))
    actives.append(a)
    side_of[a] = sd
    nx = 1.0 if sd == 0 else -1.0
    O.forces.setPermT(a, Vector3(0, -nx * tau, 0))  # tau * (n x z), n = (nx, 0, 0)
top = O.bodies[actives[-1]].state.pos
hz = 3.0 * r
dev = O.bodies.append(
    utils.box((2.0 * K * r, 0, top[2] + r + hz), (0.6 * r, 0.3 * r, hz), material=mD, fixed=True)
)
ref_dev = Vector3(O.bodies[dev].state.pos)
Lset, Rset = set(wall_ids[0]), set(wall_ids[1])


def reconnect():
    """Index rule of Sec. 3.3: cohere only with own-wall neighbours of the highest index."""
    for a in actives:
        inter = O.interactions.withBody(a)
        if not inter:
            continue
        others = [(i, i.id2 if i.id1 == a else i.id1) for i in inter]
        topi = max(index.get(o, 0) for _, o in others)
        own = wall_ids[side_of[a]]
        for i, o in others:
            set_bond(i, o in own and index[o] == topi)


fac = P["detection_factor"]
ig2 = Ig2_Sphere_Sphere_ScGeom6D(interactionDetectionFactor=fac)
ig2b = Ig2_Box_Sphere_ScGeom6D(interactionDetectionFactor=fac)
bo1 = Bo1_Sphere_Aabb(aabbEnlargeFactor=fac)
ip2 = Ip2_CohFrictMat_CohFrictMat_CohFrictPhys(setCohesionNow=True, setCohesionOnNewContacts=False)
lift = TranslationEngine(ids=[dev], translationAxis=(0, 0, 1), velocity=0.0)
O.engines = [
    ForceResetter(),
    InsertionSortCollider([bo1, Bo1_Box_Aabb()]),
    InteractionLoop([ig2, ig2b], [ip2], [Law2_ScGeom6D_CohFrictPhys_CohesionMoment()]),
    lift,
    NewtonIntegrator(damping=P["damping"]),
]
O.dt = P["dt_factor"] * utils.PWaveTimeStep()
O.step()
ig2.interactionDetectionFactor = 1.0
ig2b.interactionDetectionFactor = 1.0
bo1.aabbEnlargeFactor = 1.0
Aset = set(actives)
for i in O.interactions:
    if not i.isReal or i.id1 in Aset or i.id2 in Aset:
        continue
    same = (i.id1 in Lset and i.id2 in Lset) or (i.id1 in Rset and i.id2 in Rset)
    if not same and not i.phys.cohesionBroken:
        i.phys.cohesionBroken = True
        i.phys.normalAdhesion = 0.0
        i.phys.shearAdhesion = 0.0
reconnect()
weak0 = sorted(
    [a, o]
    for a in actives
    for i in O.interactions.withBody(a)
    for o in [i.id2 if i.id1 == a else i.id1]
    if not i.phys.cohesionBroken
)
REC = int(P["reconnect_every"])


def step():
    O.step()
    if O.iter % REC == 0:
        reconnect()


def relax():
    m = 0
    ce = int(P["check_every"])
    while m < P["min_relax_steps"] or utils.unbalancedForce() > P["relax_tol"]:
        for _ in range(ce):
            step()
        m += ce
        if m >= P["max_relax_steps"]:
            return -m
    return m


def average_force():
    tot = 0.0
    for _ in range(int(P["avg_steps"])):
        step()
        tot += O.forces.f(dev)[2]
    return tot / int(P["avg_steps"])


def current_dH():
    return O.bodies[dev].state.pos[2] - ref_dev[2]


def move_to(dH, steps):
    dz = dH - current_dH()
    T = steps * O.dt
    vmax = 2.0 * dz / T
    for j in range(steps):
        lift.velocity = vmax * math.sin(math.pi * (j + 0.5) * O.dt / T) ** 2
        step()
    lift.velocity = 0.0
    O.bodies[dev].state.vel = Vector3(0, 0, 0)
    O.bodies[dev].state.pos = ref_dev + Vector3(0, 0, dH)


def pump_h(dH):
    """Eq. (7): local displacement of the top module, in [-r, r)."""
    return (dH + r) % (2.0 * r) - r


def rel(x, ref_):
    return None if (x is None or ref_ is None or ref_ == 0.0) else (x - ref_) / ref_


if P["dH_points"] is not None:
    dHs = [float(x) for x in P["dH_points"]]
else:
    lo, hi = P["dH_range"] if P["dH_range"] is not None else (0.05 * r, 1.9 * r)
    npt = int(P["n_points"])
    dHs = [lo + (hi - lo) * i / max(1, npt - 1) for i in range(npt)]
down = P["down_step"] if P["down_step"] is not None else 1e-4 * r

initial_relax = relax()
points = []
t_all = time.perf_counter()
for dH in dHs:
    t0 = time.perf_counter()
    it0 = O.iter
    move_to(dH, int(P["move_steps"]))
    nr = relax()
    f = average_force()
    h = pump_h(current_dH())
    an = f_III(h, r, tau, n, mu, 1)
    weak = sum(1 for a in actives for i in O.interactions.withBody(a) if not i.phys.cohesionBroken)
    pt = {
        "dH_m": current_dH(),
        "dH_over_2r": current_dH() / d,
        "h_m": h,
        "lifting_N": f,
        "analytic_lifting_N": an,
        "rel_dev_lifting": rel(f, an),
        "relax_steps_lifting": nr,
        "weak_bonds": weak,
        "active_z_over_r": [O.bodies[a].state.pos[2] / r for a in actives],
        "wall_s_lifting": time.perf_counter() - t0,
    }
    if P["do_yield"]:
        t1 = time.perf_counter()
        move_to(dH - down, int(P["down_steps"]))
        ny = relax()
        fy = average_force()
        pt.update(
            {
                "dH_yield_m": current_dH(),
                "h_yield_m": pump_h(current_dH()),
                "yield_N": fy,
                "analytic_yield_N": f_III(pump_h(current_dH()), r, tau, n, mu, -1),
                "relax_steps_yield": ny,
                "wall_s_yield": time.perf_counter() - t1,
            }
        )
        pt["rel_dev_yield"] = rel(fy, pt["analytic_yield_N"])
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
        "sides": side,
        "levels": lev,
        "initial_positions_over_r": [
            [float(v) / r for v in O.bodies[a].state.refPos] for a in actives
        ],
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
