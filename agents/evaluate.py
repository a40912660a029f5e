"""Evaluate the fixed schedule, random, hand-coded and trained policies on the same scenes.

Usage::

    python -m agents.evaluate configs/eval_pump.yaml [--seeds 0,1,2,3,4] [--out DIR]
                                                     [--policy NAME=SPEC ...]

Config keys: ``env_id``, ``env_kwargs``, ``seeds`` (list, at least 5 by default),
``policies`` (mapping name -> spec), ``out``. A spec is ``fixed``, ``random``, a YAML
schedule path (:func:`catomenv.baselines.load_schedule`), ``ppo:PATH`` / ``sac:PATH``
for a Stable-Baselines3 model file, or ``rllib:DIR`` for an RLlib checkpoint (the
``rllib_checkpoint`` directory that ``python -m agents.train`` with ``engine: rllib``
writes, or its parent; :class:`catomenv.integrations.rllib.CheckpointPolicy`). Every
policy is run through the same loop with ``predict(obs, deterministic=True)``; episode
``k`` of every policy uses ``reset(seed=seeds[k])`` (the random policy is seeded with the
same seed).

Per episode (then mean and standard deviation over seeds):

* ``force`` -- mean lifting force per active module over the episode, in tau/r
  (``info["force_per_module"]`` of every step);
* ``min_cycle_force`` -- the minimum force per module within each complete cycle of 2r of
  elongation, averaged over cycles, in tau/r (what limits a payload, Sec. 4.4);
* ``eta`` -- W_out / W_in, Eq. (8): W_out = sum of the useful work (F dH for push, P dH
  when the payload moved for lift), W_in = sum of ``info["torque_work"]``;
* ``return`` -- sum of rewards; ``steps`` -- episode length.

Writes ``<out>/eval.csv``, ``<out>/eval.md`` (the table), ``<out>/eval.png`` (bars of the
force with error bars, and force per module versus elongation for the first seed).

A shipped benchmark model against the fixed schedule on its own task (about a minute)::

    python -m agents.evaluate --model agents/models/rl-benchmark/pump10-energy/ppo_s0.zip
                              [--benchmark configs/rl_benchmark.yaml]

reads the model's task from ``<model>.curve.json`` (written when it was trained by
``agents/benchmark.py``), builds that task's env from the benchmark config and prints the
return of the fixed schedule, of the model (one deterministic episode each, as in the
benchmark) and their ratio, next to the value the benchmark recorded. ``--converged`` (DEM
tasks) also re-runs both action trajectories with the converged relaxation program (the
benchmark's re-check) and prints those returns with their point statuses. An RLlib
checkpoint (``python -m agents.train`` with ``engine: rllib``) runs the same way on a task
it names::

    python -m agents.evaluate --model OUT/rllib_checkpoint --task pump4-rigid-frames-mu0.3
                              [--converged]
"""

from __future__ import annotations

import argparse
import csv
import os
import sys

import numpy as np
import yaml

METRICS = ("force", "min_cycle_force", "eta", "return", "steps")


def load_policy(spec: str, seed: int):
    """A policy object with ``predict`` from a spec (see module docstring)."""
    from catomenv.baselines import make_policy
    from catomenv.errors import ConfigError

    if spec.startswith(("ppo:", "sac:")):
        algo, path = spec.split(":", 1)
        if not os.path.exists(path):
            raise ConfigError(
                f"model file {path!r} not found (train it with python -m agents.train)"
            )
        from stable_baselines3 import PPO, SAC

        return {"ppo": PPO, "sac": SAC}[algo].load(path, device="cpu")
    if spec.startswith("rllib:"):
        from catomenv.integrations.rllib import CheckpointPolicy

        return CheckpointPolicy(spec.split(":", 1)[1])
    return make_policy(spec, seed)


