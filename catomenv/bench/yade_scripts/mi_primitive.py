# ruff: noqa: F821  (Yade globals: O, utils, Vector3, CohFrictMat, engines, version)
# Yade reference: quasi-static lifting and yield force of the M-I actuation primitive
# (paper Appendix A.1, Fig. 21; force program of Sec. 4.1 / Fig. 7), compared with Eq. (16).
#
# Run:  CATOMENV_YADE_PARAMS=p.json CATOMENV_YADE_OUT=o.json yade -j1 -n -x mi_primitive.py
# (or `yade -j1 -n -x mi_primitive.py p.json o.json`). System Python inside
# Yade 2023.02a, no catomenv (read_params / write_result: _shared.py). SI units.
#
# Scene (plane z = 0, k = 1; docs/yade-reference.md):
#   B  fixed column: B0 at (0, 0), B_-j at (0, -2 r j), j = 1..n_below; non-dynamic,
#      CohFrictMat "B" (isCohesive, momentRotationLaw=True): B-B pairs are strong bonds.
#   A  active module at 2r (cos a, sin a), dynamic, CohFrictMat "A" (isCohesive,
#      momentRotationLaw=False): the A-B0 contact is the only weak bond (normal + shear
#      cohesion 1e12 Pa * r^2, free rolling/twisting). Permanent torque (0, 0, tau).
#   C  module of the second frame at (2r, 2r + h), non-dynamic, CohFrictMat "C"
#      (isCohesive=False): A-C is a frictional contact, mu = tan(frictionAngle).
#   All materials: E = young, poisson (= ks/kn) = ks_ratio, frictionAngle = atan(mu),
#   density from m = 0.69 ug. Cundall damping `damping`, dt = dt_factor * PWaveTimeStep().
#   h is the vertical displacement of C (Fig. 21); A touches B0 and C.
# Force program per point (Fig. 7, dashed): C moves up to h_i over `move_steps` steps with
# the velocity profile v(t) = v_max sin^2(pi t/T) (zero velocity and acceleration at both
# ends, so that A follows C without impact and comes to rest on the sliding branch), stops,
# relaxes until utils.unbalancedForce() < relax_tol, then the vertical force on C
# (O.forces.f(C)[1], i.e. the force A exerts on C) is averaged over `avg_steps` steps:
# lifting force. Then C moves down by `down_step` (same profile, `down_steps` steps),
# relaxes, averages: yield force at h_i - down_step. The next point starts from there.
import math
import os
import sys
import time

from yade import utils  # noqa: F401  (also a global in yade -x)

sys.path.insert(0, os.path.dirname(os.path.abspath(sys.argv[0])))
from _shared import read_params, write_result  # noqa: E402


def f_I(h, r, tau, mu, eps, k=1.0):
    """Eq. (16) with Eqs. (17)-(18): vertical force of A on C (N); None if wedged (Eq. 19/20)."""
    xi = (2.0 * r + h) / (2.0 * k * r)
    x = math.sqrt(1.0 + xi * xi)
    a = (x * x + 1.0 - 1.0 / (k * k)) / (2.0 * x)
    b = math.sqrt(max(0.0, 1.0 - a * a))
    ca = a / x + b * xi / x
    sa = a * xi / x - b / x
    cb = k * (1.0 - ca)
    sb = k * (xi - sa)
    s_ba = sb * ca - cb * sa  # sin(beta - alpha)
    c_ba = cb * ca + sb * sa  # cos(beta - alpha)
    num = tau * (sb + eps * mu * cb) / r
    den = eps * mu * (1.0 + k * c_ba) + k * s_ba
    if num <= 0.0 or den <= 0.0:
        return None
    return num / den


def h_of_alpha(alpha, r, k=1.0):
    """h (m) at which A, touching B0 at angle alpha (rad), touches C (Eqs. 17-18 inverted)."""
    xi = math.sin(alpha) + math.sqrt(1.0 / (k * k) - (1.0 - math.cos(alpha)) ** 2)
    return 2.0 * k * r * xi - 2.0 * r


def alpha_of_h(h, r, k=1.0):
    """alpha (rad) from Eq. (17)."""
    xi = (2.0 * r + h) / (2.0 * k * r)
    x = math.sqrt(1.0 + xi * xi)
    a = (x * x + 1.0 - 1.0 / (k * k)) / (2.0 * x)
    b = math.sqrt(max(0.0, 1.0 - a * a))
    return math.atan2(a * xi / x - b / x, a / x + b * xi / x)


