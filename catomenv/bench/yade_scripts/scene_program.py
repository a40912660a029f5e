# ruff: noqa: F821  (Yade globals: O, utils, PyRunner)
# Yade reference of catomenv's *own* quasi-static program (the fixed program of
# catomenv.measure.quasistatic, QuasiStaticDriver.increment) on ANY catomenv scene, so that
# both codes take the same DEM steps for the same reason: same scene (bodies, materials,
# bonds, indexes, torques, measured wall: catomenv.bench._yade.scene_params), same dt (s),
# same increments dz (m, the plan of a catomenv run), same final approach and tolerances.
# Per increment dz (+ lifting, - yield), as QuasiStaticDriver.increment:
#   1. move the wall by dz - sign(dz) creep at `speed` (m/s; ceil(|.|/(speed dt)) steps at
#      constant velocity), stop;
#   2. relax until |dF| <= 10 force_rtol |F| between checks `check_every` steps apart and
#      then unbalancedForce < 10 unbalanced_tol (at most max_relax_steps);
#   3. final approach: the wall moves the last sign(dz) creep in creep_steps steps, v ~
#      sin^2(pi t/T) piecewise constant over chunks of creep_chunk steps ("smooth"; chunk
#      velocities normalised to add up to the creep exactly) or at constant speed
#      ("linear"), stop;
#   4. relax with force_rtol and unbalanced_tol;
#   5. average the wall force over average_steps steps (average_samples samples).
# Before the first increment the scene settles (step 2's relaxation), as run_program.
# What the program does NOT have here: catomenv's deactivation of modules past the end of
# their rolling line (Sec. 3.1.1; the bench compares only increments before the first one),
# the yield program's wedged test (an energy ratio; the force is reported) and the
# self-checking program's diagnostics and refinement (catomenv.measure.adaptive).
# The index rule (Sec. 3.3) runs in Python after each `reconnect_every`-th step, as in
# scene_points.py; its CPU time is reported apart (`reconnect_cpu_s`).
# Points stop early once the process CPU time exceeds `cpu_budget_s` (at least one point
# unless a point passes twice the budget: it is abandoned, `aborted_point`).
#
# Run:  CATOMENV_YADE_PARAMS=p.json CATOMENV_YADE_OUT=o.json yade -j1 -n -x scene_program.py
import math
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(sys.argv[0])))
import _shared  # noqa: E402

P = {
    "damping": 0.3,
    "cohesion": 1e12,
    "detection_factor": 1.001,
    "dt": None,  # s; None: 0.3 PWaveTimeStep
    "plan": [],  # [[kind, dz_m], ...], kind "lifting" | "yield"
    "speed": 0.05,
    "creep": 0.0,
    "creep_steps": 3000,
    "creep_profile": "smooth",
    "creep_chunk": 50,
    "unbalanced_tol": 1e-4,
    "force_rtol": 1e-4,
    "check_every": 100,
    "max_relax_steps": 200000,
    "average_steps": 100,
    "average_samples": 10,
    "reconnect_every": 1,
    "cpu_budget_s": 1e30,
}
P.update(_shared.read_params())
SC = _shared.CatomenvScene(P["scene"], P["cohesion"])
REC_CPU = [0.0]


def reconnect():
    t = time.process_time()
    SC.reconnect()
    REC_CPU[0] += time.process_time() - t


ig2, bo1, lift = SC.engines(P["damping"], P["detection_factor"])
O.dt = float(P["dt"]) if P["dt"] else 0.3 * utils.PWaveTimeStep()
SC.first_step(ig2, bo1)
DT = O.dt
CE = int(P["check_every"])
REC = int(P["reconnect_every"])
STATE = {"dH": 0.0}


def run(n):
    # O.step() runs the step in this thread; O.run(n, True) hands it to Yade's loop thread and
    # O.wait() polls it, which costs tens of ms of wall time per call at these short runs.
    # The index rule is called here, not from a PyRunner (which re-parses its command string
    # every step: ~2x the CPU time of a 7-body step)
    for _ in range(int(n)):
        O.step()
        if O.iter % REC == 0:
            reconnect()


def move(dz, n_steps=None):
    if dz == 0.0:
        return 0
    n = n_steps or max(1, int(math.ceil(abs(dz) / (P["speed"] * DT))))
    lift.velocity = dz / (n * DT)
    run(n)
    lift.velocity = 0.0
    STATE["dH"] += dz
    return n


