"""RL benchmark: trained policies against the paper's fixed rules on a task suite.

Usage::

    python -m agents.benchmark configs/rl_benchmark.yaml [--tasks A,B] [--policies P,Q]
                               [--train] [--timesteps N] [--seeds K] [--report-only]
                               [--no-recheck] [--no-progress]

For every task of the config (a named env id + kwargs, with why learning has room there
or why it should not) and every policy of the task it evaluates (``agents/policies.py``):

* scripted policies -- ``fixed`` (the paper's rule), ``random``, the hand-coded
  ``release-pulse`` and ``min-torque``, YAML schedules of :mod:`catomenv.baselines`, the
  one-step ``greedy`` look-ahead (an upper reference, one env step per candidate per
  step): one deterministic episode (``deterministic: true`` policies, the env has no other
  randomness without ``random_start``), ``seeds`` episodes for ``random``;
* trained policies -- ``ppo`` / ``sac`` (Stable-Baselines3): one model per training seed,
  loaded from ``<models_dir>/<task>/<algo>_s<seed>.zip`` when it exists (or trained with
  ``--train``; checkpoints every ``checkpoint_every`` steps, resumed after a timeout), then
  one deterministic evaluation episode each; the learning curve (deterministic return
  against env steps, every ``eval_every`` steps) is saved next to the model.

DEM tasks with ``recheck: true``: the action trajectory of the fixed rule and of every
policy that beats it is re-run open-loop (same actions, step by step) with the
converged, self-checking measurement program (:func:`catomenv.measure.adaptive.
measure_point` in place of the fixed increment, same fidelity) and on the other
fidelities (rigid-frames / elastic / analytic); the table says whether the gain survives.

Writes per task ``<results_dir>/<task>.json`` (kept between runs, so ``--tasks`` re-runs
one task and the report gathers all), ``<results_dir>/<task>_curve.png``, and the report
``out_md`` + ``out_json`` (every task's JSON, :data:`SCHEMA_VERSION`).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time

import numpy as np
import yaml

from agents import policies as P

SCHEMA_VERSION = 1
TRAINED = ("ppo", "sac")
CONFIG_KEYS = ("title", "seeds", "models_dir", "results_dir", "out_md", "out_json",
               "train_defaults", "tasks", "intro")  # fmt: skip
TASK_KEYS = ("name", "env_id", "env_kwargs", "payload_per_module", "payload_of_capacity",
             "why", "room", "policies", "seeds", "train", "recheck", "recheck_fidelities",
             "recheck_substeps", "models_from", "note", "multiagent")  # fmt: skip
TRAIN_KEYS = ("total_timesteps", "n_envs", "policy_kwargs", "algo_kwargs", "eval_every",
              "checkpoint_every", "seeds", "train_env_kwargs", "vec_env",
              "init_from")  # fmt: skip
#: the units of the payload_per_module shortcut: tau / r of the scene (N)
DEFAULT_R, DEFAULT_TAU = 65e-6, 16e-12


# --- config -------------------------------------------------------------------------------
def load_config(path: str) -> dict:
    """The benchmark config (see configs/rl_benchmark.yaml), validated."""
    from catomenv.errors import ConfigError
    from catomenv.validation import check_int, check_keys

    with open(path) as fh:
        cfg = yaml.safe_load(fh) or {}
    if not isinstance(cfg, dict):
        raise ConfigError(f"{path}: the config must be a mapping")
    check_keys(path, cfg, CONFIG_KEYS)
    cfg.setdefault("title", "RL benchmark")
    cfg["seeds"] = check_int("seeds", cfg.get("seeds", 5), 1, 100)
    cfg.setdefault("models_dir", "agents/models/rl-benchmark")
    cfg.setdefault("results_dir", "docs/rl-benchmark")
    cfg.setdefault("out_md", "docs/rl-benchmark.md")
    cfg.setdefault("out_json", "docs/rl-benchmark.json")
    cfg["train_defaults"] = dict(cfg.get("train_defaults") or {})
    tasks = cfg.get("tasks")
    if not isinstance(tasks, list) or not tasks:
        raise ConfigError(f"{path}: 'tasks' must be a non-empty list")
    names = set()
    for j, t in enumerate(tasks):
        where = f"tasks[{j}]"
        if not isinstance(t, dict):
            raise ConfigError(f"{where} must be a mapping")
        check_keys(where, t, TASK_KEYS)
        for k in ("name", "env_id", "policies"):
            if k not in t:
                raise ConfigError(f"{where}: '{k}' is required")
        if t["name"] in names:
            raise ConfigError(f"{where}: duplicate task name {t['name']!r}")
        earlier = set(names)  # the tasks listed before this one
        names.add(t["name"])
        t["env_kwargs"] = dict(t.get("env_kwargs") or {})
        if t.get("payload_per_module") is not None:
            kw = t["env_kwargs"]
            n = _n_active_of(t)
            unit = kw.get("tau", DEFAULT_TAU) / kw.get("r", DEFAULT_R)
            kw["payload"] = float(t["payload_per_module"]) * n * unit
        if t.get("payload_of_capacity") is not None:
            t["env_kwargs"]["payload"] = float(t["payload_of_capacity"]) * _capacity_of(t)
        t["seeds"] = check_int(f"{where}.seeds", t.get("seeds", cfg["seeds"]), 1, 100)
        t["train"] = dict(t.get("train") or {})
        for algo, spec in t["train"].items():
            if algo not in TRAINED:
                raise ConfigError(f"{where}.train: {algo!r} unknown; allowed {TRAINED}")
            check_keys(f"{where}.train.{algo}", spec or {}, TRAIN_KEYS)
            src = (spec or {}).get("init_from")
            if src is not None and src not in earlier:
                raise ConfigError(f"{where}.train.{algo}.init_from: {src!r} is not a task "
                                  f"listed before it")  # fmt: skip
        for p in t["policies"]:
            if p not in TRAINED and not P.is_scripted(p):
                raise ConfigError(
                    f"{where}.policies: {p!r} unknown; allowed {sorted(P.SCRIPTED)}, "
                    f"{list(TRAINED)} or a YAML schedule"
                )
        src = t.get("models_from")
        if src is not None:
            if src not in earlier:
                raise ConfigError(f"{where}.models_from: {src!r} is not a task listed before "
                                  f"it; allowed {sorted(earlier)}")  # fmt: skip
            if t["train"]:
                raise ConfigError(f"{where}: a task with models_from evaluates the models "
                                  f"of {src!r}; it has no train section")  # fmt: skip
        t["recheck"] = bool(t.get("recheck", False))
        t["recheck_substeps"] = _substep_rows(where, t.get("recheck_substeps") or [])
        t["multiagent"] = bool(t.get("multiagent", False))
        if t["multiagent"]:
            scene_of(t)  # a clear error for an env id without a PettingZoo view
            bad = [a for a in t["train"] if a != "ppo"]
            if bad:
                raise ConfigError(f"{where}.train: multiagent tasks train ppo only (parameter-"
                                  f"shared), not {bad}")  # fmt: skip
    return cfg


def _substep_rows(where: str, rows) -> list[tuple[int, int | None]]:
    """``recheck_substeps``: a list of sub-increment counts n (the implicit solver's
    ``implicit_substeps``) or ``{n: N, depth: D}`` (also ``implicit_max_depth``); returns
    [(n, depth or None)]."""
    from catomenv.errors import ConfigError
    from catomenv.validation import check_int

    if not isinstance(rows, list):
        raise ConfigError(f"{where}.recheck_substeps must be a list, got {rows!r}")
    out = []
    for x in rows:
        if isinstance(x, dict):
            bad = set(x) - {"n", "depth"}
            if bad or "n" not in x:
                raise ConfigError(f"{where}.recheck_substeps: {x!r}; an entry is N or "
                                  f"{{n: N, depth: D}}")  # fmt: skip
            d = x.get("depth")
            out.append((check_int(f"{where}.recheck_substeps.n", x["n"], 1, 10000),
                        None if d is None else
                        check_int(f"{where}.recheck_substeps.depth", d, 0, 20)))  # fmt: skip
        else:
            out.append((check_int(f"{where}.recheck_substeps", x, 1, 10000), None))
    return out


#: env id (without version) -> the scene name of catomenv.parallel_env
PARALLEL_SCENES = {"catomenv/SquareActuator": "square", "catomenv/PumpActuator": "pump",
                   "catomenv/PrimitiveMI": "primitive"}  # fmt: skip


def scene_of(task: dict) -> str:
    """The ``catomenv.parallel_env`` scene of a multi-agent task's env id."""
    from catomenv.errors import ConfigError

    base = task["env_id"].split("-v")[0]
    if base not in PARALLEL_SCENES:
        raise ConfigError(f"{task['name']}: multiagent needs env_id one of "
                          f"{sorted(PARALLEL_SCENES)}, got {task['env_id']!r}")  # fmt: skip
    return PARALLEL_SCENES[base]


