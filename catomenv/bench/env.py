"""``catomenv bench env``: env steps per second per scene and fidelity, single and vectorised.

Single: one env made by ``gym.make`` (with Gymnasium's default wrappers), stepped with
random actions (fixed seed) and reset at episode end. Vector: the native vector env
(``gym.make_vec(..., vectorization_mode="vector_entry_point")``) with ``--num-envs``
copies, aggregate env steps/s = num_envs * vector steps / s. Kernels are compiled (or
loaded from Numba's cache) before timing. DEM fidelities (elastic, rigid-frames) get one
row per time mode: ``quasi_static`` (one loading increment of Sec. 4.1 per step, the
fixed-schedule action, which keeps the structure loaded as in the paper's measurement)
and ``dynamic`` (``control_interval`` DEM steps per env step, random actions), timed over
``--dem-steps`` steps; their vector column is the DEM native vector env
(:class:`catomenv.envs.dem_vector.DEMVectorEnv`) with ``--dem-num-envs`` copies on
``--dem-threads`` threads (default: the CPU count), over the same env steps (steps 2 ..
``--dem-vec-steps`` + 1 of an episode, same actions) as the single env, which is timed
before and after it (``--dem-steps`` steps each, over as many episodes); ``ratio`` =
vector / mean single. The load
average of the machine at the start of each row is recorded (shared machine: compare rows
of one run). Writes ``<out>/bench_env.json``.
"""

from __future__ import annotations

import json
import os
import time

import numpy as np

from ..errors import ConfigError

TITLE = "env steps/s per scene and fidelity (gym.make single, native vector env)"

SCENES = {
    "square-4x1": ("catomenv/SquareActuator-v1", {"Nz": 4, "Nx": 1}),
    "square-8x2": ("catomenv/SquareActuator-v1", {"Nz": 8, "Nx": 2}),
    "pump-4": ("catomenv/PumpActuator-v1", {"Nz": 4}),
    "pump-10": ("catomenv/PumpActuator-v1", {"Nz": 10}),
    "primitive": ("catomenv/PrimitiveMI-v1", {}),
}


def add_arguments(p):
    p.add_argument("--scenes", default=",".join(SCENES), help="comma list of " + ",".join(SCENES))
    p.add_argument("--fidelity", default="analytic,elastic", help="comma list of fidelities")
    p.add_argument("--steps", type=int, default=20000, help="single-env steps to time")
    p.add_argument("--vec-steps", type=int, default=200, help="vector steps to time")
    p.add_argument("--num-envs", type=int, default=1024, help="copies in the vector env")
    p.add_argument("--dem-steps", type=int, default=40, help="env steps to time per DEM row")
    p.add_argument("--dem-modes", default="quasi_static,dynamic", help="DEM time modes")
    p.add_argument("--dem-num-envs", type=int, default=64, help="copies in the DEM vector env")
    p.add_argument("--dem-vec-steps", type=int, default=3, help="DEM vector steps to time")
    p.add_argument("--dem-threads", type=int, default=None,
                   help="threads of the DEM vector env (default: CPU count)")
    p.add_argument("--out", default="out/bench", help="output directory")


def _single(env_id, kw, steps, warmup=50, fixed=False):
    import gymnasium as gym

    env = gym.make(env_id, **kw)
    rng = np.random.default_rng(0)
    acts = rng.uniform(-1, 1, size=(1024,) + env.action_space.shape).astype(np.float32)
    if fixed:
        acts[:] = 0.0  # the paper's fixed schedule (the zero action)
    env.reset(seed=0)
    for j in range(warmup):  # warm-up (compile / load cache)
        _, _, te, tr, _ = env.step(acts[j])
        if te or tr:
            env.reset()
    env.reset(seed=0)
    t0 = time.perf_counter()
    for j in range(steps):
        _, _, te, tr, _ = env.step(acts[j & 1023])
        if te or tr:
            env.reset()
    dt = time.perf_counter() - t0
    env.close()
    return steps / dt


def _vector(env_id, kw, n_envs, steps, fixed=False, warmup=3):
    import gymnasium as gym

    venv = gym.make_vec(env_id, num_envs=n_envs, vectorization_mode="vector_entry_point", **kw)
    rng = np.random.default_rng(0)
    acts = rng.uniform(-1, 1, size=(8,) + venv.action_space.shape).astype(np.float32)
    if fixed:
        acts[:] = 0.0  # the paper's fixed schedule (the zero action)
    venv.reset(seed=0)
    for j in range(warmup):
        venv.step(acts[j])
    t0 = time.perf_counter()
    for j in range(steps):
        venv.step(acts[j & 7])
    dt = time.perf_counter() - t0
    venv.close()
    return n_envs * steps / dt