P = {
    "mu": 0.2,
    "young": 1e8,
    "ks_ratio": 0.3,
    "damping": 0.3,
    "radius": 65e-6,
    "mass": 0.69e-9,
    "tau": 16e-12,
    "cohesion": 1e12,
    "n_points": 12,
    "h_range": None,  # [h_lo, h_hi] in m; default from alpha_range
    "alpha_range_deg": [-25.0, 50.0],
    "down_step": None,  # m; default 1e-4 r
    "start_offset": None,  # m below h_lo where C starts; default 1e-2 r
    "move_steps": 40000,
    "down_steps": 4000,
    "relax_tol": 1e-4,
    "check_every": 50,
    "min_relax_steps": 200,
    "max_relax_steps": 400000,
    "avg_steps": 100,
    "dt_factor": 0.3,
    "n_below": 2,
    "do_yield": True,
    "detection_factor": 1.001,
}
P.update(read_params())

r = P["radius"]
tau = P["tau"]
mu = P["mu"]
rho = P["mass"] / (4.0 / 3.0 * math.pi * r**3)
phi = math.atan(mu)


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


mA, mB, mC = cmat("A", True, False), cmat("B", True, True), cmat("C", False, False)

if P["h_range"] is None:
    h_lo = h_of_alpha(math.radians(P["alpha_range_deg"][0]), r)
    h_hi = h_of_alpha(math.radians(P["alpha_range_deg"][1]), r)
else:
    h_lo, h_hi = P["h_range"]
n_points = int(P["n_points"])
hs = [h_lo + (h_hi - h_lo) * i / max(1, n_points - 1) for i in range(n_points)]
down = P["down_step"] if P["down_step"] is not None else 1e-4 * r
h_start = h_lo - (P["start_offset"] if P["start_offset"] is not None else 1e-2 * r)

a0 = alpha_of_h(h_start, r)
B = [O.bodies.append(utils.sphere((0, 0, 0), r, material=mB, fixed=True))]
for j in range(1, int(P["n_below"]) + 1):
    B.append(O.bodies.append(utils.sphere((0, -2 * r * j, 0), r, material=mB, fixed=True)))
A = O.bodies.append(utils.sphere((2 * r * math.cos(a0), 2 * r * math.sin(a0), 0), r, material=mA))
C = O.bodies.append(utils.sphere((2 * r, 2 * r + h_start, 0), r, material=mC, fixed=True))
O.forces.setPermT(A, Vector3(0, 0, tau))

fac = P["detection_factor"]
ig2 = Ig2_Sphere_Sphere_ScGeom6D(interactionDetectionFactor=fac)
bo1 = Bo1_Sphere_Aabb(aabbEnlargeFactor=fac)
ip2 = Ip2_CohFrictMat_CohFrictMat_CohFrictPhys(setCohesionNow=True, setCohesionOnNewContacts=False)
O.engines = [
    ForceResetter(),
    InsertionSortCollider([bo1]),
    InteractionLoop([ig2], [ip2], [Law2_ScGeom6D_CohFrictPhys_CohesionMoment()]),
    NewtonIntegrator(damping=P["damping"]),
]
O.dt = P["dt_factor"] * utils.PWaveTimeStep()
O.step()
ig2.interactionDetectionFactor = 1.0
bo1.aabbEnlargeFactor = 1.0
# Keep exactly one weak bond, A-B0 (a B_-1 contact at alpha = -30 deg would also have cohered).
for i in O.interactions:
    if A in (i.id1, i.id2) and B[0] not in (i.id1, i.id2) and i.isReal:
        i.phys.cohesionBroken = True
        i.phys.normalAdhesion = 0.0
        i.phys.shearAdhesion = 0.0
bonds = [
    [i.id1, i.id2, bool(i.phys.momentRotationLaw)]
    for i in O.interactions
    if i.isReal and not i.phys.cohesionBroken
]
if not O.interactions.has(A, B[0]) or O.interactions[A, B[0]].phys.cohesionBroken:
    raise RuntimeError("the weak A-B0 bond was not created")