def trained_policy(task: dict, model, name: str) -> P.BenchPolicy:
    """The benchmark policy of a trained model: its flat action (single-agent) or, on a
    ``multiagent`` task, the shared model applied to every module's local observation
    (:class:`policies.SharedSchedule`); both act in the same Gymnasium env, so the return
    is the same sum of rewards per episode."""
    return (P.SharedSchedule if task.get("multiagent") else P.Schedule)(model, name)


def _analytic_kwargs(task: dict) -> dict:
    """The task's env kwargs at the analytic fidelity (cheap, the same modules), without
    the payload and the DEM fidelities' own keys."""
    from catomenv.defaults import DEM_KWARGS

    kw = {k: v for k, v in task["env_kwargs"].items() if k != "payload" and k not in DEM_KWARGS}
    kw["fidelity"] = "analytic"
    return kw


def _n_active_of(task: dict) -> int:
    import gymnasium as gym

    import catomenv  # noqa: F401

    env = gym.make(resolve_env_id(task["env_id"]), **_analytic_kwargs(task))
    n = env.unwrapped.n_active
    env.close()
    return n


def _capacity_of(task: dict) -> float:
    """The env's lift capacity (N): the rigid model's minimum force of the paper's rule
    over the stroke (``env.unwrapped.lift_capacity``)."""
    import gymnasium as gym

    from catomenv.errors import ConfigError

    env = gym.make(resolve_env_id(task["env_id"]), **{**_analytic_kwargs(task), "task": "lift"})
    cap = getattr(env.unwrapped, "lift_capacity", None)
    env.close()
    if cap is None:
        raise ConfigError(f"{task['name']}: payload_of_capacity needs an env with lift_capacity")
    return float(cap)


def train_spec(cfg: dict, task: dict, algo: str) -> dict:
    """The training settings of ``algo`` on ``task``: the config's train_defaults[algo]
    updated by the task's train[algo] (algo_kwargs / policy_kwargs merged)."""
    base = dict(cfg["train_defaults"].get(algo) or {})
    own = dict(task["train"].get(algo) or {})
    for k in ("algo_kwargs", "policy_kwargs"):
        own[k] = {**(base.get(k) or {}), **(own.get(k) or {})}
    spec = {**base, **own}
    spec.setdefault("total_timesteps", 50_000)
    spec.setdefault("n_envs", 4)
    spec.setdefault("eval_every", 2_000)
    spec.setdefault("checkpoint_every", 10_000)
    spec.setdefault("seeds", task["seeds"])
    spec.setdefault("train_env_kwargs", {})
    # "dummy": SB3's DummyVecEnv of gym.make envs, what the shipped models were trained
    # with (same seed, same model); "native": the native vector env (faster, where
    # agents/train.py has it). Multi-agent tasks: "dummy" is SuperSuit's copies of the
    # PettingZoo env (the shipped models'), "native" the NativeMultiAgentVecEnv (same rows)
    spec.setdefault("vec_env", "dummy")
    return spec