def smooth_move(dz, n_steps):
    n = max(1, int(n_steps))
    ch = int(P["creep_chunk"])
    m = (n + ch - 1) // ch
    sizes = [ch] * m
    sizes[-1] = n - ch * (m - 1)
    mid, acc = [], 0
    for k in sizes:
        acc += k
        mid.append(acc - 0.5 * k)
    w = [math.sin(math.pi * x / n) ** 2 for x in mid]
    norm = sum(wi * k for wi, k in zip(w, sizes)) * DT
    for wi, k in zip(w, sizes):
        lift.velocity = dz * wi / norm
        run(k)
    lift.velocity = 0.0
    STATE["dH"] += dz
    return n


def creep_move(dz, n_steps):
    if P["creep_profile"] == "linear" or dz == 0.0:
        return move(dz, n_steps)
    return smooth_move(dz, n_steps)


class OverBudget(Exception):
    """The CPU time passed twice the budget inside a point: the run ends there."""


HARD = 2.0 * float(P["cpu_budget_s"])


def relax(tol, rtol):
    n, f_prev, ub = 0, None, math.inf
    while n < P["max_relax_steps"]:
        if time.process_time() > HARD:
            raise OverBudget
        run(CE)
        n += CE
        f = SC.wall_fz()
        if f_prev is not None and abs(f - f_prev) <= rtol * max(abs(f), 1e-300):
            ub = utils.unbalancedForce()
            if ub < tol:
                return n, True, ub
        f_prev = f
    return n, False, utils.unbalancedForce()


def average():
    k = max(1, min(int(P["average_samples"]), int(P["average_steps"])))
    per = max(1, int(P["average_steps"]) // k)
    total = 0.0
    for _ in range(k):
        run(per)
        total += SC.wall_fz()
    return total / k


def increment(dz):
    tol, rtol = P["unbalanced_tol"], P["force_rtol"]
    s = 1.0 if dz >= 0 else -1.0
    creep = min(P["creep"], abs(dz)) if dz != 0 else P["creep"]
    move(dz - s * creep if abs(dz) > creep else 0.0)
    relax(10.0 * tol, 10.0 * rtol)
    creep_move(s * creep, int(P["creep_steps"]))
    n, ok, ub = relax(tol, rtol)
    return average(), ok, ub


t_cpu0, t_wall0, it0 = time.process_time(), time.perf_counter(), O.iter
settle_steps, _, _ = relax(10.0 * P["unbalanced_tol"], 10.0 * P["force_rtol"])
settle = {"steps": O.iter - it0, "cpu_s": time.process_time() - t_cpu0,
          "wall_s": time.perf_counter() - t_wall0, "reconnect_cpu_s": REC_CPU[0]}  # fmt: skip
points = []
aborted = None
for kind, dz in P["plan"]:
    c0, w0, i0, r0 = time.process_time(), time.perf_counter(), O.iter, REC_CPU[0]
    try:
        f, ok, ub = increment(float(dz))
    except OverBudget:
        aborted = {"kind": kind, "steps": O.iter - i0, "cpu_s": time.process_time() - c0}
        break
    points.append({
        "kind": kind,
        "dz_m": float(dz),
        "dH_m": STATE["dH"],
        "force_N": f,
        "converged": bool(ok),
        "unbalanced": ub,
        "weak_bonds": SC.weak_bonds(),
        "steps": O.iter - i0,
        "cpu_s": time.process_time() - c0,
        "wall_s": time.perf_counter() - w0,
        "reconnect_cpu_s": REC_CPU[0] - r0,
    })  # fmt: skip
    if time.process_time() > P["cpu_budget_s"]:
        break
_shared.write_result(
    {
        "points": points,
        "settle": settle,
        "n_bodies": len(O.bodies),
        "n_active": len(SC.actives),
        "n_interactions": sum(1 for i in O.interactions if i.isReal),
        "dt_s": O.dt,
        "steps_total": O.iter,
        "cpu_s_process": time.process_time(),
        "budget_hit": len(points) < len(P["plan"]),
        "aborted_point": aborted,
        "yade_version": _shared.yade_version(),
        "params": {k: v for k, v in P.items() if k != "scene"},
    }
)