def run_steps(n):
    """O.step() n times (synchronous; O.run(n, True) polls with ~40 ms latency)."""
    for _ in range(n):
        O.step()


def relax():
    """Step until utils.unbalancedForce() < relax_tol; return the steps (negative: cap hit)."""
    n = 0
    ce = int(P["check_every"])
    while n < P["min_relax_steps"] or utils.unbalancedForce() > P["relax_tol"]:
        run_steps(ce)
        n += ce
        if n >= P["max_relax_steps"]:
            return -n
    return n


def average_fy():
    """Mean vertical force on C (N) over avg_steps steps (the force A exerts on C)."""
    s = 0.0
    for _ in range(int(P["avg_steps"])):
        O.step()
        s += O.forces.f(C)[1]
    return s / int(P["avg_steps"])


def move_to(h_target, steps):
    """Move C vertically to h_target in `steps` steps with v(t) = v_max sin^2(pi t / T)
    (zero velocity and acceleration at both ends), then stop it exactly there."""
    st = O.bodies[C].state
    dy = 2 * r + h_target - st.pos[1]
    T = steps * O.dt
    vmax = 2.0 * dy / T
    for j in range(steps):
        t = (j + 0.5) * O.dt
        st.vel = Vector3(0, vmax * math.sin(math.pi * t / T) ** 2, 0)
        O.step()
    st.vel = Vector3(0, 0, 0)
    st.pos = Vector3(2 * r, 2 * r + h_target, 0)  # remove the O(dt^2) round-off


def rel(x, ref):
    return None if (x is None or ref is None) else (x - ref) / ref


ms = int(P["move_steps"])
initial_relax = relax()
points = []
t_all = time.perf_counter()
for hi in hs:
    t0 = time.perf_counter()
    it0 = O.iter
    move_to(hi, ms)
    n_lift = relax()
    lift = average_fy()
    hA = O.bodies[C].state.pos[1] - 2 * r
    pa = O.bodies[A].state.pos
    alpha_m = math.atan2(pa[1], pa[0])
    t_lift = time.perf_counter() - t0
    an_lift = f_I(hA, r, tau, mu, 1.0)
    pt = {
        "h_m": hA,
        "h_over_r": hA / r,
        "alpha_deg": math.degrees(alpha_m),
        "alpha_analytic_deg": math.degrees(alpha_of_h(hA, r)),
        "lifting_N": lift,
        "analytic_lifting_N": an_lift,
        "rel_dev_lifting": rel(lift, an_lift),
        "relax_steps_lifting": n_lift,
        "wall_s_lifting": t_lift,
    }
    if P["do_yield"]:
        t1 = time.perf_counter()
        move_to(hi - down, int(P["down_steps"]))
        n_y = relax()
        yld = average_fy()
        hy = O.bodies[C].state.pos[1] - 2 * r
        an_y = f_I(hy, r, tau, mu, -1.0)
        pt.update(
            {
                "h_yield_m": hy,
                "yield_N": yld,
                "analytic_yield_N": an_y,
                "wedged_analytic": an_y is None,
                "rel_dev_yield": rel(yld, an_y),
                "relax_steps_yield": n_y,
                "wall_s_yield": time.perf_counter() - t1,
            }
        )
    pt["wall_s"] = time.perf_counter() - t0
    pt["steps"] = O.iter - it0
    points.append(pt)
wall = time.perf_counter() - t_all

devs_l = [abs(p["rel_dev_lifting"]) for p in points if p["rel_dev_lifting"] is not None]
devs_y = [abs(p["rel_dev_yield"]) for p in points if p.get("rel_dev_yield") is not None]
write_result(
    {
        "points": points,
        "n_points": len(points),
        "max_abs_rel_dev_lifting": max(devs_l) if devs_l else None,
        "mean_abs_rel_dev_lifting": sum(devs_l) / len(devs_l) if devs_l else None,
        "max_abs_rel_dev_yield": max(devs_y) if devs_y else None,
        "mean_abs_rel_dev_yield": sum(devs_y) / len(devs_y) if devs_y else None,
        "wall_s": wall,
        "wall_s_per_point": wall / max(1, len(points)),
        "steps_total": O.iter,
        "initial_relax_steps": initial_relax,
        "bonds": bonds,
        "dt_s": O.dt,
        "down_step_m": down,
        "yade_version": version,
        "params": P,
    }
)