def resolve_env_id(env_id: str) -> str:
    """``env_id`` itself if registered; an id without a version (``catomenv/PumpActuator``)
    becomes its latest registered version."""
    import re

    from gymnasium.envs.registration import registry

    import catomenv  # noqa: F401

    if env_id in registry:
        return env_id
    base = re.sub(r"-v\d+$", "", env_id)
    found = sorted(
        (int(m.group(1)), k)
        for k in registry
        if (m := re.fullmatch(re.escape(base) + r"-v(\d+)", k))
    )
    if not found:
        from catomenv.errors import ConfigError

        raise ConfigError(f"env_id {env_id!r} is not registered")
    return found[-1][1]


def make_env(task: dict, **override):
    """``gym.make`` of the task's env with its kwargs, ``override`` on top (a value None
    drops the key)."""
    import gymnasium as gym

    kw = {k: v for k, v in {**task["env_kwargs"], **override}.items() if v is not None}
    return gym.make(resolve_env_id(task["env_id"]), **kw)


# --- episodes -----------------------------------------------------------------------------
def run_episode(env, policy, seed: int, keep_actions: bool = False) -> dict:
    """One episode of ``policy`` (a :class:`policies.BenchPolicy`) from ``reset(seed)``.

    Returns ``return`` (sum of rewards), ``steps``, ``force`` (mean wall force per active
    module over the steps, tau/r), ``stroke_fraction`` (elongation reached / stroke),
    ``end`` (terminated / truncated / the info's episode end cause), ``wall_s``, ``cpu_s``
    (this process's CPU time) and, with ``keep_actions``, the list of actions.
    """
    u = env.unwrapped
    b = u.backend
    unit = b.tau / b.r
    t0, c0 = time.perf_counter(), time.process_time()
    obs, info = env.reset(seed=seed)
    policy.reset(env, seed)
    ret, forces, actions, k = 0.0, [], [], 0
    term = trunc = False
    while not (term or trunc):
        a = policy.act(obs)
        if keep_actions:
            actions.append(np.asarray(a, dtype=np.float32).copy())
        obs, r, term, trunc, info = env.step(a)
        ret += float(r)
        forces.append(info["force_per_module"] / unit)
        k += 1
    out = {
        "seed": int(seed),
        "return": ret,
        "steps": k,
        "force": float(np.mean(forces)),
        "stroke_fraction": float(info["elongation"] / b.stroke),
        "end": str(info.get("episode_end", "terminated" if term else "truncated")),
        "wall_s": time.perf_counter() - t0,
        "cpu_s": time.process_time() - c0,
    }
    if "evals" in dir(getattr(policy, "look", None)):
        out["lookahead_steps"] = int(policy.look.evals)
    if keep_actions:
        out["actions"] = actions
    return out


class Replay(P.BenchPolicy):
    """Open-loop replay of a recorded action list (the fixed rule once it runs out)."""

    name = "replay"

    def __init__(self, actions):
        self.actions = list(actions)

    def reset(self, env, seed):
        super().reset(env, seed)
        self.k = 0

    def act(self, obs):
        a = self.actions[self.k] if self.k < len(self.actions) else self.codec.fixed()
        self.k += 1
        return a


# --- converged re-run ----------------------------------------------------------------------
def use_converged_program(env, tolerance: float = 0.01) -> list:
    """Make the DEM backend of ``env`` measure every increment with the self-checking
    program (:func:`catomenv.measure.adaptive.measure_point`, ``tolerance``) instead of
    one fixed increment; returns the list the point statuses are appended to. Where a
    point is indeterminate (NaN force) the program's measured value is used and the
    status says so. Everything else of the env step (controls, torque work, bond breaking
    where the backend has it) is the backend's own."""
    from catomenv.measure.adaptive import Refinement, measure_point

    b = env.unwrapped.backend
    ref = Refinement(tolerance=tolerance)
    statuses = []
    plain = type(b).quasi_static_step

    def quasi_static_step(dH):
        if dH == 0.0:
            return plain(b, 0.0)

        def run():
            p = measure_point(b.driver, dH, ref)
            statuses.append(p.status)
            return float(p.force) if math.isfinite(p.force) else float(p.measured)

        # backends with breakable weak bonds check them after the relaxed measurement
        checked = getattr(b, "_measure_checked", None)
        return b._advance((lambda: checked(run)) if checked else run)

    b.quasi_static_step = quasi_static_step
    return statuses


def _recheck_kwargs(task: dict, fidelity: str, solver: str | None) -> dict:
    """The env kwargs of a re-check setting: the task's at ``fidelity``, with ``solver``
    at the DEM fidelities (None: the task's own) and none at the analytic one."""
    kw = {"fidelity": fidelity}
    if fidelity == "analytic":
        kw["solver"] = None
    elif solver is not None:
        kw["solver"] = solver
    return kw


def slow_program(task: dict) -> dict:
    """Env kwargs of the slow relaxation program for every increment of an episode
    (:data:`catomenv.bench.solver.REFERENCE` on the task's program: a 4x slower move, a 4x
    longer final approach, 10x tighter tolerances). Unlike the converged program, which
    refines each point from the history the env's program made, it also makes the
    history slowly: where the two part, the outcome of an event (a jam, a release)
    depends on the program's speed."""
    from catomenv.bench.solver import _reference_kwargs
    from catomenv.defaults import DEM_KWARGS

    own = {k: v for k, v in task["env_kwargs"].items() if k in DEM_KWARGS and k != "solver"}
    return _reference_kwargs(scene_of(task), own)