def _dem_pair(env_id, kw, n_envs, steps, reps, fixed, threads=None):
    """Single env and DEM vector env over the same env steps: steps 2 .. steps + 1 of an
    episode from the reset, the same action sequence (the fixed schedule, or random),
    single env over ``reps`` episodes before and after the vector env. Returns
    (single steps/s before, vector aggregate steps/s, single steps/s after)."""
    import gymnasium as gym

    rng = np.random.default_rng(0)
    env = gym.make(env_id, **kw)
    acts = rng.uniform(-1, 1, size=(steps + 1,) + env.action_space.shape).astype(np.float32)
    if fixed:
        acts[:] = 0.0  # the paper's fixed schedule (the zero action)

    def single():
        total = 0.0
        for _ in range(reps):
            env.reset(seed=0)
            env.step(acts[0])
            t0 = time.perf_counter()
            for j in range(1, steps + 1):
                env.step(acts[j])
            total += time.perf_counter() - t0
        return reps * steps / total

    s0 = single()
    vkw = kw if threads is None else dict(kw, threads=threads)
    venv = gym.make_vec(env_id, num_envs=n_envs, vectorization_mode="vector_entry_point", **vkw)
    venv.reset(seed=0)
    venv.step(np.repeat(acts[:1], n_envs, axis=0))
    t0 = time.perf_counter()
    for j in range(1, steps + 1):
        venv.step(np.repeat(acts[j : j + 1], n_envs, axis=0))
    v = n_envs * steps / (time.perf_counter() - t0)
    venv.close()
    s1 = single()
    env.close()
    return s0, v, s1


def run(args) -> dict:
    import catomenv  # noqa: F401  (registers the ids)

    scenes = [s for s in args.scenes.split(",") if s]
    bad = [s for s in scenes if s not in SCENES]
    if bad:
        raise ConfigError(f"--scenes {bad} unknown; choose from {list(SCENES)}")
    rows = []
    modes = [m for m in args.dem_modes.split(",") if m]
    for fid in [f for f in args.fidelity.split(",") if f]:
        for name in scenes:
            env_id, kw = SCENES[name]
            for mode in ["quasi_static"] if fid == "analytic" else modes:
                row = {
                    "scene": name,
                    "fidelity": fid,
                    "time_mode": mode,
                    "single_steps_per_s": None,
                    "vector_steps_per_s": None,
                    "num_envs": args.num_envs,
                    "load_avg": os.getloadavg()[0],
                    "note": "",
                }
                try:
                    if fid == "analytic":
                        kwf = dict(kw, fidelity=fid)
                        row["single_steps_per_s"] = _single(env_id, kwf, args.steps)
                        row["vector_steps_per_s"] = _vector(
                            env_id, kwf, args.num_envs, args.vec_steps
                        )
                    else:
                        kwf = dict(kw, fidelity=fid, time_mode=mode)
                        reps = max(1, args.dem_steps // args.dem_vec_steps)
                        s0, v, s1 = _dem_pair(env_id, kwf, args.dem_num_envs,
                                              args.dem_vec_steps, reps, mode == "quasi_static",
                                              args.dem_threads)  # fmt: skip
                        row["num_envs"] = args.dem_num_envs
                        row["single_steps_per_s"] = 0.5 * (s0 + s1)
                        row["single_before_after"] = [s0, s1]
                        row["vector_steps_per_s"] = v
                        row["threads"] = args.dem_threads
                        row["note"] = f"DEMVectorEnv; single {s0:.1f} before, {s1:.1f} after"
                        if mode == "dynamic":
                            row["note"] += "; 1000 DEM steps per env step"
                except ConfigError as exc:
                    row["note"] = str(exc)
                rows.append(row)
    head = (f"{'scene':12s} {'fidelity':12s} {'time_mode':12s} {'single/s':>12s} "
            f"{'vector/s':>14s} {'copies':>7s} {'ratio':>7s} {'load':>5s}")  # fmt: skip
    print(head + "  note")
    for r in rows:
        one, vec = r["single_steps_per_s"], r["vector_steps_per_s"]
        r["ratio"] = vec / one if one and vec else None
        s = "-" if one is None else f"{one:12.1f}"
        v = "-" if vec is None else f"{vec:14.1f}"
        q = "-" if r["ratio"] is None else f"{r['ratio']:7.2f}"
        print(
            f"{r['scene']:12s} {r['fidelity']:12s} {r['time_mode']:12s} {s:>12s} {v:>14s} "
            f"{r['num_envs']:7d} {q:>7s} {r['load_avg']:5.1f}  {r['note']}"
        )
    os.makedirs(args.out, exist_ok=True)
    path = os.path.join(args.out, "bench_env.json")
    with open(path, "w") as fh:
        json.dump({"rows": rows}, fh, indent=2)
    print(f"wrote {path}")
    return {"rows": rows}
