"""DEM env steps per second inside SB3 PPO, relaxation against implicit solver, same run.

Usage::

    python -m agents.ppo_throughput [--task pump4-rigid-frames-mu0.3] [--steps 2048]
                                    [--workers 0,2] [--engine sb3]
                                    [--json docs/bench/ppo-dem-solver.json]

Trains the benchmark task's PPO (its own spec: policy, ``log_std_init``, n_steps, batch;
``configs/rl_benchmark.yaml``) for ``--steps`` env steps after a warm-up of one rollout
(compiles, starts the workers), once per solver and per worker count: ``workers = 0`` is
the benchmark's training setup (``vec_env: dummy``, the copies in-process), ``workers > 0``
the native vector env with that many worker processes
(:func:`catomenv.integrations.sb3.make_native_vec_env`). Prints a table and writes JSON:
env steps per wall second of ``model.learn`` (PPO's updates included) and the solver
statuses of the steps (implicit).

``--engine rllib``: the same task's PPO on RLlib (:func:`catomenv.integrations.rllib.
algo_config`: the SB3 hyper-parameters mapped, ``n_envs`` copies per env runner, one
iteration = ``n_steps`` x copies x runners env steps); ``--workers`` is then the number of
env runners (0: sampling in the driver process). After one warm-up iteration, iterations
until ``--steps`` env steps are sampled; env steps per wall second of ``algo.train()``
(sampling and updates). One local Ray of ``os.cpu_count()`` CPUs.
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import platform
import time

from agents import benchmark as Bm


def _venv(task, spec, solver, workers, seed=0):
    from stable_baselines3.common.vec_env import VecMonitor

    from agents.train import make_single_vec_env
    from catomenv.integrations.sb3 import make_native_vec_env

    kw = {**task["env_kwargs"], **spec["train_env_kwargs"], "solver": solver}
    if workers == 0:
        return make_single_vec_env(Bm.resolve_env_id(task["env_id"]), kw, spec["n_envs"], seed,
                                   vec_env=spec["vec_env"])  # fmt: skip
    v = VecMonitor(make_native_vec_env(Bm.resolve_env_id(task["env_id"]), spec["n_envs"],
                                       workers=workers, **kw))  # fmt: skip
    v.seed(seed)
    return v


def measure(task_name: str, steps: int, workers_list, config: str) -> list[dict]:
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback

    torch.set_num_threads(1)
    cfg = Bm.load_config(config)
    task = Bm._task_named(cfg, task_name)
    spec = Bm.train_spec(cfg, task, "ppo")
    rows = []

    class Count(BaseCallback):
        def __init__(self):
            super().__init__()
            self.status = collections.Counter()

        def _on_step(self):
            for inf in self.locals.get("infos", []):
                s = inf.get("solver")
                self.status[s.get("status", "?") if isinstance(s, dict) else "relax"] += 1
            return True

    for workers in workers_list:
        for solver in ("relax", "implicit"):
            venv = _venv(task, spec, solver, workers)
            pk = spec["policy_kwargs"] or None
            model = PPO("MlpPolicy", venv, seed=0, verbose=0, device="cpu", policy_kwargs=pk,
                        **spec["algo_kwargs"])  # fmt: skip
            warm = int(spec["algo_kwargs"].get("n_steps", 128)) * spec["n_envs"]
            model.learn(warm)
            cb = Count()
            t0, c0 = time.perf_counter(), time.process_time()
            model.learn(steps, callback=cb, reset_num_timesteps=False)
            wall, cpu = time.perf_counter() - t0, time.process_time() - c0
            venv.close()
            rows.append({"workers": workers, "solver": solver, "env_steps": steps,
                         "wall_s": wall, "steps_per_s": steps / wall,
                         "main_cpu_s": cpu, "statuses": dict(cb.status)})  # fmt: skip
            print(f"workers {workers}  {solver:8s} {steps / wall:8.1f} env steps/s inside PPO "
                  f"({wall:.1f} s wall)  {dict(cb.status)}", flush=True)  # fmt: skip
    return rows


def measure_rllib(task_name: str, steps: int, runners_list, config: str) -> list[dict]:
    """RLlib PPO env steps per wall second, relax against implicit, per runner count."""
    import ray

    from catomenv.integrations import rllib as cr

    cfg = Bm.load_config(config)
    task = Bm._task_named(cfg, task_name)
    spec = Bm.train_spec(cfg, task, "ppo")
    pk = {"net_arch": (spec["policy_kwargs"] or {}).get("net_arch", [64, 64])}
    started = not ray.is_initialized()
    if started:
        ray.init(num_cpus=os.cpu_count(), include_dashboard=False, logging_level="error")
    rows = []
    try:
        for runners in runners_list:
            for solver in ("relax", "implicit"):
                kw = {**task["env_kwargs"], **spec["train_env_kwargs"], "solver": solver}
                ac = cr.algo_config("ppo", env_id=Bm.resolve_env_id(task["env_id"]),
                                    env_kwargs=kw, n_envs=spec["n_envs"], seed=0,
                                    algo_kwargs=spec["algo_kwargs"], policy_kwargs=pk,
                                    rllib={"num_env_runners": runners})  # fmt: skip
                algo = ac.build_algo()
                s0 = cr.sampled_steps(algo.train())  # warm-up: compiles, starts the runners
                t0, c0, s1, iters = time.perf_counter(), time.process_time(), s0, 0
                while s1 - s0 < steps:
                    s1 = cr.sampled_steps(algo.train())
                    iters += 1
                wall, cpu = time.perf_counter() - t0, time.process_time() - c0
                algo.stop()
                rows.append({"engine": "rllib", "workers": runners, "solver": solver,
                             "env_steps": s1 - s0, "iterations": iters, "wall_s": wall,
                             "steps_per_s": (s1 - s0) / wall, "main_cpu_s": cpu})  # fmt: skip
                print(f"rllib runners {runners}  {solver:8s} {(s1 - s0) / wall:8.1f} env "
                      f"steps/s inside PPO ({wall:.1f} s wall, {iters} iterations)",
                      flush=True)  # fmt: skip
    finally:
        if started:
            ray.shutdown()
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--task", default="pump4-rigid-frames-mu0.3")
    ap.add_argument("--config", default="configs/rl_benchmark.yaml")
    ap.add_argument("--steps", type=int, default=2048)
    ap.add_argument("--workers", default="0,2",
                    help="worker processes (sb3) or env runners (rllib), comma list")
    ap.add_argument("--engine", default="sb3", help="sb3, rllib or sb3,rllib")
    ap.add_argument("--json", default="docs/bench/ppo-dem-solver.json")
    a = ap.parse_args(argv)
    from catomenv.errors import ConfigError
    from catomenv.validation import check_int

    engines = [e.strip() for e in a.engine.split(",") if e.strip()]
    if not engines or any(e not in ("sb3", "rllib") for e in engines):
        raise ConfigError(f"--engine = {a.engine!r}; allowed: sb3, rllib or sb3,rllib")
    workers = [check_int("--workers", int(w), 0, 64) for w in a.workers.split(",")]
    check_int("--steps", a.steps, 1, 10**7)
    rows = []
    if "sb3" in engines:
        rows += [{"engine": "sb3", **r} for r in measure(a.task, a.steps, workers, a.config)]
    if "rllib" in engines:
        rows += measure_rllib(a.task, a.steps, workers, a.config)
    for e, w in sorted({(r["engine"], r["workers"]) for r in rows}):
        rr = {r["solver"]: r["steps_per_s"] for r in rows if r["workers"] == w
              and r["engine"] == e}  # fmt: skip
        print(f"{e} workers {w}: implicit / relax = {rr['implicit'] / rr['relax']:.2f}")
    os.makedirs(os.path.dirname(a.json) or ".", exist_ok=True)
    with open(a.json, "w") as fh:
        json.dump({"benchmark": "ppo-dem-solver", "task": a.task,
                   "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
                   "machine": {"cpu": platform.machine(), "cores": os.cpu_count()},
                   "command": "python -m agents.ppo_throughput " + " ".join(argv or []),
                   "rows": rows}, fh, indent=1)  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