def recheck_settings(task: dict, fidelities) -> list[tuple[str, dict, bool]]:
    """(label, env kwargs, converged?) of every re-check setting of ``task``: the converged
    relaxation program at the task's fidelity; the relaxation env's fixed-increment
    program there when the task runs the implicit solver; the slow program
    (:func:`slow_program`); each other of ``fidelities`` plainly (the task's solver at a
    DEM fidelity)."""
    fid = task["env_kwargs"].get("fidelity", "analytic")
    own = task["env_kwargs"].get("solver", "relax")
    out = [(f"{fid} converged", _recheck_kwargs(task, fid, "relax"), True)]
    if fid != "analytic":
        if own != "relax":
            out.append((f"{fid} relax", _recheck_kwargs(task, fid, "relax"), False))
        out.append((f"{fid} slow", {**_recheck_kwargs(task, fid, "relax"),
                                    **slow_program(task)}, False))  # fmt: skip
    out += [(f, _recheck_kwargs(task, f, None), False) for f in fidelities if f != fid]
    if fid != "analytic":
        # the implicit solver on a finer path: every env step in n sub-increments (the
        # loading path converged in its increment where two n agree; a dead centre or a
        # reconnection can set the branch the structure continues on)
        for n, depth in task.get("recheck_substeps") or []:
            kw = {**_recheck_kwargs(task, fid, "implicit"), "implicit_substeps": n}
            label = f"{fid} implicit n={n}"
            if depth is not None:
                kw["implicit_max_depth"] = depth
                label += f" depth={depth}"
            out.append((label, kw, False))
    return out


def recheck(task: dict, trajectories: dict, fidelities, progress=print,
            labels=None) -> dict:  # fmt: skip
    """Re-run each recorded action trajectory with the converged program at the task's
    fidelity and plainly at the other settings (:func:`recheck_settings`).

    ``trajectories``: {policy: actions} or {policy: [actions of each seed's policy]}.
    Returns {setting: {policy: record}}: one episode's ``return``, ``steps``, ``force``,
    ``stroke_fraction``, ``wall_s`` and (converged) ``statuses``; for a list of
    trajectories, ``return`` is their mean, with ``std``, ``returns`` (one per seed),
    ``n``, the summed ``statuses`` and ``per_seed`` (the single records). ``labels``:
    only the settings of these labels (default all).
    """
    out = {}
    for label, kw, conv in recheck_settings(task, fidelities):
        if labels is not None and label not in labels:
            continue
        row = {}
        for name, actions in trajectories.items():
            many = bool(actions) and isinstance(actions[0], list)
            recs = []
            for acts in (actions if many else [actions]):
                rec = _replay(task, kw, conv, acts)
                recs.append(rec)
                if rec["return"] is not None:
                    progress(f"  recheck {task['name']} [{label}] {name}: {rec['return']:.4g}")
            row[name] = _pool(recs) if many else recs[0]
        out[label] = row
    return out


def _replay(task: dict, kw: dict, conv: bool, actions) -> dict:
    env = make_env(task, **kw)
    try:
        if env.action_space.shape[0] != len(actions[0]):
            return {"return": None, "note": "other module count"}
        st = use_converged_program(env) if conv else None
        ep = run_episode(env, Replay(actions), 0)
    finally:
        env.close()
    rec = {k: ep[k] for k in ("return", "steps", "force", "stroke_fraction", "end", "wall_s",
                              "cpu_s")}  # fmt: skip
    if st is not None:
        rec["statuses"] = {s: st.count(s) for s in sorted(set(st))}
    return rec


def _pool(recs: list[dict]) -> dict:
    """One re-check record of several seeds' episodes (see :func:`recheck`)."""
    vals = [r["return"] for r in recs if r["return"] is not None]
    if not vals:
        return {"return": None, "note": recs[0].get("note", ""), "per_seed": recs}
    st: dict = {}
    for r in recs:
        for k, v in (r.get("statuses") or {}).items():
            st[k] = st.get(k, 0) + v
    out = {**_stats(vals), "return": float(np.mean(vals)), "returns": vals, "per_seed": recs}
    if st:
        out["statuses"] = st
    return out


# --- training -----------------------------------------------------------------------------
def _task_named(cfg: dict, name: str) -> dict:
    return next(t for t in cfg["tasks"] if t["name"] == name)


def _model_task(cfg: dict, task: dict) -> dict:
    """The task whose trained models ``task`` evaluates: its ``models_from`` task (trained
    on another setting of the same env, e.g. the analytic fidelity, and run here zero-shot)
    or itself."""
    src = task.get("models_from")
    return _task_named(cfg, src) if src else task


def model_path(cfg: dict, task: dict, algo: str, seed: int) -> str:
    return os.path.join(cfg["models_dir"], _model_task(cfg, task)["name"], f"{algo}_s{seed}.zip")


def _algo_class(algo: str):
    from stable_baselines3 import PPO, SAC

    return {"ppo": PPO, "sac": SAC}[algo]


def slim_save(model, path: str) -> None:
    """Save an SB3 model for evaluation: the policy's weights with a fresh optimizer state
    (no Adam moments: a third of the size; the .ckpt.zip checkpoints keep the full state)."""
    pol = model.policy
    opts = [k for k in ("optimizer", "actor.optimizer", "critic.optimizer") if _has(pol, k)]
    for k in opts:
        owner, name = _owner(pol, k)
        old = getattr(owner, name)
        setattr(owner, name, type(old)(old.param_groups[0]["params"], **{
            key: v for key, v in old.defaults.items() if key != "params"}))  # fmt: skip
    if hasattr(model, "ent_coef_optimizer") and model.ent_coef_optimizer is not None:
        o = model.ent_coef_optimizer
        model.ent_coef_optimizer = type(o)(o.param_groups[0]["params"], **o.defaults)
    model.save(path)


def _has(obj, dotted):
    for part in dotted.split("."):
        if not hasattr(obj, part):
            return False
        obj = getattr(obj, part)
    return True


def _owner(obj, dotted):
    *head, last = dotted.split(".")
    for part in head:
        obj = getattr(obj, part)
    return obj, last


