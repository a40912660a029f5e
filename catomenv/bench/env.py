"""``catomenv bench env``: env steps per second per scene and fidelity, single and vectorised.

Single: one env made by ``gym.make`` (with Gymnasium's default wrappers), stepped with
random actions (fixed seed) and reset at episode end. Vector: the native vector env
(``gym.make_vec(..., vectorization_mode="vector_entry_point")``) with ``--num-envs``
copies, aggregate env steps/s = num_envs * vector steps / s. Kernels are compiled (or
loaded from Numba's cache) before timing. DEM fidelities (elastic, rigid-frames) get one
row per time mode: ``quasi_static`` (one loading increment of Sec. 4.1 per step, the
fixed-schedule action, which keeps the structure loaded as in the paper's measurement)
and ``dynamic`` (``control_interval`` DEM steps per env step, random actions), timed over
``--dem-steps`` steps. Writes ``<out>/bench_env.json``.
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


def _vector(env_id, kw, n_envs, steps):
    import gymnasium as gym

    venv = gym.make_vec(env_id, num_envs=n_envs, vectorization_mode="vector_entry_point", **kw)
    rng = np.random.default_rng(0)
    acts = rng.uniform(-1, 1, size=(8,) + venv.action_space.shape).astype(np.float32)
    venv.reset(seed=0)
    for j in range(3):
        venv.step(acts[j])
    t0 = time.perf_counter()
    for j in range(steps):
        venv.step(acts[j & 7])
    dt = time.perf_counter() - t0
    venv.close()
    return n_envs * steps / dt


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
                        row["single_steps_per_s"] = _single(
                            env_id, kwf, args.dem_steps, warmup=2, fixed=mode == "quasi_static"
                        )
                        row["note"] = "no native vector env for this fidelity"
                        if mode == "dynamic":
                            row["note"] += "; 1000 DEM steps per env step"
                except ConfigError as exc:
                    row["note"] = str(exc)
                rows.append(row)
    head = f"{'scene':12s} {'fidelity':12s} {'time_mode':12s} {'single/s':>12s} {'vector/s':>14s}"
    print(head + "  note")
    for r in rows:
        s = "-" if r["single_steps_per_s"] is None else f"{r['single_steps_per_s']:12.1f}"
        v = "-" if r["vector_steps_per_s"] is None else f"{r['vector_steps_per_s']:14.0f}"
        print(
            f"{r['scene']:12s} {r['fidelity']:12s} {r['time_mode']:12s} {s:>12s} {v:>14s}  "
            f"{r['note']}"
        )
    os.makedirs(args.out, exist_ok=True)
    path = os.path.join(args.out, "bench_env.json")
    with open(path, "w") as fh:
        json.dump({"rows": rows}, fh, indent=2)
    print(f"wrote {path}")
    return {"rows": rows}
