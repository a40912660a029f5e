"""Zero-shot size transfer and failed modules of per-catom policies (issue 21).

One parameter-shared policy per catom (:mod:`agents.percatom`) is trained at a small size
and run at any size; the benchmark compares it with the paper's fixed rule, with the same
architecture trained at the target size (same budget of agent steps) and with curriculum
training (the size grown during training) or sizes drawn at random during training
(``sampling``, :func:`train_run`), and evaluates it with failed modules. Observation
layouts: ``"local"`` and ``"local_progress"`` (:mod:`catomenv.envs.neighbourhood`).

Usage::

    python -m agents.transfer evaluate --model PATH --set Nz=N [--set KEY=VALUE ...]
                                       [--episodes 5] --json OUT
    python -m agents.transfer train configs/transfer.yaml --task T --run R --seed S
    python -m agents.transfer bench configs/transfer.yaml [--train] [--tasks T ...]
                                    [--skip-dem]
    python -m agents.transfer report configs/transfer.yaml   # docs page from the JSON

``evaluate`` runs a shipped per-catom model (its ``.json`` sidecar names the scene, the
training env kwargs and the observation layout; ``--set`` overrides any env kwarg, values
parsed as YAML) and the fixed rule (the zero action) in the same env, deterministic
actions, episode ``k`` from ``reset(seed=k)``, and writes both returns (mean, std,
episodes), the mean wall force per working module (tau/r) and the env kwargs to ``OUT``.
A model whose observation layout differs from the env's ``observation`` is refused
(ConfigError naming both).

``bench`` trains the missing models of the config (one process, one at a time,
``torch.set_num_threads(1)``), evaluates every row and writes ``out_json``; ``report``
writes ``out_md`` and the retention plot from it. Retention at a size =
(R_transfer - R_rule) / (R_trained_at_size - R_rule).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np
import yaml

from catomenv.errors import ConfigError

#: run kinds of a task in the config (see configs/transfer.yaml)
RUN_KEYS = ("arch", "sizes", "failed_modules", "observation", "sampling")


# --- envs ---------------------------------------------------------------------------------
def make_env(scene: str, env_kwargs: dict):
    """The unwrapped Gymnasium env of ``scene`` (``catomenv.parallel_env``'s scenes)."""
    from catomenv.envs.parallel import _env_class

    return _env_class(scene)(**env_kwargs)


def make_train_venv(scene: str, env_kwargs: dict, n_copies: int, seed: int):
    """SB3 VecMonitor over the native multi-agent vec env (every agent one row)."""
    from stable_baselines3.common.vec_env import VecMonitor

    from catomenv.integrations.sb3 import make_native_multiagent_vec_env

    v = make_native_multiagent_vec_env(scene, n_copies, **env_kwargs)
    v.seed(seed)
    return VecMonitor(v)


def n_active_of(scene: str, env_kwargs: dict) -> int:
    kw = {k: v for k, v in env_kwargs.items() if k not in ("failed_modules",)}
    kw["fidelity"] = "analytic"
    return make_env(scene, kw).n_active


# --- policies acting in a Gymnasium env -------------------------------------------------------
class PerCatomPolicy:
    """A per-catom SB3 model acting in one Gymnasium env: each step every module's agent
    observation (:func:`catomenv.envs.neighbourhood.agent_observer`) through the model,
    deterministic, interleaved into the flat action."""

    def __init__(self, model, env):
        from catomenv.envs.neighbourhood import agent_observer, check_layout

        u = env.unwrapped
        check_layout(model.observation_space.shape, u.opts.observation)
        self.model, self.observe = model, agent_observer(u)

    def __call__(self, obs):
        rows = self.observe(np.asarray(obs)[None])[0]
        a, _ = self.model.predict(rows, deterministic=True)
        return np.asarray(a, dtype=np.float32).reshape(-1)


def rule(obs, n):
    return np.zeros(2 * n, dtype=np.float32)


def run_episode(env, act, seed: int) -> dict:
    """One episode; ``act(obs)`` the flat action (None: the paper's rule). Returns the
    return, steps and the mean wall force per working module (tau/r)."""
    u = env.unwrapped
    unit = u.backend.tau / u.backend.r
    obs, info = env.reset(seed=seed)
    working = max(1, int(u.n_active - u.failed_mask.sum()))
    zero = np.zeros(2 * u.n_active, dtype=np.float32)
    ret, forces, k = 0.0, [], 0
    done = False
    while not done:
        a = zero if act is None else act(obs)
        obs, r, term, trunc, info = env.step(a)
        ret += float(r)
        forces.append(info["force"] / unit / working)
        k += 1
        done = term or trunc
    return {"seed": int(seed), "return": ret, "steps": k,
            "force_per_working": float(np.mean(forces)), "working": working,
            "end": str(info.get("episode_end", ""))}  # fmt: skip


def _stats(values) -> dict:
    v = np.asarray(values, dtype=float)
    return {"mean": float(v.mean()), "std": float(v.std()), "n": int(v.size)}


# --- models --------------------------------------------------------------------------------
def sidecar(path: str) -> dict:
    """The ``.json`` next to a model zip (scene, env kwargs, observation, arch)."""
    meta = path[:-4] + ".json" if path.endswith(".zip") else path + ".json"
    if not os.path.exists(meta):
        raise ConfigError(f"--model {path}: no sidecar {meta} (scene, env_kwargs, "
                          "observation); models of agents.transfer have one")  # fmt: skip
    with open(meta) as fh:
        return json.load(fh)


def load_model(path: str):
    from stable_baselines3 import PPO

    if not os.path.exists(path):
        raise ConfigError(f"--model {path}: no such file")
    return PPO.load(path, device="cpu")


#: the rule's episodes by (scene, env kwargs, episodes): the same for every model
_RULE_CACHE: dict = {}


def evaluate_model(path: str, overrides: dict, episodes: int = 5, model=None,
                   meta: dict | None = None) -> dict:  # fmt: skip
    """The policy of model ``path`` and the fixed rule in the env of its sidecar with
    ``overrides``: returns, wall force per working module, over ``episodes`` episodes."""
    meta = sidecar(path) if meta is None else meta
    kw = {**meta["env_kwargs"], "observation": meta["observation"], **overrides}
    model = load_model(path) if model is None else model
    env = make_env(meta["scene"], kw)
    pol = PerCatomPolicy(model, env)
    t0 = time.perf_counter()
    ep_p = [run_episode(env, pol, s) for s in range(episodes)]
    key = json.dumps([meta["scene"], {k: v for k, v in kw.items() if k != "observation"},
                      episodes], sort_keys=True, default=str)  # fmt: skip
    if key not in _RULE_CACHE:
        _RULE_CACHE[key] = [run_episode(env, None, s) for s in range(episodes)]
    ep_r = _RULE_CACHE[key]
    out = {"model": path, "scene": meta["scene"], "env_kwargs": kw, "n_active": env.n_active,
           "policy": {"return": _stats([e["return"] for e in ep_p]),
                      "force_per_working": _stats([e["force_per_working"] for e in ep_p]),
                      "episodes": ep_p},
           "rule": {"return": _stats([e["return"] for e in ep_r]),
                    "force_per_working": _stats([e["force_per_working"] for e in ep_r]),
                    "episodes": ep_r},
           "wall_s": time.perf_counter() - t0}  # fmt: skip
    env.close()
    return out


# --- training -------------------------------------------------------------------------------
def _new_buffer(model):
    """A rollout buffer for the model's current number of rows (curriculum stages)."""
    model.rollout_buffer = model.rollout_buffer_class(
        model.n_steps, model.observation_space, model.action_space, device=model.device,
        gamma=model.gamma, gae_lambda=model.gae_lambda, n_envs=model.n_envs,
        **(model.rollout_buffer_kwargs or {}))  # fmt: skip


#: how a run with several ``sizes`` draws them (see :func:`train_run`)
SAMPLINGS = ("curriculum", "random", "mixed")


def train_run(task: dict, run: dict, seed: int, train: dict, path: str,
              progress=print) -> dict:  # fmt: skip
    """Train one per-catom PPO (``run``: arch, sizes, failed_modules, observation,
    sampling; n_steps overrides the config's PPO rollout length per copy) for
    ``train["agent_steps"]`` agent steps (``run["agent_steps"]`` if given); save ``path``
    and its sidecar. Several ``sizes`` are drawn by ``run["sampling"]``:

    * ``"curriculum"`` (default): one after the other, the budget split equally;
    * ``"random"``: every PPO rollout (``n_steps`` env steps, a fresh reset of every copy:
      2 pump episodes at the defaults) draws its size uniformly from ``sizes``
      (``numpy.random.default_rng(seed)``), until the budget is spent; SB3 needs one row
      count within a rollout, so the draw is per rollout rather than per reset;
      ``failed_modules`` may then be a list of fractions, one drawn per rollout too (the
      modules that fail drawn at every reset, as the env option does);
    * ``"mixed"``: one vec env holding copies of every size side by side
      (:class:`catomenv.integrations.sb3.ConcatRowsVecEnv`; ``round(rows / n)`` copies, at
      least 1, per size), so every rollout and minibatch mixes the sizes; each copy keeps
      its size.
    """
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.utils import set_random_seed

    from . import percatom

    torch.set_num_threads(1)
    set_random_seed(seed)
    arch = run.get("arch", "neighbourhood")
    obs_mode = run.get("observation") or percatom.ARCHS[arch] or "local"
    sampling = check_run_sampling(f"run {run.get('name')}", run)
    sizes = list(run["sizes"])
    total = int(run.get("agent_steps", train["agent_steps"]))
    n_steps = int(run.get("n_steps", train["n_steps"]))  # env steps per copy and rollout
    t0 = time.perf_counter()
    state = {"model": None, "env_steps": 0}

    fails = run.get("failed_modules")
    fracs = list(fails) if isinstance(fails, (list, tuple)) else None

    def kw_of(size, frac=None if fracs else fails):
        kw = {**task["env_kwargs"], task["size_key"]: size, "observation": obs_mode}
        if frac:  # None or 0: no failed modules
            kw["failed_modules"] = frac
        return kw

    def venv_of(size, env_seed, frac=None if fracs else fails):
        kw = kw_of(size, frac)
        n = n_active_of(task["scene"], kw)
        copies = max(1, round(train["rows"] / n))
        return make_train_venv(task["scene"], kw, copies, env_seed), n, copies

    def fit(venv, steps, copies_of_row):
        model = state["model"]
        if model is None:
            model = PPO("MlpPolicy", venv, seed=seed, verbose=0, device="cpu",
                        policy_kwargs=percatom.policy_kwargs(arch, observation=obs_mode),
                        n_steps=n_steps, batch_size=train["batch_size"],
                        n_epochs=train["n_epochs"], learning_rate=train["learning_rate"],
                        gamma=train["gamma"], ent_coef=0.0)  # fmt: skip
            state["model"] = model
        else:  # another row count (SB3's set_env wants the old one)
            model.n_envs = venv.num_envs
            model.set_env(venv)
            _new_buffer(model)
        before = model.num_timesteps
        model.learn(total_timesteps=steps, reset_num_timesteps=False)
        state["env_steps"] += (model.num_timesteps - before) // venv.num_envs * copies_of_row
        return model

    if sampling == "mixed":
        from stable_baselines3.common.vec_env import VecMonitor

        from catomenv.integrations.sb3 import ConcatRowsVecEnv

        parts = [venv_of(size, seed + 1000 * k) for k, size in enumerate(sizes)]
        venv = VecMonitor(ConcatRowsVecEnv([p[0].venv for p in parts]))
        venv.seed(seed)
        # env steps: copies of all sizes step together
        model = fit(venv, total, sum(p[2] for p in parts))
        progress(f"    {task['name']} {run['name']} s{seed}: mixed sizes {sizes} "
                 f"({venv.num_envs} rows) {model.num_timesteps} agent steps, "
                 f"{time.perf_counter() - t0:.0f} s")  # fmt: skip
        venv.close()
    elif sampling == "random":
        rng = np.random.default_rng(seed)
        venvs, k = {}, 0
        while state["model"] is None or state["model"].num_timesteps < total:
            size = sizes[int(rng.integers(len(sizes)))]
            frac = fracs[int(rng.integers(len(fracs)))] if fracs else fails
            if (size, frac) not in venvs:
                venvs[size, frac] = venv_of(size, seed + 1000 * (sizes.index(size)), frac)
            venv, n, copies = venvs[size, frac]
            venv.seed(seed + 1000 * sizes.index(size) + 100000 * k)
            fit(venv, n_steps * venv.num_envs, copies)
            k += 1
        model = state["model"]
        progress(f"    {task['name']} {run['name']} s{seed}: random sizes {sizes}"
                 + (f", failed fractions {fracs}" if fracs else "") + f", {k} "
                 f"rollouts, {model.num_timesteps} agent steps, "
                 f"{time.perf_counter() - t0:.0f} s")  # fmt: skip
        for v in venvs.values():
            v[0].close()
    else:
        per = total // len(sizes)
        for k, size in enumerate(sizes):
            venv, n, copies = venv_of(size, seed + 1000 * k)
            model = fit(venv, per, copies)
            progress(f"    {task['name']} {run['name']} s{seed}: size {size} ({n} agents, "
                     f"{copies} copies) {model.num_timesteps} agent steps, "
                     f"{time.perf_counter() - t0:.0f} s")  # fmt: skip
            venv.close()
    model, kw = state["model"], kw_of(sizes[-1])
    os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
    slim_save(model, path)
    meta = {"scene": task["scene"], "env_kwargs": {k: v for k, v in kw.items()
                                                    if k != "observation"},
            "observation": obs_mode, "arch": arch, "sizes": sizes, "seed": seed,
            "task": task["name"], "run": run["name"], "agent_steps": int(model.num_timesteps),
            "env_steps": int(state["env_steps"]),
            "wall_s": time.perf_counter() - t0}  # fmt: skip
    if len(sizes) > 1 or fracs:
        meta["sampling"] = sampling
    if fracs:
        meta["failed_modules_drawn"] = fracs
    with open(path[:-4] + ".json", "w") as fh:
        json.dump(meta, fh, indent=1)
    return meta


def slim_save(model, path: str) -> None:
    """Save an SB3 PPO model with a fresh optimizer (no Adam moments: the shipped models
    are for evaluation; 2.5x smaller)."""
    pol = model.policy
    o = pol.optimizer
    pol.optimizer = type(o)(o.param_groups[0]["params"],
                            **{k: v for k, v in o.defaults.items() if k != "params"})  # fmt: skip
    model.save(path)


def slim_existing(root: str) -> int:
    """Re-save every model zip under ``root`` with :func:`slim_save`; returns the count."""
    from stable_baselines3 import PPO

    k = 0
    for d, _, files in os.walk(root):
        for f in files:
            if f.endswith(".zip"):
                p = os.path.join(d, f)
                slim_save(PPO.load(p, device="cpu"), p)
                k += 1
    return k


# --- config --------------------------------------------------------------------------------
def load_config(path: str) -> dict:
    from catomenv.validation import check_int, check_keys

    with open(path) as fh:
        cfg = yaml.safe_load(fh) or {}
    check_keys(path, cfg, ("title", "intro", "findings", "models_dir", "out_json", "out_md",
                           "out_png", "seeds", "train", "tasks", "dem"))  # fmt: skip
    cfg["seeds"] = check_int("seeds", cfg.get("seeds", 5), 1, 100)
    names = set()
    for t in cfg["tasks"]:
        check_keys(f"{path}: task {t.get('name')}", t,
                   ("name", "scene", "size_key", "env_kwargs", "eval_sizes", "runs",
                    "transfer", "at_size", "failures", "why", "shipped",
                    "reference", "plot"))  # fmt: skip
        if t["name"] in names:
            raise ConfigError(f"{path}: task name {t['name']!r} twice")
        names.add(t["name"])
        for r in t["runs"]:
            check_keys(f"{path}: {t['name']} run {r.get('name')}", r,
                       ("name", "arch", "sizes", "failed_modules", "observation",
                        "agent_steps", "seeds", "sampling", "n_steps"))  # fmt: skip
            check_run_sampling(f"{path}: {t['name']} run {r['name']}", r)
    for k, item in enumerate((cfg.get("dem") or {}).get("rows", [])):
        check_dem_row(f"{path}: dem row {k}", item, cfg)
    return cfg


#: fidelities of a DEM check row (" converged": the RL benchmark's converged program)
DEM_ROW_FIDELITIES = ("rigid-frames", "elastic", "rigid-frames converged",
                      "elastic converged")  # fmt: skip


def check_dem_row(where: str, item: dict, cfg: dict) -> None:
    """A ``dem.rows`` entry: its task and run exist, ``seed`` (an int) or ``seeds`` (a
    list), fidelities from :data:`DEM_ROW_FIDELITIES`, ``sets`` a list of env kwargs."""
    from catomenv.validation import check_choice, check_keys

    check_keys(where, item, ("task", "run", "seed", "seeds", "fidelities", "sets"))
    task = next((t for t in cfg["tasks"] if t["name"] == item.get("task")), None)
    if task is None:
        raise ConfigError(f"{where}: task {item.get('task')!r} not in "
                          f"{[t['name'] for t in cfg['tasks']]}")  # fmt: skip
    runs = [r["name"] for r in task["runs"]]
    if item.get("run") not in runs:
        raise ConfigError(f"{where}: run {item.get('run')!r} not in {runs}")
    if "seed" in item and "seeds" in item:
        raise ConfigError(f"{where}: give seed or seeds, not both")
    for s in dem_row_seeds(item):
        if not isinstance(s, int) or s < 0:
            raise ConfigError(f"{where}: seed {s!r}; allowed: an int >= 0")
    for f in item.get("fidelities") or []:
        check_choice(f"{where}: fidelity", f, DEM_ROW_FIDELITIES)
    if not item.get("fidelities") or not item.get("sets"):
        raise ConfigError(f"{where}: fidelities and sets must each list at least one entry")
    for st in item["sets"]:
        if not isinstance(st, dict) or not st:
            raise ConfigError(f"{where}: sets entry {st!r}; allowed: a mapping of env kwargs")


def dem_row_seeds(item: dict) -> list:
    """The seeds of a ``dem.rows`` entry (``seeds``, else ``[seed]``, default [0])."""
    return list(item["seeds"]) if "seeds" in item else [item.get("seed", 0)]


def check_run_sampling(where: str, run: dict) -> str:
    """A run's ``sampling`` (one of :data:`SAMPLINGS`, default ``"curriculum"``); a list of
    failed fractions (drawn per rollout) needs ``sampling: random``. Returns the sampling."""
    from catomenv.validation import check_choice

    sampling = check_choice(f"{where}: sampling", run.get("sampling") or "curriculum",
                            SAMPLINGS)  # fmt: skip
    fails = run.get("failed_modules")
    if isinstance(fails, (list, tuple)) and sampling != "random":
        raise ConfigError(f"{where}: failed_modules = {list(fails)} (a list of fractions "
                          "drawn per rollout) needs sampling: random")  # fmt: skip
    return sampling


def model_path(cfg: dict, task: dict, run: dict, seed: int) -> str:
    return os.path.join(cfg["models_dir"], task["name"], f"{run['name']}_s{seed}.zip")


def run_seeds(cfg: dict, run: dict) -> list[int]:
    return list(range(int(run.get("seeds", cfg["seeds"]))))


# --- bench ---------------------------------------------------------------------------------
def bench_task(cfg: dict, task: dict, do_train: bool, progress=print) -> dict:
    """Train the task's missing runs and evaluate every one at every size (analytic)."""
    runs = {r["name"]: r for r in task["runs"]}
    models = {}
    for r in task["runs"]:
        for s in run_seeds(cfg, r):
            p = model_path(cfg, task, r, s)
            if not os.path.exists(p):
                if not do_train:
                    progress(f"  missing {p} (run with --train)")
                    continue
                progress(f"  train {p}")
                train_run(task, r, s, cfg["train"], p, progress)
            models[(r["name"], s)] = p
    cache = {}
    res = {"name": task["name"], "scene": task["scene"], "size_key": task["size_key"],
           "env_kwargs": task["env_kwargs"], "why": task.get("why", ""), "sizes": {},
           "failures": {}, "runs": {n: {k: r.get(k) for k in ("arch", "sizes",
                                                               "failed_modules",
                                                               "observation", "agent_steps",
                                                               "sampling", "n_steps")}
                                    for n, r in runs.items()}}  # fmt: skip

    def model_of(p):
        if p not in cache:
            cache[p] = (load_model(p), sidecar(p))
        return cache[p]

    # shipped per-catom models of other programs (the RL benchmark's, no sidecar)
    for sh in task.get("shipped") or []:
        runs[sh["name"]] = {"name": sh["name"], "arch": sh.get("arch", "mlp"),
                            "sizes": sh["sizes"], "seeds": sh.get("seeds", cfg["seeds"])}
        res["runs"][sh["name"]] = {"arch": sh.get("arch", "mlp"), "sizes": sh["sizes"],
                                   "failed_modules": None, "observation": sh["observation"],
                                   "shipped": sh["path"]}  # fmt: skip
        for s in run_seeds(cfg, runs[sh["name"]]):
            p = sh["path"].format(seed=s)
            if os.path.exists(p):
                models[(sh["name"], s)] = p
                cache[p] = (load_model(p), {"scene": task["scene"], "observation":
                                            sh["observation"],
                                            "env_kwargs": {**task["env_kwargs"],
                                                           task["size_key"]: sh["sizes"][-1]}})
    at_size = {int(k): _as_list(v) for k, v in (task.get("at_size") or {}).items()}
    for size in task["eval_sizes"]:
        row = {"rule": None, "runs": {}}
        names = list(task["transfer"]) + [sh["name"] for sh in task.get("shipped") or []]
        names += [k for k in at_size.get(size, []) if k not in names]
        for name in names:
            vals, forces, rule_ret = [], [], None
            for s in run_seeds(cfg, runs[name]):
                p = models.get((name, s))
                if p is None:
                    continue
                m, meta = model_of(p)
                ev = evaluate_model(p, {task["size_key"]: size, "failed_modules": None}, 1,
                                    m, meta)  # fmt: skip
                vals.append(ev["policy"]["return"]["mean"])
                forces.append(ev["policy"]["force_per_working"]["mean"])
                rule_ret = ev["rule"]["return"]["mean"]
                row["n_active"] = ev["n_active"]
            if vals:
                row["runs"][name] = {"return": _stats(vals), "per_seed": vals,
                                     "force_per_working": _stats(forces)}  # fmt: skip
                row["rule"] = rule_ret
        res["sizes"][str(size)] = row
        progress(f"  {task['name']} {task['size_key']}={size}: rule {row['rule']}, " + ", ".join(
            f"{k} {v['return']['mean']:.3f}±{v['return']['std']:.3f}"
            for k, v in row["runs"].items()))  # fmt: skip
    fl = task.get("failures")
    if fl:
        for size in fl["sizes"]:
            for frac in [0.0] + list(fl["fractions"]):
                key = f"{size}/{frac}"
                row = {"runs": {}}
                for name in fl["runs"]:
                    vals, forces, rule_v, rule_f = [], [], [], []
                    for s in run_seeds(cfg, runs[name]):
                        p = models.get((name, s))
                        if p is None:
                            continue
                        m, meta = model_of(p)
                        ev = evaluate_model(p, {task["size_key"]: size,
                                                "failed_modules": frac or None,
                                                "failed_bond": fl.get("bond", "hold")},
                                            fl.get("episodes", 5), m, meta)  # fmt: skip
                        vals.append(ev["policy"]["return"]["mean"])
                        forces.append(ev["policy"]["force_per_working"]["mean"])
                        rule_v.append(ev["rule"]["return"]["mean"])
                        rule_f.append(ev["rule"]["force_per_working"]["mean"])
                    if vals:
                        row["runs"][name] = {"return": _stats(vals),
                                             "force_per_working": _stats(forces)}  # fmt: skip
                        row["rule"] = {"return": float(np.mean(rule_v)),
                                       "force_per_working": float(np.mean(rule_f))}  # fmt: skip
                res["failures"][key] = row
                progress(f"  {task['name']} failures {key}: rule {row.get('rule')}, "
                         + ", ".join(f"{k} {v['return']['mean']:.3f}"
                                     for k, v in row["runs"].items()))  # fmt: skip
    return res


def _as_list(v) -> list:
    return list(v) if isinstance(v, (list, tuple)) else [v]


def retention(r_transfer, r_rule, r_at):
    if r_at is None or r_rule is None or r_transfer is None or abs(r_at - r_rule) < 1e-12:
        return None
    return (r_transfer - r_rule) / (r_at - r_rule)


def _size_label(sets: dict) -> str:
    return ", ".join(f"{k}={v}" for k, v in sets.items())


def dem_check(cfg: dict, results: dict, progress=print) -> list:  # noqa: C901
    """The shipped per-catom models at the DEM fidelities (``cfg["dem"]``): each row a
    model, a size (env kwargs ``sets``, which may also give ``failed_modules`` as module
    indices), a fidelity, one deterministic episode of policy and rule; a fidelity ending in
    `` converged`` runs the converged program of the RL benchmark
    (:func:`agents.benchmark.use_converged_program`). Each row records the env's ``solver``;
    rows of ``results["dem"]`` measured with the same key and solver are reused (the DEM env
    is deterministic). The rule's episode does not depend on the model: it runs once per
    scene, env setting and fidelity (the env kwargs without the observation mode); a row's
    ``wall_s`` counts the rule's episode only where it ran."""
    from catomenv.defaults import env_dem_defaults

    from .benchmark import use_converged_program

    rule_eps: dict = {}

    def episode(scene, kw, conv, model):
        """One deterministic episode of ``model`` (None: the rule)."""
        env = make_env(scene, kw)
        if conv:
            use_converged_program(env)
        ep = run_episode(env, None if model is None else PerCatomPolicy(model, env), 0)
        env.close()
        return {"return": ep["return"], "steps": ep["steps"],
                "force_per_working": ep["force_per_working"], "end": ep["end"]}  # fmt: skip

    rows = []
    spec = cfg.get("dem") or {}
    done = {(r["task"], r["run"], r["seed"], r["size"], r["fidelity"],
             r.get("solver", "relax")): r for r in results.get("dem", [])}  # fmt: skip
    for item in spec.get("rows", []):
        task = next(t for t in cfg["tasks"] if t["name"] == item["task"])
        run = next(r for r in task["runs"] if r["name"] == item["run"])
        for seed in dem_row_seeds(item):
            p = model_path(cfg, task, run, seed)
            if not os.path.exists(p):
                progress(f"  dem: missing {p}")
                continue
            model, meta = load_model(p), sidecar(p)
            for fid in item["fidelities"]:
                for sets in item["sets"]:
                    conv = fid.endswith(" converged")
                    f = fid.replace(" converged", "")
                    kw = {**meta["env_kwargs"], "observation": meta["observation"],
                          "failed_modules": None, **sets, "fidelity": f}  # fmt: skip
                    solver = kw.get("solver", env_dem_defaults(task["scene"])["solver"])
                    size = _size_label(sets)
                    old = done.get((task["name"], run["name"], seed, size, fid, solver))
                    if old is not None:  # measured already (deterministic)
                        rows.append({**old, "solver": solver})
                        continue
                    t0 = time.perf_counter()
                    rec = {"task": task["name"], "run": run["name"], "seed": seed,
                           "size": size, "fidelity": fid, "solver": solver}  # fmt: skip
                    rec["policy"] = episode(task["scene"], kw, conv, model)
                    key = json.dumps([task["scene"], conv, {k: v for k, v in kw.items()
                                                            if k != "observation"}],
                                     sort_keys=True, default=str)  # fmt: skip
                    if key not in rule_eps:
                        rule_eps[key] = episode(task["scene"], kw, conv, None)
                    rec["rule"] = dict(rule_eps[key])
                    rec["wall_s"] = time.perf_counter() - t0
                    rows.append(rec)
                    progress(f"  dem {task['name']} {run['name']} s{seed} {fid} {size}: "
                             f"policy {rec['policy']['return']:.3f} rule "
                             f"{rec['rule']['return']:.3f} ({rec['wall_s']:.0f} s)")  # fmt: skip
    return rows


def dem_summary(rows: list) -> list:
    """The DEM check's rows grouped over seeds: per (task, run, fidelity, size) the rule's
    return (one value: the rule does not depend on the seed), the policies' mean, std and
    number of seeds, and how many seeds beat the rule."""
    groups: dict = {}
    for r in rows:
        groups.setdefault((r["task"], r["run"], r["fidelity"], r["size"]), []).append(r)
    out = []
    for (task, run, fid, size), rs in groups.items():
        pol = [r["policy"]["return"] for r in rs]
        rule = [r["rule"]["return"] for r in rs]
        out.append({"task": task, "run": run, "fidelity": fid, "size": size,
                    "rule": float(np.mean(rule)), "policy": _stats(pol),
                    "above_rule": int(sum(p > q for p, q in zip(pol, rule)))})  # fmt: skip
    return out


def bench(cfg: dict, do_train: bool, tasks=None, skip_dem=False, progress=print) -> dict:
    out_json = cfg["out_json"]
    old = {}
    if os.path.exists(out_json):
        with open(out_json) as fh:
            old = json.load(fh)
    results = {t["name"]: t for t in old.get("tasks", [])}
    for task in cfg["tasks"]:
        if tasks and task["name"] not in tasks:
            continue
        progress(f"task {task['name']}")
        results[task["name"]] = bench_task(cfg, task, do_train, progress)
    doc = {"tasks": [results[t["name"]] for t in cfg["tasks"] if t["name"] in results],
           "dem": old.get("dem", []),
           "command": "python -m agents.transfer bench " + " ".join(sys.argv[2:])}  # fmt: skip
    if not skip_dem and cfg.get("dem"):
        doc["dem"] = dem_check(cfg, doc, progress)
    os.makedirs(os.path.dirname(out_json) or ".", exist_ok=True)
    with open(out_json, "w") as fh:
        json.dump(doc, fh, indent=1)
    return doc


# --- report ---------------------------------------------------------------------------------
def _f(x, nd=2):
    return "-" if x is None else f"{x:.{nd}f}"


def report_markdown(cfg: dict, doc: dict) -> str:
    from catomenv.envs.neighbourhood import LOCAL_FEATURE_DOC, PROGRESS_FEATURE_DOC

    L = [f"# {cfg.get('title', 'Per-catom policies: size transfer and failed modules')}", ""]
    if cfg.get("intro"):
        L += [cfg["intro"].strip(), ""]
    if cfg.get("findings"):
        L += ["## Findings", "", cfg["findings"].strip(), ""]
    L += ["## Targets", "", "Computed from the tables below (mean over seeds). Retention "
          "at size N = (R - R_rule) / (R_atN - R_rule) against the same architecture trained "
          "at N: *equal agent steps* pairs a run with the at-size run of the same agent steps "
          "(the same compute and the same number of PPO gradient steps; the at-size run then "
          "has n_small/N of the episodes); *more agent steps* with the at-size runs given "
          "more (the `-env` runs: the small run's episodes, N/n_small x its agent steps).",
          "", "| task | run (agent steps) | beats the rule at every size | sizes where it "
          "does not | retention at equal agent steps | retention vs at-size runs with more "
          "agent steps |", "|---|---|---|---|---|---|"]  # fmt: skip
    for t in doc["tasks"]:
        for name in _transfer_names(cfg, t["name"]):
            bad, seen = [], 0
            for size, row in t["sizes"].items():
                v = row["runs"].get(name)
                if v is None or row["rule"] is None:
                    continue
                seen += 1
                if not v["return"]["mean"] > row["rule"]:
                    bad.append(size)
            cols = []
            for want in ("equal", "more"):
                cols.append("; ".join(
                    f"{size}: {k.split('/')[1]} {_f(x)}" for size, row in t["sizes"].items()
                    for k, x in row.get("retention", {}).items()
                    if k.split("/")[0] == name and x is not None
                    and _budget(row, k) == want) or "-")  # fmt: skip
            L.append(f"| {t['name']} | {name} ({_k(_steps(cfg, t, name))}) | "
                     f"{('yes' if not bad else 'no') if seen else '-'} | {', '.join(bad) or '-'} | "
                     f"{cols[0]} | {cols[1]} |")  # fmt: skip
        fails = t.get("failures") or {}
        for name in sorted({k for row in fails.values() for k in row["runs"]}):
            bad = [key for key, row in fails.items() if key.split("/")[1] != "0.0"
                   and name in row["runs"]
                   and not row["runs"][name]["return"]["mean"] > row["rule"]["return"]]
            L.append(f"| {t['name']} | {name} with failures | "
                     f"{'yes' if not bad else 'no'} (every size / fraction) | "
                     f"{', '.join(bad) or '-'} | - | - |")
    L.append("")
    for t in doc["tasks"]:
        L += [f"## {t['name']}", "", f"Scene `{t['scene']}`, env kwargs `{t['env_kwargs']}`, "
              f"size `{t['size_key']}`. {t.get('why', '').strip()}", ""]
        L += ["Runs: " + "; ".join(_run_text(t, n, r) for n, r in t["runs"].items()) + ".",
              ""]
        names = sorted({k for row in t["sizes"].values() for k in row["runs"]},
                       key=lambda k: list(t["runs"]).index(k))  # fmt: skip
        L += ["Return per episode (mean ± std over seeds, one deterministic episode "
              "each).", ""]  # fmt: skip
        L += [f"| {t['size_key']} | n | rule | " + " | ".join(names) + " |",
              "|---|---|---|" + "---|" * len(names)]
        for size, row in t["sizes"].items():
            cells = []
            for k in names:
                v = row["runs"].get(k)
                cells.append("-" if v is None else
                             f"{v['return']['mean']:.2f} ± {v['return']['std']:.2f}")  # fmt: skip
            L.append(f"| {size} | {row.get('n_active', '-')} | {_f(row['rule'])} | "
                     + " | ".join(cells) + " |")
        L.append("")
        L += _retention_table(cfg, t)
        refs = [(size, row["reference"]) for size, row in t["sizes"].items()
                if row.get("reference")]  # fmt: skip
        for size, ref in refs:
            L += [f"Reference at {t['size_key']} = {size}: `{ref['name']}` = "
                  f"{ref['return']:.2f} ({ref['source']}).", ""]
        if t.get("failures"):
            L += ["Failed modules (round(f n) modules drawn per episode from its seed, 5 "
                  "episodes per model; bond held): return, and in brackets the retained "
                  "force per working module: the mean wall force per working module "
                  "relative to the same policy without failures.", ""]  # fmt: skip
            fnames = sorted({k for row in t["failures"].values() for k in row["runs"]})
            L += ["| size / fraction | rule | " + " | ".join(fnames) + " |",
                  "|---|---|" + "---|" * len(fnames)]
            for key, row in t["failures"].items():
                size = key.split("/")[0]
                base = t["failures"].get(f"{size}/0.0", {})
                cells = []
                for k in fnames:
                    v = row["runs"].get(k)
                    b = base.get("runs", {}).get(k)
                    if v is None:
                        cells.append("-")
                        continue
                    rf = (v["force_per_working"]["mean"] / b["force_per_working"]["mean"]
                          if b and b["force_per_working"]["mean"] else None)  # fmt: skip
                    cells.append(f"{v['return']['mean']:.2f} ± {v['return']['std']:.2f} "
                                 f"(force {_f(rf)})")  # fmt: skip
                rr = row.get("rule") or {}
                br = (base.get("rule") or {}).get("force_per_working")
                rrf = rr.get("force_per_working") / br if rr and br else None
                L.append(f"| {key} | {_f(rr.get('return'))} (force {_f(rrf)}) | "
                         + " | ".join(cells) + " |")
            L.append("")
    if doc.get("dem"):
        L += ["## DEM check", "", "The shipped models at the DEM fidelities on the sizes "
              "the DEM affords, one deterministic episode each of the policy and of the "
              "rule per seed (the DEM env has no randomness; failed modules, where a row "
              "has them, are given as indices), the env's default solver (`relax`); "
              "`converged`: the self-checking program of the RL benchmark "
              "(agents/benchmark.py use_converged_program, tolerance 1 %). For the pump, "
              "rigid-frames and elastic are the same DEM model (the RL benchmark's note), "
              "so their rows agree. Over the seeds (`above`: seeds whose policy beats the "
              "rule):", "",
              "| task | run | fidelity | size | rule | policy (mean ± std) | seeds | above |",
              "|---|---|---|---|---|---|---|---|"]  # fmt: skip
        for g in dem_summary(doc["dem"]):
            L.append(f"| {g['task']} | {g['run']} | {g['fidelity']} | {g['size']} | "
                     f"{g['rule']:.3f} | {g['policy']['mean']:.3f} ± "
                     f"{g['policy']['std']:.3f} | {g['policy']['n']} | "
                     f"{g['above_rule']}/{g['policy']['n']} |")  # fmt: skip
        L += ["", "Every episode:", "",
              "| task | run | seed | fidelity | size | rule | policy | policy - rule | "
              "steps | wall s |", "|---|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
        for r in doc["dem"]:
            d = r["policy"]["return"] - r["rule"]["return"]
            L.append(f"| {r['task']} | {r['run']} | {r['seed']} | {r['fidelity']} | "
                     f"{r['size']} | {r['rule']['return']:.3f} | "
                     f"{r['policy']['return']:.3f} | {d:+.3f} | {r['policy']['steps']} | "
                     f"{r['wall_s']:.0f} |")  # fmt: skip
        L.append("")
    L += ["## The local observation", "", "`observation=\"local\"` "
          "(catomenv/envs/neighbourhood.py), per entry what a real catom needs to sense or "
          "communicate:", "", "| entry | sensing / communication |", "|---|---|"]
    L += [f"| {k} | {v} |" for k, v in LOCAL_FEATURE_DOC.items()]
    L += ["", "`observation=\"local_progress\"`: the same 39 entries, then (a model of "
          "either mode is refused in the other, naming the mode it was trained with):", "",
          "| entry | sensing / communication |", "|---|---|"]  # fmt: skip
    L += [f"| {k} | {v} |" for k, v in PROGRESS_FEATURE_DOC.items()]
    L += ["", "## Reproduce", "", "Train the missing models (one at a time, ~3k agent "
          "steps/s per core on the analytic env; all of them: ~2 h of one core here), "
          "evaluate, then the DEM rows (a few minutes) and this page:", "", "```",
          "python -m agents.transfer bench configs/transfer.yaml --train --skip-dem",
          "python -m agents.transfer bench configs/transfer.yaml --dem-only",
          "python -m agents.transfer report configs/transfer.yaml",
          "python -m agents.transfer evaluate --model "
          "agents/models/transfer/pump-energy/nb_s0.zip --set Nz=512 --json out/nb512.json",
          "```", ""]
    if cfg.get("out_png"):
        L.insert(3, f"![retention vs size]({os.path.basename(cfg['out_png'])})\n")
    return "\n".join(L)


def _transfer_names(cfg, task_name) -> list:
    tc = next((x for x in cfg["tasks"] if x["name"] == task_name), {})
    return list(tc.get("transfer", [])) + [s["name"] for s in tc.get("shipped") or []]


def _run_text(t, name, r) -> str:
    obs = r.get("observation") or ("global" if r.get("shipped") else "local")
    out = (f"`{name}` = {r['arch']} (observation {obs}) trained at {t['size_key']} = "
           f"{'/'.join(map(str, r['sizes']))}")  # fmt: skip
    if len(r["sizes"]) > 1:
        out += {"random": " (size drawn at random per PPO rollout)",
                "mixed": " (every size side by side in each rollout)"}.get(
            r.get("sampling"), " (curriculum, equal budget per size)")
    if r.get("agent_steps"):
        out += f", {r['agent_steps']} agent steps"
    if r.get("n_steps"):
        out += f", PPO rollouts of {r['n_steps']} env steps"
    if isinstance(r.get("failed_modules"), list):
        out += (", trained with failed_modules drawn per rollout from "
                f"{r['failed_modules']}")  # fmt: skip
    elif r.get("failed_modules"):
        out += f", trained with failed_modules = {r['failed_modules']}"
    if r.get("shipped"):
        out += f", shipped model {r['shipped']}"
    return out


def _k(steps) -> str:
    if steps is None:
        return "?"
    return f"{steps / 1e6:g}M" if steps >= 1e6 else f"{steps / 1e3:g}k"


def _steps(cfg: dict, t: dict, name: str):
    """Agent steps of run ``name`` of result task ``t`` (None: a shipped or reference
    model of another program)."""
    r = (t.get("runs") or {}).get(name)
    if r is None or r.get("shipped"):
        return None
    return int(r.get("agent_steps") or cfg["train"]["agent_steps"])


def _budget(row: dict, key: str):
    """"equal" | "more" | "less" (agent steps of the at-size run vs the transfer run's),
    None if either is unknown."""
    a, b = (row.get("retention_steps") or {}).get(key, (None, None))
    if a is None or b is None:
        return None
    return "equal" if a == b else ("more" if b > a else "less")


def _retention_table(cfg: dict, t: dict) -> list[str]:
    """Per transfer run, its retention against every at-size run (bold: equal agent
    steps)."""
    cols = []
    for size, row in t["sizes"].items():
        for key in row.get("retention", {}):
            ref = key.split("/")[1]
            if (size, ref) not in cols:
                cols.append((size, ref))
    if not cols:
        return []
    names = [n for n in _transfer_names(cfg, t["name"]) if n in t["runs"]]
    L = ["Retention = (R - R_rule) / (R_at_size - R_rule), mean returns; bold: the at-size "
         "run has the transfer run's agent steps.", "",
         "| run (agent steps) | " + " | ".join(
             f"{t['size_key']} = {s} vs {ref} ({_k(_steps(cfg, t, ref))})"
             for s, ref in cols) + " |", "|---|" + "---|" * len(cols)]  # fmt: skip
    for name in names:
        cells = []
        for size, ref in cols:
            row = t["sizes"][size]
            x = row.get("retention", {}).get(f"{name}/{ref}")
            b = _budget(row, f"{name}/{ref}")
            cells.append("-" if x is None else (f"**{x:.2f}**" if b == "equal" else f"{x:.2f}"))
        L.append(f"| {name} ({_k(_steps(cfg, t, name))}) | " + " | ".join(cells) + " |")
    return L + [""]


def annotate_retention(cfg: dict, doc: dict) -> None:
    """Retention of every transfer run at every size with an at-size run (into the rows)."""
    for task_cfg in cfg["tasks"]:
        t = next((x for x in doc["tasks"] if x["name"] == task_cfg["name"]), None)
        if t is None:
            continue
        at_size = {str(k): _as_list(v) for k, v in (task_cfg.get("at_size") or {}).items()}
        names = list(task_cfg["transfer"]) + [s["name"] for s in task_cfg.get("shipped") or []]
        for size, row in t["sizes"].items():
            ret, steps = {}, {}
            for ref in at_size.get(size, []):
                rat = row["runs"].get(ref, {}).get("return", {}).get("mean")
                if ref in names:  # the training size itself
                    continue
                for name in names:
                    v = row["runs"].get(name)
                    if v is None:
                        continue
                    ret[f"{name}/{ref}"] = retention(v["return"]["mean"], row["rule"], rat)
                    steps[f"{name}/{ref}"] = (_steps(cfg, t, name), _steps(cfg, t, ref))
            ref = (task_cfg.get("reference") or {}).get(int(size))
            if ref is not None:
                row["reference"] = ref
                for name in names:
                    v = row["runs"].get(name)
                    if v is not None:
                        ret[f"{name}/{ref['name']}"] = retention(v["return"]["mean"],
                                                                 row["rule"], ref["return"])
            row["retention"], row["retention_steps"] = ret, steps
            row["retention_text"] = ", ".join(f"{k} {_f(v)}" for k, v in ret.items()
                                              if v is not None) or "-"  # fmt: skip


def plot(cfg: dict, doc: dict) -> None:
    """Left: retention of each transfer run against the at-size runs (solid: equal agent
    steps, dashed: at-size runs with more agent steps) vs size / the task's small training
    size; right: R - R_rule."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(13, 6.5))
    k = 0
    for t in doc["tasks"]:
        names = [n for n in _transfer_names(cfg, t["name"]) if n in t["runs"]]
        tc = next((x for x in cfg["tasks"] if x["name"] == t["name"]), {})
        base = t["runs"][names[0]]["sizes"][0]  # the task's small training size
        for name in [n for n in tc.get("plot", names) if n in t["runs"]]:
            c = f"C{k % 10}"
            k += 1
            for want, ls in (("equal", "-"), ("more", "--")):
                xs, ys = [], []
                for size, row in t["sizes"].items():
                    for key, v in row.get("retention", {}).items():
                        if key.split("/")[0] == name and v is not None \
                                and _budget(row, key) == want:
                            xs.append(int(size) / base)
                            ys.append(v)
                if xs:
                    axes[0].plot(xs, ys, ls, marker="o", c=c,
                                 label=f"{t['name']} {name}" + (
                                     "" if want == "equal" else " (vs more agent steps)"))
            xs, ys = [], []
            for size, row in t["sizes"].items():
                v = row["runs"].get(name)
                if v is not None and row["rule"] is not None:
                    xs.append(int(size) / base)
                    ys.append(v["return"]["mean"] - row["rule"])
            axes[1].plot(xs, ys, "o-", c=c, label=f"{t['name']} {name}")
    axes[0].axhline(0.9, ls="--", c="g", lw=0.8)
    axes[0].axhline(0.7, ls=":", c="g", lw=0.8)
    axes[0].axhline(1.0, c="k", lw=0.5)
    axes[0].set(xscale="log", xlabel="size / training size", ylabel="retention",
                ylim=(-0.5, 3.0),
                title="retention vs the same architecture trained at size")  # fmt: skip
    axes[1].axhline(0.0, c="k", lw=0.8)
    axes[1].set(xscale="log", yscale="symlog", xlabel="size / training size",
                ylabel="R_transfer - R_rule (return per episode)",
                title="gain over the fixed rule, zero-shot")  # fmt: skip
    for a in axes:
        if a.get_legend_handles_labels()[0]:
            a.legend(fontsize=6, loc="upper left", bbox_to_anchor=(0.0, -0.15), ncol=2)
    fig.tight_layout()
    fig.savefig(cfg["out_png"], dpi=110)
    plt.close(fig)


def report(cfg: dict) -> None:
    with open(cfg["out_json"]) as fh:
        doc = json.load(fh)
    annotate_retention(cfg, doc)
    if cfg.get("out_png"):
        plot(cfg, doc)
    with open(cfg["out_md"], "w") as fh:
        fh.write(report_markdown(cfg, doc))


# --- CLI ---------------------------------------------------------------------------------------
def parse_sets(items) -> dict:
    out = {}
    for it in items or []:
        if "=" not in it:
            raise ConfigError(f"--set {it!r}: expected KEY=VALUE")
        k, v = it.split("=", 1)
        out[k.strip()] = yaml.safe_load(v)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m agents.transfer", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    ev = sub.add_parser("evaluate", help="run a per-catom model and the rule at any size")
    ev.add_argument("--model", required=True)
    ev.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ev.add_argument("--episodes", type=int, default=5)
    ev.add_argument("--json", required=True)
    tr = sub.add_parser("train", help="train one run of a task of the config")
    tr.add_argument("config")
    tr.add_argument("--task", required=True)
    tr.add_argument("--run", required=True)
    tr.add_argument("--seed", type=int, default=0)
    bn = sub.add_parser("bench", help="train missing models, evaluate, write the JSON")
    bn.add_argument("config")
    bn.add_argument("--train", action="store_true")
    bn.add_argument("--tasks", nargs="*")
    bn.add_argument("--skip-dem", action="store_true")
    bn.add_argument("--dem-only", action="store_true")
    rp = sub.add_parser("report", help="the docs page and plot from the JSON")
    rp.add_argument("config")
    a = ap.parse_args(argv)
    import torch

    torch.set_num_threads(1)
    if a.cmd == "evaluate":
        if a.episodes < 1:
            raise ConfigError(f"--episodes = {a.episodes}; allowed >= 1")
        out = evaluate_model(a.model, parse_sets(a.set), a.episodes)
        os.makedirs(os.path.dirname(a.json) or ".", exist_ok=True)
        with open(a.json, "w") as fh:
            json.dump(out, fh, indent=1)
        print(f"{out['scene']} n={out['n_active']}: policy {out['policy']['return']['mean']:.4g}"
              f" ± {out['policy']['return']['std']:.3g}, rule "
              f"{out['rule']['return']['mean']:.4g} ({a.episodes} episodes) -> {a.json}")
        return 0
    cfg = load_config(a.config)
    if a.cmd == "train":
        task = next((t for t in cfg["tasks"] if t["name"] == a.task), None)
        if task is None:
            raise ConfigError(f"--task {a.task!r}: not in {[t['name'] for t in cfg['tasks']]}")
        run = next((r for r in task["runs"] if r["name"] == a.run), None)
        if run is None:
            raise ConfigError(f"--run {a.run!r}: not in {[r['name'] for r in task['runs']]}")
        train_run(task, run, a.seed, cfg["train"], model_path(cfg, task, run, a.seed))
        return 0
    if a.cmd == "bench":
        if a.dem_only:
            with open(cfg["out_json"]) as fh:
                doc = json.load(fh)
            doc["dem"] = dem_check(cfg, doc)
            with open(cfg["out_json"], "w") as fh:
                json.dump(doc, fh, indent=1)
        else:
            bench(cfg, a.train, a.tasks, a.skip_dem)
        report(cfg)
        return 0
    report(cfg)
    return 0


if __name__ == "__main__":
    sys.exit(main())