def run_episode(env, policy, seed: int) -> dict:
    """One episode; returns the metrics of the module docstring and the force curve."""
    b = env.unwrapped.backend
    unit = b.tau / b.r
    obs, info = env.reset(seed=seed)
    H_start = info["elongation"]
    task = env.unwrapped.opts.task
    payload = env.unwrapped.opts.payload
    forces, elong, ret, w_in, w_out = [], [], 0.0, 0.0, 0.0
    H_prev = H_start
    while True:
        action, _ = policy.predict(obs, deterministic=True)
        obs, r, term, trunc, info = env.step(action)
        ret += r
        forces.append(info["force_per_module"] / unit)
        elong.append(info["elongation"])
        dH = info["elongation"] - H_prev
        H_prev = info["elongation"]
        w_out += (payload if task == "lift" else info["force"]) * dH
        w_in += info["torque_work"]
        if term or trunc:
            break
    f = np.asarray(forces)
    e = np.asarray(elong)
    cyc = np.floor((e - H_start) / b.cycle + 1e-9).astype(int)
    n_full = int(np.floor((e[-1] - H_start) / b.cycle + 1e-9))
    mins = [f[cyc == c].min() for c in range(n_full) if np.any(cyc == c)]
    return {
        "force": float(f.mean()),
        "min_cycle_force": float(np.mean(mins)) if mins else float(f.min()),
        "eta": float(w_out / w_in) if w_in > 0 else float("nan"),
        "return": float(ret),
        "steps": len(f),
        "curve": (e / b.r, f),
    }


def evaluate(env_id: str, env_kwargs: dict, policies: dict, seeds: list[int]) -> dict:
    """Run every policy over every seed; returns {name: {"episodes": [...], metric stats}}."""
    import gymnasium as gym

    import catomenv  # noqa: F401

    results = {}
    for name, spec in policies.items():
        env = gym.make(env_id, **env_kwargs)
        eps = []
        for s in seeds:
            pol = load_policy(spec, s)
            eps.append(run_episode(env, pol, s))
        env.close()
        res = {"episodes": eps, "spec": spec}
        for m in METRICS:
            v = np.array([ep[m] for ep in eps], dtype=float)
            res[m] = (float(np.mean(v)), float(np.std(v)))
        results[name] = res
    return results


def table_markdown(results: dict, title: str = "") -> str:
    head = (
        "| policy | force/module (tau/r) | min force/cycle (tau/r) | eta | return | steps |\n"
        "|---|---|---|---|---|---|\n"
    )
    rows = []
    for name, r in results.items():
        cells = [f"{r[m][0]:.4g} ± {r[m][1]:.2g}" for m in METRICS[:4]]
        rows.append(f"| {name} | " + " | ".join(cells) + f" | {r['steps'][0]:.0f} |")
    return (f"{title}\n\n" if title else "") + head + "\n".join(rows) + "\n"


def write_outputs(results: dict, out: str, title: str) -> None:
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(out, "eval.csv"), "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["policy", "spec"] + [f"{m}_{s}" for m in METRICS for s in ("mean", "std")])
        for name, r in results.items():
            w.writerow([name, r["spec"]] + [x for m in METRICS for x in r[m]])
    md = table_markdown(results, title)
    with open(os.path.join(out, "eval.md"), "w") as fh:
        fh.write(md)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4))
    names = list(results)
    a1.bar(
        names,
        [results[n]["force"][0] for n in names],
        yerr=[results[n]["force"][1] for n in names],
        capsize=4,
        color="tab:blue",
        label="mean",
    )
    a1.bar(
        names,
        [results[n]["min_cycle_force"][0] for n in names],
        width=0.4,
        color="tab:orange",
        label="min per cycle",
    )
    a1.set_ylabel("lifting force per module (tau/r)")
    a1.legend()
    a1.set_title(title)
    for n in names:
        x, f = results[n]["episodes"][0]["curve"]
        a2.plot(x, f, label=n)
    a2.set_xlabel("elongation dH / r")
    a2.set_ylabel("force per module (tau/r)")
    a2.legend()
    fig.tight_layout()
    fig.savefig(os.path.join(out, "eval.png"), dpi=110)
    plt.close(fig)