def train_model(task: dict, algo: str, seed: int, spec: dict, path: str,
                progress: bool = True, init_path: str | None = None) -> dict:  # fmt: skip
    """Train ``algo`` on ``task`` with ``seed``; save ``path`` (+ ``.curve.json``: the
    learning curve, env steps and wall time). Resumes from ``<path>.ckpt.zip``.
    ``init_path``: start from that trained model (the same seed's of the task the spec's
    ``init_from`` names; its weights and optimiser state, its step count reset to 0:
    ``total_timesteps`` counts the steps trained here)."""
    import torch
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.utils import set_random_seed

    from agents.train import make_single_vec_env

    torch.set_num_threads(1)  # small MLPs; 2 shared cores
    os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
    ckpt = path[:-4] + ".ckpt.zip"
    meta_path = path[:-4] + ".curve.json"
    set_random_seed(seed)
    kw = {**task["env_kwargs"], **spec["train_env_kwargs"]}
    import inspect

    # multi-agent: every agent of every copy is one row of SB3's batch, so SB3 counts
    # agent steps; total_timesteps, eval_every, checkpoint_every and the reported env steps
    # are env (scene) steps, SB3's count / n_agents
    scale = 1
    if task.get("multiagent"):
        from stable_baselines3.common.vec_env import VecMonitor

        from agents.train import make_multiagent_vec_env

        rows = "native" if spec["vec_env"] == "native" else "supersuit"
        venv = VecMonitor(make_multiagent_vec_env(scene_of(task), kw, spec["n_envs"], seed, rows))
        scale = venv.num_envs // spec["n_envs"]
    else:
        vkw = {}
        if "vec_env" in inspect.signature(make_single_vec_env).parameters:
            vkw["vec_env"] = spec["vec_env"]
        venv = make_single_vec_env(resolve_env_id(task["env_id"]), kw, spec["n_envs"], seed,
                                   **vkw)  # fmt: skip
    cls = _algo_class(algo)
    meta = {"curve": [], "train_curve": [], "wall_s": 0.0, "env_steps": 0}
    if os.path.exists(ckpt) and os.path.exists(meta_path):
        model = cls.load(ckpt, env=venv, device="cpu")
        with open(meta_path) as fh:
            meta = json.load(fh)
    elif init_path is not None:
        model = cls.load(init_path, env=venv, device="cpu")
        model.set_random_seed(seed)
        model.num_timesteps = 0
        meta["init_from"] = init_path
    else:
        model = cls("MlpPolicy", venv, seed=seed, verbose=0, device="cpu",
                    policy_kwargs=spec["policy_kwargs"] or None, **spec["algo_kwargs"])  # fmt: skip
    eval_env = make_env(task)
    fixed = P.Fixed()
    total = int(spec["total_timesteps"])
    t_start = time.perf_counter() - meta["wall_s"]

    class Curve(BaseCallback):
        def _on_step(self):
            n = self.num_timesteps // scale
            infos = self.locals.get("infos", [])
            # multi-agent: every agent's monitor sees the same shared-reward episode
            for inf in infos[::scale]:
                if "episode" in inf:
                    meta["train_curve"].append([n, float(inf["episode"]["r"])])
            if spec["eval_every"] and n // spec["eval_every"] > self._last_eval:
                self._last_eval = n // spec["eval_every"]
                ep = run_episode(eval_env, trained_policy(task, self.model, algo), 0)
                meta["curve"].append([n, ep["return"]])
                if progress:
                    print(f"    {task['name']} {algo} s{seed} {n}/{total}: "
                          f"{ep['return']:.4g}", flush=True)  # fmt: skip
            if n // spec["checkpoint_every"] > self._last_ckpt:
                self._last_ckpt = n // spec["checkpoint_every"]
                self.model.save(ckpt)
                meta["wall_s"], meta["env_steps"] = time.perf_counter() - t_start, n
                with open(meta_path, "w") as fh:
                    json.dump(meta, fh)
            return True

        def _on_training_start(self):
            n = self.model.num_timesteps // scale
            self._last_eval = n // spec["eval_every"] if spec["eval_every"] else 0
            self._last_ckpt = n // spec["checkpoint_every"]

    if not meta["curve"]:
        meta["curve"].append([0, run_episode(eval_env, trained_policy(task, model, algo),
                                             0)["return"]])  # fmt: skip
    meta["fixed_return"] = run_episode(eval_env, fixed, 0)["return"]
    left = total * scale - model.num_timesteps
    if left > 0:
        model.learn(total_timesteps=left, callback=Curve(), reset_num_timesteps=False)
    slim_save(model, path)
    meta["wall_s"] = time.perf_counter() - t_start
    meta["env_steps"] = int(model.num_timesteps // scale)
    if scale > 1:
        meta["agent_steps"] = int(model.num_timesteps)
    meta.update(algo=algo, seed=seed, spec={k: v for k, v in spec.items()}, task=task["name"])
    with open(meta_path, "w") as fh:
        json.dump(meta, fh)
    if os.path.exists(ckpt):
        os.remove(ckpt)
    venv.close()
    eval_env.close()
    return meta


# --- evaluation of a task ---------------------------------------------------------------
def _stats(values) -> dict:
    v = np.asarray(values, dtype=float)
    return {"mean": float(v.mean()), "std": float(v.std()), "n": int(v.size)}


def run_task(cfg: dict, task: dict, only=None, do_train=False, timesteps=None,
             n_seeds=None, do_recheck=True, progress=True, labels=None) -> dict:  # fmt: skip
    """Evaluate (and train) every policy of ``task``; returns the task's result dict.
    ``labels``: re-check only these settings (:func:`recheck_settings`), merged into the
    rows kept from before."""
    say = print if progress else (lambda *a, **k: None)
    env = make_env(task)
    u = env.unwrapped
    res = {
        "name": task["name"],
        "env_id": resolve_env_id(task["env_id"]),
        "env_kwargs": task["env_kwargs"],
        "fidelity": u.opts.fidelity,
        "n_active": int(u.n_active),
        "why": task.get("why", ""),
        "room": task.get("room", ""),
        "note": task.get("note", ""),
        "multiagent": task["multiagent"],
        "policies": {},
    }
    old = _load_task_result(cfg, task["name"]) or {}
    res["policies"].update(old.get("policies", {}))
    trajectories = {}
    for name in task["policies"]:
        if only and name not in only:
            continue
        t0 = time.perf_counter()
        if name in TRAINED:
            spec = train_spec(cfg, _model_task(cfg, task), name)
            if timesteps:
                spec["total_timesteps"] = int(timesteps)
            seeds = list(range(n_seeds or spec["seeds"]))
            eps, metas = [], []
            for s in seeds:
                path = model_path(cfg, task, name, s)
                meta_path = path[:-4] + ".curve.json"
                if do_train and not task.get("models_from") and not (
                        os.path.exists(path) and os.path.exists(meta_path)
                        and timesteps is None):  # fmt: skip
                    say(f"  train {task['name']} {name} seed {s}: "
                        f"{spec['total_timesteps']} steps")  # fmt: skip
                    src = spec.get("init_from")
                    init = model_path(cfg, _task_named(cfg, src), name, s) if src else None
                    train_model(task, name, s, spec, path, progress, init)
                if not os.path.exists(path):
                    continue
                model = _algo_class(name).load(path, device="cpu")
                ep = run_episode(env, trained_policy(task, model, name), 0, keep_actions=True)
                acts = ep.pop("actions")
                meta = {}
                if os.path.exists(meta_path):
                    with open(meta_path) as fh:
                        meta = json.load(fh)
                ep.update(model=path, train_env_steps=meta.get("env_steps"),
                          train_wall_s=meta.get("wall_s"), train_seed=s)  # fmt: skip
                eps.append(ep)
                metas.append(meta)
                trajectories.setdefault(name, []).append(acts)  # every seed re-checked
            if not eps:
                say(f"  {task['name']} {name}: no trained model (run with --train)")
                continue
            rec = {"kind": "trained", "episodes": eps, **_stats([e["return"] for e in eps])}
            rec["train_env_steps"] = [m.get("env_steps") for m in metas]
            rec["train_wall_s"] = [m.get("wall_s") for m in metas]
            rec["curves"] = [m.get("curve", []) for m in metas]
            rec["train_curves"] = [m.get("train_curve", []) for m in metas]
            rec["train_spec"] = {k: v for k, v in spec.items() if k != "seeds"}
        else:
            pol = P.make_scripted(name)
            seeds = [0] if pol.deterministic and not u.opts.random_start else list(
                range(task["seeds"]))  # fmt: skip
            eps = []
            for s in seeds:
                ep = run_episode(env, P.make_scripted(name), s, keep_actions=True)
                acts = ep.pop("actions")
                if s == seeds[0]:
                    trajectories[name] = acts
                eps.append(ep)
            rec = {"kind": "scripted", "episodes": eps, **_stats([e["return"] for e in eps])}
            rec["deterministic"] = bool(pol.deterministic)
        rec["eval_wall_s"] = time.perf_counter() - t0
        res["policies"][name] = rec
        say(f"  {task['name']} {name}: {rec['mean']:.4g} ± {rec['std']:.2g} (n={rec['n']})")
    env.close()
    fixed = res["policies"].get("fixed")
    if fixed:
        for rec in res["policies"].values():
            rec["ratio_to_fixed"] = (rec["mean"] / fixed["mean"]) if fixed["mean"] > 0 else None
    res["recheck"] = old.get("recheck")
    if task["recheck"] and do_recheck and "fixed" in res["policies"]:
        # the fixed rule's trajectory and every one that beats it; with --policies, the
        # new trajectories are re-checked and merged into the rows kept from before
        f_ret = res["policies"]["fixed"]["mean"]
        chosen = {n: a for n, a in trajectories.items() if n == "fixed" or n in TRAINED
                  or res["policies"][n]["mean"] > f_ret}  # fmt: skip
        if "fixed" not in chosen and not res["recheck"]:
            ep = run_episode(make_env(task), P.Fixed(), 0, keep_actions=True)
            chosen["fixed"] = ep["actions"]
        if chosen:
            fids = task.get("recheck_fidelities") or ["rigid-frames", "elastic", "analytic"]
            new = recheck(task, chosen, fids, progress=say, labels=labels)
            keep = "fixed" not in chosen or labels is not None
            merged = dict(res["recheck"] or {}) if keep else {}
            for label, row in new.items():
                merged[label] = {**merged.get(label, {}), **row}
            res["recheck"] = merged
    return res


def _task_json(cfg, name):
    return os.path.join(cfg["results_dir"], f"{name}.json")


def _load_task_result(cfg, name):
    p = _task_json(cfg, name)
    if os.path.exists(p):
        with open(p) as fh:
            return json.load(fh)
    return None


# --- report -------------------------------------------------------------------------------
def _fmt(rec) -> str:
    if rec is None:
        return "—"
    s = f"{rec['mean']:.3g}"
    if rec["n"] > 1:
        s += f" ± {rec['std']:.2g}"
    return s + f" ({rec['n']})"


def _hand_coded(pols: dict):
    best = None
    for name, rec in pols.items():
        if rec["kind"] == "scripted" and name not in ("fixed", "random", "greedy"):
            if best is None or rec["mean"] > best[1]["mean"]:
                best = (name, rec)
    return best


#: A converged re-check counts as verified only if at most this fraction of its points ended
#: in ``budget`` or ``indeterminate`` (catomenv.measure.adaptive statuses).
UNVERIFIED_FRACTION = 0.1


def unverified(rec: dict) -> bool:
    """True if a re-check episode's points are not mostly converged: more than
    :data:`UNVERIFIED_FRACTION` of them ended in ``budget`` or ``indeterminate``."""
    st = rec.get("statuses") or {}
    n = sum(st.values())
    bad = st.get("budget", 0) + st.get("indeterminate", 0)
    return n > 0 and bad > UNVERIFIED_FRACTION * n


def _survives(task_res: dict) -> str:
    """The re-check in one cell: per setting the fixed rule's return and each other
    policy's, marked + where it still beats the fixed rule, - where it does not, and ?
    where the converged program left too many of either episode's points unconverged
    (:func:`unverified`) for the comparison to count."""
    rc = task_res.get("recheck")
    if not rc:
        return ""
    own = {n: v["mean"] for n, v in task_res["policies"].items()}
    parts = []
    for label, row in rc.items():
        vals = {n: v.get("return") for n, v in row.items()}
        if all(v is not None and own.get(n) == v for n, v in vals.items()):
            parts.append(f"{label}: identical to the task's own run")
            continue
        f = vals.get("fixed")
        cells = [f"fixed {f:.3g}" if f is not None else "fixed —"]
        for n, v in vals.items():
            if n == "fixed" or v is None:
                continue
            mark = "+" if f is not None and v > f else "-"
            if (mark == "+" and unverified(row[n])) or unverified(row.get("fixed", {})):
                mark = "?"  # the comparison rests on points the program could not converge
            rec = row[n]
            if "returns" in rec:  # every seed's policy re-checked: mean ± std (seeds), and
                # how many of them beat the fixed rule there
                above = sum(1 for x in rec["returns"] if f is not None and x > f)
                cells.append(f"{n} {v:.3g} ± {rec['std']:.2g} ({rec['n']}; {above}/{rec['n']} "
                             f"above fixed) {mark}")  # fmt: skip
            else:
                cells.append(f"{n} {v:.3g} {mark}")
        parts.append(f"{label}: " + ", ".join(cells))
    return "; ".join(parts)


def report_markdown(cfg: dict, results: list[dict], meta: dict) -> str:
    cols = ["fixed", "random", "hand-coded", "greedy", "ppo", "sac"]
    lines = [f"# {cfg['title']}", ""]
    if cfg.get("intro"):
        lines += [cfg["intro"].strip(), ""]
    lines += [
        "Return per episode (sum of rewards; mean ± std over seeds, the count in brackets: "
        "trained policies are one deterministic evaluation episode per training seed; "
        "deterministic scripted policies one episode). Ratio = best non-greedy policy / "
        "fixed. Greedy is the one-step look-ahead, an upper reference that needs a copy of "
        "the env per candidate.",
        "",
        "| task | fidelity | " + " | ".join(cols) + " | best / fixed | re-check (+ beats fixed, "
        f"- does not, ? more than {UNVERIFIED_FRACTION:.0%} of its points unconverged) |",
        "|---|---|" + "---|" * len(cols) + "---|---|",
    ]
    for r in results:
        pols = r["policies"]
        cells = []
        hc = _hand_coded(pols)
        for c in cols:
            if c == "hand-coded":
                cells.append(f"{_fmt(hc[1])} {hc[0]}" if hc else "—")
            else:
                cells.append(_fmt(pols.get(c)))
        fx = pols.get("fixed")
        cand = [(n, v) for n, v in pols.items() if n not in ("fixed", "greedy")]
        ratio = "—"
        if fx and cand:
            n, v = max(cand, key=lambda kv: kv[1]["mean"])
            ratio = (
                f"{v['mean'] / fx['mean']:.2f} ({n})"
                if fx["mean"] > 0
                else f"{v['mean'] - fx['mean']:+.3g} ({n}; difference, fixed <= 0)"
            )
        lines.append(f"| {r['name']} | {r['fidelity']} | " + " | ".join(cells)
                     + f" | {ratio} | {_survives(r) or '— (rigid model)'} |")  # fmt: skip
    lines += ["", "## Tasks", ""]
    for r in results:
        lines += [f"### {r['name']}", "", f"`{r['env_id']}` `{json.dumps(r['env_kwargs'])}`, "
                  f"{r['n_active']} active modules"
                  + (" = agents: multi-agent (PettingZoo parallel view, local observations; "
                     "ppo is one parameter-shared policy, evaluated in the Gymnasium env, so "
                     "the return is the shared reward summed over the episode, as in every "
                     "other row)." if r.get("multiagent") else "."), ""]  # fmt: skip
        if r.get("why"):
            lines += [f"*Why:* {r['why'].strip()}", ""]
        if r.get("room"):
            lines += [f"*Room for learning:* {r['room'].strip()}", ""]
        lines += ["| policy | return | ratio to fixed | force/module (tau/r) | stroke reached "
                  "| steps | env steps to train | train wall (s) | wall (s) |",
                  "|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
        for name, v in r["policies"].items():
            eps = v["episodes"]
            ratio = v.get("ratio_to_fixed")
            tr_steps = v.get("train_env_steps")
            tr_wall = v.get("train_wall_s")
            lines.append(
                f"| {name} | {_fmt(v)} | {'—' if ratio is None else f'{ratio:.2f}'} | "
                f"{np.mean([e['force'] for e in eps]):.3g} | "
                f"{np.mean([e['stroke_fraction'] for e in eps]):.2f} | "
                f"{np.mean([e['steps'] for e in eps]):.0f} | "
                f"{'—' if not tr_steps else ', '.join(str(x) for x in tr_steps)} | "
                f"{'—' if not tr_wall else ', '.join(f'{x:.0f}' for x in tr_wall if x)} | "
                f"{v.get('eval_wall_s', 0):.1f} |"
            )
        if r.get("recheck"):
            # one column per policy in any row (a row may lack one: "—" there)
            cols = list(dict.fromkeys(k for row in r["recheck"].values() for k in row))
            lines += ["", "Re-check (the same action trajectories, open loop):", "",
                      "| setting | " + " | ".join(cols) + " |",
                      "|---|" + "---|" * len(cols)]  # fmt: skip
            for label, row in r["recheck"].items():
                cells = []
                for v in (row.get(k, {}) for k in cols):
                    if v.get("return") is None:
                        cells.append(v.get("note", "—"))
                        continue
                    c = f"{v['return']:.4g}"
                    if "returns" in v:
                        c += f" ± {v['std']:.2g} ({v['n']} seeds)"
                    if v.get("statuses"):
                        c += " [" + ", ".join(f"{k} {n}" for k, n in v["statuses"].items()) + "]"
                    cells.append(c)
                lines.append(f"| {label} | " + " | ".join(cells) + " |")
        if r.get("note"):
            lines += ["", r["note"].strip()]
        lines += [""]
        if any(v.get("curves") for v in r["policies"].values()):
            lines += [f"![learning curves]({os.path.basename(cfg['results_dir'])}/"
                      f"{r['name']}_curve.png)", ""]  # fmt: skip
    cmds = [c for r in results for c in r.get("commands", [])]
    lines += [
        "## Reproduce",
        "",
        f"Report generated at commit `{meta.get('commit', '?')}`, {meta.get('created', '?')} "
        f"UTC, by `{meta.get('command', '')}`. The runs behind the numbers (each task's JSON "
        "keeps its own, in order):",
        "",
        "```",
        *dict.fromkeys(cmds),
        "```",
        "",
    ]
    return "\n".join(lines)


def plot_curves(cfg: dict, r: dict) -> str | None:
    curves = {n: v["curves"] for n, v in r["policies"].items() if v.get("curves")}
    if not curves:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.6))
    for j, (name, cs) in enumerate(curves.items()):
        col = f"C{j}"
        train = r["policies"][name].get("train_curves") or [[]] * len(cs)
        for k, (c, tc) in enumerate(zip(cs, train)):
            if len(c) > 1:
                a = np.asarray(c, dtype=float)
                ax.plot(a[:, 0], a[:, 1], color=col, alpha=0.5, lw=1,
                        label=f"{name} (deterministic, per seed)" if k == 0 else None)  # fmt: skip
            elif tc:  # no periodic evaluation (DEM): the training episodes' returns
                a = np.asarray(tc, dtype=float)
                ax.plot(a[:, 0], a[:, 1], ".", color=col, alpha=0.6, ms=3,
                        label=f"{name} (training episodes)" if k == 0 else None)  # fmt: skip
    for name, ls in (("fixed", "--"), ("greedy", ":")):
        if name in r["policies"]:
            ax.axhline(r["policies"][name]["mean"], color="k", ls=ls, lw=1, label=name)
    ax.set_xlabel("env steps")
    ax.set_ylabel("return per episode")
    ax.set_title(r["name"], fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    path = os.path.join(cfg["results_dir"], f"{r['name']}_curve.png")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_report(cfg: dict, command: str) -> dict:
    """Rebuild the JSON and Markdown report from the per-task result files; a task's prose
    (``why``, ``room``, ``note``) is the config's, the numbers the results'."""
    results = []
    for t in cfg["tasks"]:
        x = _load_task_result(cfg, t["name"])
        if x:
            results.append({**x, **{k: t.get(k, "") for k in ("why", "room", "note")}})
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                                text=True, check=False).stdout.strip()  # fmt: skip
    except OSError:
        commit = "?"
    meta = {"commit": commit, "created": time.strftime("%Y-%m-%d %H:%M", time.gmtime()),
            "command": command}  # fmt: skip
    for r in results:
        plot_curves(cfg, r)
    doc = {"schema_version": SCHEMA_VERSION, "title": cfg["title"], **meta, "tasks": results}
    os.makedirs(os.path.dirname(cfg["out_json"]) or ".", exist_ok=True)
    with open(cfg["out_json"], "w") as fh:
        json.dump(doc, fh, indent=1)
    with open(cfg["out_md"], "w") as fh:
        fh.write(report_markdown(cfg, results, meta))
    return doc


