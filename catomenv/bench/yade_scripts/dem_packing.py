# ruff: noqa: F821  (Yade globals: O, utils, Vector3, CohFrictMat, engines, version)
# Yade reference: throughput of a strongly bonded simple-cubic packing of catoms.
#
# Run:  CATOMENV_YADE_PARAMS=p.json CATOMENV_YADE_OUT=o.json yade -j1 -n -x dem_packing.py
# (or `yade -j1 -n -x dem_packing.py p.json o.json`). System Python inside
# Yade 2023.02a, no catomenv (read_params / write_result: _shared.py). SI units.
#
# Scene (docs/yade-reference.md): nx*ny*nz spheres, r = 65 um, on a simple-cubic lattice of
# spacing 2r, body id = ix + nx*(iy + ny*iz), centre (2r ix, 2r iy, 2r iz). CohFrictMat with
# E = young, poisson (= ks/kn) = ks_ratio, frictionAngle 0, density from m = 0.69 ug,
# momentRotationLaw=True, isCohesive, normalCohesion = shearCohesion = 1e12 Pa: every touching
# pair is a strong bond ((nx-1)ny nz + nx(ny-1)nz + nx ny(nz-1) bonds). The iz = 0 layer has all
# six DOFs blocked (blockedDOFs='xyzXYZ', still dynamic so its bonds are kept). Every body whose
# id % torque_every == 0 gets the permanent torque (0, 0, tau). Cundall damping `damping`.
# dt = dt_factor * PWaveTimeStep(). Only the `steps` steps after `warmup` steps are timed.
import math
import os
import sys
import time

from yade import utils  # noqa: F401  (also a global in yade -x)

sys.path.insert(0, os.path.dirname(os.path.abspath(sys.argv[0])))
from _shared import read_params, write_result  # noqa: E402

P = {
    "nx": 13,
    "ny": 13,
    "nz": 10,
    "radius": 65e-6,
    "mass": 0.69e-9,
    "young": 1e8,
    "ks_ratio": 0.3,
    "cohesion": 1e12,
    "tau": 16e-12,
    "torque_every": 7,
    "damping": 0.3,
    "dt_factor": 0.3,
    "steps": 2000,
    "warmup": 50,
    "detection_factor": 1.001,
}
P.update(read_params())

r = P["radius"]
density = P["mass"] / (4.0 / 3.0 * math.pi * r**3)
mat = O.materials.append(
    CohFrictMat(
        young=P["young"],
        poisson=P["ks_ratio"],
        frictionAngle=0.0,
        density=density,
        isCohesive=True,
        momentRotationLaw=True,
        normalCohesion=P["cohesion"],
        shearCohesion=P["cohesion"],
        label="catom",
    )
)

nx, ny, nz = int(P["nx"]), int(P["ny"]), int(P["nz"])
for iz in range(nz):
    for iy in range(ny):
        for ix in range(nx):
            b = utils.sphere((2 * r * ix, 2 * r * iy, 2 * r * iz), r, material=mat)
            if iz == 0:
                b.state.blockedDOFs = "xyzXYZ"
            O.bodies.append(b)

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
dt_pwave = utils.PWaveTimeStep()
O.dt = P["dt_factor"] * dt_pwave

torqued = [b.id for b in O.bodies if b.id % int(P["torque_every"]) == 0]
for i in torqued:
    O.forces.setPermT(i, Vector3(0, 0, P["tau"]))

O.step()  # creates the contacts and makes them cohesive (setCohesionNow, one iteration)
ig2.interactionDetectionFactor = 1.0
bo1.aabbEnlargeFactor = 1.0
n_bonds = sum(1 for i in O.interactions if i.isReal and not i.phys.cohesionBroken)
for _ in range(int(P["warmup"])):
    O.step()

# O.step() in a loop, not O.run(steps, True): the latter polls for completion with ~40 ms
# latency; the Python loop overhead is ~1 us per step, negligible here.
steps = int(P["steps"])
t0 = time.perf_counter()
for _ in range(steps):
    O.step()
wall = time.perf_counter() - t0

n_contacts = sum(1 for i in O.interactions if i.isReal)
n_coh = sum(1 for i in O.interactions if i.isReal and not i.phys.cohesionBroken)
maxdisp = max((b.state.pos - b.state.refPos).norm() for b in O.bodies)
write_result(
    {
        "steps_per_s": steps / wall,
        "contact_updates_per_s": steps * n_contacts / wall,
        "n_bodies": len(O.bodies),
        "n_contacts": n_contacts,
        "n_bonds_initial": n_bonds,
        "n_bonds_final": n_coh,
        "n_torqued": len(torqued),
        "wall_s": wall,
        "steps": steps,
        "dt_s": O.dt,
        "pwave_dt_s": dt_pwave,
        "max_displacement_m": maxdisp,
        "threads": O.numThreads,
        "yade_version": version,
        "params": P,
    }
)