def evaluate_model(model: str, benchmark: str = "configs/rl_benchmark.yaml",
                   converged: bool = False, task_name: str | None = None) -> dict:
    """Fixed schedule vs a benchmark model on its task (see the module docstring), or on
    ``task_name``: a task that evaluates it zero-shot (``models_from``); an RLlib
    checkpoint directory (``model``; :class:`catomenv.integrations.rllib.CheckpointPolicy`)
    runs on the task ``task_name`` names (algo ``"rllib"``). Returns
    {"task", "algo", "fixed", "model", "ratio", "recorded"} and, with ``converged`` (a DEM
    task), "converged": both trajectories re-run open loop with the converged relaxation
    program ({"fixed", "model"}: return and point statuses,
    :func:`agents.benchmark.recheck`)."""
    import json

    from agents import benchmark as B
    from agents import policies as P
    from catomenv.errors import ConfigError

    cfg = B.load_config(benchmark)
    tasks = {t["name"]: t for t in cfg["tasks"]}
    rllib = os.path.isdir(model)
    if rllib:  # an RLlib checkpoint: no curve.json, the task is named
        if task_name is None:
            raise ConfigError(f"--model {model!r} is an RLlib checkpoint directory: name its "
                              f"--task (one of {sorted(tasks)})")  # fmt: skip
        meta = {"task": task_name, "algo": "rllib"}
    else:
        meta_path = (model[:-4] if model.endswith(".zip") else model) + ".curve.json"
        if not os.path.exists(model) or not os.path.exists(meta_path):
            raise ConfigError(f"{model!r} (and its .curve.json) not found; train it with "
                              "python -m agents.benchmark CONFIG --train")  # fmt: skip
        with open(meta_path) as fh:
            meta = json.load(fh)
    if meta.get("task") not in tasks:
        raise ConfigError(f"task {meta.get('task')!r} of {model!r} is not in {benchmark}")
    if task_name is not None:
        users = [n for n, t in tasks.items() if t.get("models_from") == meta["task"]]
        if task_name != meta["task"] and task_name not in users:
            raise ConfigError(f"--task {task_name!r}: {model!r} was trained on "
                              f"{meta['task']!r}; allowed {[meta['task'], *users]}")  # fmt: skip
    task = tasks[task_name or meta["task"]]
    env = B.make_env(task)
    algo = meta.get("algo", "ppo")
    if rllib:
        from catomenv.integrations.rllib import CheckpointPolicy

        net = CheckpointPolicy(model)
    else:
        net = B._algo_class(algo).load(model, device="cpu")
    fe = B.run_episode(env, P.Fixed(), 0, keep_actions=converged)
    me = B.run_episode(env, B.trained_policy(task, net, algo), 0, keep_actions=converged)
    f, m = fe["return"], me["return"]
    env.close()
    conv = None
    if converged:
        fid = task["env_kwargs"].get("fidelity", "analytic")
        if fid == "analytic":
            raise ConfigError(f"--converged: task {task['name']!r} is analytic (no DEM program)")
        rc = B.recheck(task, {"fixed": fe["actions"], "model": me["actions"]}, [fid],
                       progress=lambda *a, **k: None)  # fmt: skip
        row = rc[f"{fid} converged"]
        conv = {k: {"return": v["return"], "statuses": v.get("statuses", {})}
                for k, v in row.items()}  # fmt: skip
    rec = None
    prev = B._load_task_result(cfg, task["name"])
    if prev and algo in prev["policies"]:
        for ep in prev["policies"][algo]["episodes"]:
            if os.path.abspath(ep.get("model", "")) == os.path.abspath(model):
                rec = ep["return"]
    out = {"task": task["name"], "algo": algo, "fixed": f, "model": m,
           "ratio": m / f if f else None, "recorded": rec}  # fmt: skip
    if conv is not None:
        out["converged"] = conv
    return out


