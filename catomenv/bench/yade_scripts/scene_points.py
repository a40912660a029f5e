# ruff: noqa: F821  (Yade globals: O, utils, Vector3, CohFrictMat, engines, version)
# Yade reference on ANY catomenv scene: the bodies, materials, bonds, indexes, torques and
# kinematic walls come from the params JSON (catomenv.bench._yade.scene_points exports a
# catomenv Scene), so both codes run the same scene by construction. Force program of
# Sec. 4.1 / Fig. 7 per point dH_i: the kinematic upper-wall bodies move to dH_i with
# v = v_max sin^2(pi t/T) over `move_steps` steps, stop, relax until unbalancedForce <
# relax_tol, and the vertical force on them is averaged over `avg_steps` steps.
#
# Run:  CATOMENV_YADE_PARAMS=p.json CATOMENV_YADE_OUT=o.json yade -j1 -n -x scene_points.py
# System Python inside Yade 2023.02a, no catomenv. SI units, z vertical.
#
# Scene keys (one entry per body unless said otherwise): pos (n x 3, m), radius (m),
# mass (kg), young (Pa), ks_ratio, friction (mu), role (0 fixed, 1 active), material,
# index, dynamic (bool), blocked (bit mask x y z X Y Z = 1 2 4 8 16 32), torque (n x 3,
# N m, permanent), bond (M x M: 0 none, 1 weak, 2 strong), upper (ids of the kinematic
# bodies of the measured wall).
# Scene construction and bond rules: _shared.CatomenvScene.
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
import math
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(sys.argv[0])))
import _shared  # noqa: E402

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
P.update(_shared.read_params())
SC = _shared.CatomenvScene(P["scene"], P["cohesion"])
dyn, upper, actives = SC.dyn, SC.upper, SC.actives
reconnect = SC.reconnect
ig2, bo1, lift = SC.engines(P["damping"], P["detection_factor"])
O.dt = P["dt_factor"] * utils.PWaveTimeStep()
SC.first_step(ig2, bo1)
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


wall_fz = SC.wall_fz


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
    weak = SC.weak_bonds()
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
_shared.write_result(
    {
        "points": points,
        "n_bodies": len(O.bodies),
        "n_active": len(actives),
        "wall_s": wall,
        "wall_s_per_point": wall / max(1, len(points)),
        "steps_total": O.iter,
        "initial_relax_steps": initial_relax,
        "dt_s": O.dt,
        "yade_version": _shared.yade_version(),
        "params": {k: v for k, v in P.items() if k != "scene"},
    }
)