def main(argv=None) -> int:
    from catomenv.errors import CatomenvError

    p = argparse.ArgumentParser(description="RL benchmark: trained vs the paper's fixed rules")
    p.add_argument("config", help="benchmark YAML, e.g. configs/rl_benchmark.yaml")
    p.add_argument("--tasks", default=None, help="comma-separated task names (default all)")
    p.add_argument("--policies", default=None, help="comma-separated policies (default all)")
    p.add_argument("--train", action="store_true", help="train trained policies that are "
                   "missing (with --timesteps: retrain)")  # fmt: skip
    p.add_argument("--timesteps", type=int, default=None, help="override total_timesteps")
    p.add_argument("--seeds", type=int, default=None, help="override the training seeds")
    p.add_argument("--report-only", action="store_true", help="only rebuild the report")
    p.add_argument("--no-recheck", action="store_true", help="skip the DEM re-checks")
    p.add_argument("--recheck-settings", default=None,
                   help="comma-separated re-check labels to (re)compute, e.g. 'rigid-frames "
                        "implicit n=512'; the other rows are kept from the last run")  # fmt: skip
    p.add_argument("--no-progress", action="store_true")
    a = p.parse_args(argv)
    command = "python -m agents.benchmark " + " ".join(argv if argv is not None else sys.argv[1:])
    try:
        cfg = load_config(a.config)
        names = a.tasks.split(",") if a.tasks else [t["name"] for t in cfg["tasks"]]
        known = {t["name"]: t for t in cfg["tasks"]}
        bad = [n for n in names if n not in known]
        if bad:
            from catomenv.errors import ConfigError

            raise ConfigError(f"--tasks {bad} unknown; the config has {sorted(known)}")
        os.makedirs(cfg["results_dir"], exist_ok=True)
        if not a.report_only:
            only = set(a.policies.split(",")) if a.policies else None
            labels = (set(x.strip() for x in a.recheck_settings.split(","))
                      if a.recheck_settings else None)  # fmt: skip
            for n in names:
                print(f"task {n}", flush=True)
                res = run_task(cfg, known[n], only, a.train, a.timesteps, a.seeds,
                               not a.no_recheck, not a.no_progress, labels)  # fmt: skip
                prev = (_load_task_result(cfg, n) or {}).get("commands", [])
                res["commands"] = [*prev, command]
                with open(_task_json(cfg, n), "w") as fh:
                    json.dump(res, fh, indent=1)
        write_report(cfg, command)
    except CatomenvError as exc:
        print(f"benchmark: error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {cfg['out_md']} and {cfg['out_json']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