def main(argv=None) -> int:
    from catomenv.errors import CatomenvError, ConfigError
    from catomenv.validation import check_keys

    p = argparse.ArgumentParser(description="Evaluate policies on a catomenv env")
    p.add_argument("config", nargs="?", help="YAML config, e.g. configs/eval_pump.yaml")
    p.add_argument("--model", default=None, help="a benchmark model .zip: evaluate it "
                   "against the fixed schedule on its task; or an RLlib checkpoint "
                   "directory with --task")  # fmt: skip
    p.add_argument("--benchmark", default="configs/rl_benchmark.yaml",
                   help="the benchmark config of --model")  # fmt: skip
    p.add_argument("--task", default=None, help="with --model: the benchmark task to run it "
                   "in (default the one it was trained on; or a task whose models_from "
                   "names that one)")  # fmt: skip
    p.add_argument("--converged", action="store_true", help="with --model on a DEM task: "
                   "also re-run both trajectories with the converged program")  # fmt: skip
    p.add_argument("--seeds", default=None, help="comma list, overrides the config")
    p.add_argument("--out", default=None, help="output directory")
    p.add_argument(
        "--policy", action="append", default=[], metavar="NAME=SPEC", help="add or replace a policy"
    )
    a = p.parse_args(argv)
    if a.model:
        try:
            r = evaluate_model(a.model, a.benchmark, a.converged, a.task)
        except CatomenvError as exc:
            print(f"evaluate: error: {exc}", file=sys.stderr)
            return 2
        ratio = "n/a" if r["ratio"] is None else f"{r['ratio']:.3f}"
        rec = "n/a" if r["recorded"] is None else f"{r['recorded']:.6g}"
        print(f"task {r['task']}: fixed {r['fixed']:.6g}, {r['algo']} {r['model']:.6g} "
              f"(benchmark recorded {rec}), ratio {ratio}")  # fmt: skip
        if "converged" in r:
            c = r["converged"]
            print(f"converged program: fixed {c['fixed']['return']:.6g} {c['fixed']['statuses']}"
                  f", {r['algo']} {c['model']['return']:.6g} {c['model']['statuses']}")  # fmt: skip
        return 0
    if not a.config:
        p.error("a config (or --model) is required")
    try:
        with open(a.config) as fh:
            cfg = yaml.safe_load(fh) or {}
        check_keys(a.config, cfg, ("env_id", "env_kwargs", "seeds", "policies", "out", "title"))
        seeds = (
            [int(s) for s in a.seeds.split(",")]
            if a.seeds
            else list(cfg.get("seeds", [0, 1, 2, 3, 4]))
        )
        if len(seeds) < 1:
            raise ConfigError("seeds must not be empty")
        policies = dict(cfg.get("policies") or {"fixed": "fixed", "random": "random"})
        for item in a.policy:
            if "=" not in item:
                raise ConfigError(f"--policy {item!r} must be NAME=SPEC")
            k, v = item.split("=", 1)
            policies[k] = v
        out = a.out or cfg.get("out") or os.path.join("out", "eval", "run")
        title = cfg.get("title", cfg["env_id"])
        results = evaluate(cfg["env_id"], dict(cfg.get("env_kwargs") or {}), policies, seeds)
        write_outputs(results, out, title)
    except CatomenvError as exc:
        print(f"evaluate: error: {exc}", file=sys.stderr)
        return 2
    print(table_markdown(results, f"{title} (seeds {seeds})"))
    print(f"wrote {out}/eval.csv, eval.md, eval.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())


__all__ = [
    "evaluate_model",
    "evaluate",
    "run_episode",
    "table_markdown",
    "write_outputs",
    "load_policy",
]
