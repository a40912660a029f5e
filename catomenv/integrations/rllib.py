"""RLlib (Ray 2.61, new API stack) on the catomenv envs: ``pip install 'catomenv[rllib]'``.

What plain RLlib gets wrong on these envs, and what this module does about it:

* **Vectorisation.** RLlib asks its env creator for ``num_envs`` copies at once when
  ``gym_env_vectorize_mode="vector_entry_point"``; :func:`make_env` then returns the
  native vector env (all copies in one Numba call; 12.9k env steps/s per runner with 64
  copies here, against ~1e3 through Gymnasium's sync vectorisation; at the DEM fidelities
  :class:`catomenv.envs.dem_vector.DEMVectorEnv` in the runner's process, ``workers=0``
  unless ``env_kwargs`` says otherwise: the runners are the processes), and
  Gymnasium's sync vector env for a fidelity without a native one.
* **Seeds.** RLlib seeds env runner ``w`` with ``seed + w`` and a vector env seeds copy
  ``i`` with ``seed + i``, so runners share seeds. Here copy ``i`` of runner ``w`` is
  seeded ``seed + w * num_envs_per_env_runner + i`` (single- and multi-agent), so no two
  copies of one training run share a seed.
* **Multi-agent.** :class:`CatomMultiAgentEnv` is the PettingZoo view
  (:func:`catomenv.parallel_env`) as an RLlib ``MultiAgentEnv`` with a fixed agent order
  (the backend's module order; RLlib's ``ParallelPettingZooEnv`` takes it from a set) and
  per-agent ``observation_spaces`` / ``action_spaces``. Every agent gets the env's shared
  reward, so **RLlib's multi-agent episode return is the shared return summed over the
  agents**: n_active times the single-agent return of the same episode (``train`` also
  reports it per agent).
  Not batched (unlike SB3's :class:`catomenv.integrations.sb3.NativeMultiAgentVecEnv`):
  RLlib's multi-agent env runner vectorises only by ``gym_env_vectorize_mode="sync"``
  (a Python loop over copies of this env, agent dicts per copy), and the env is not where
  the time goes: multi-agent PPO on RLlib ran 37-53 env steps/s here (README), the
  parallel env alone ~3e3 (``agents/bench_multiagent.py``, SuperSuit rows), so the env is
  ~1-2 % of RLlib's loop at the analytic fidelity and a batched one would not speed it up.
* **Slow scenes.** RLlib drops a runner's samples after ``sample_timeout_s = 60`` s,
  which a DEM scene with many agents exceeds in one fragment (a 48-agent square stopped
  after one iteration); here the default waits for the fragment (``None``) and the
  fragment length follows the batch (``"auto"``).
* **Threads.** Numba ignores the ``OMP_NUM_THREADS`` that Ray sets for an env runner; the
  creators limit Numba's threads to the runner's CPUs.

Use :func:`ppo_config` (or :func:`algo_config` for SAC) and ``.build_algo()``, or
:func:`train` with an ``agents/train.py`` YAML (``engine: rllib``).
"""

from __future__ import annotations

import os
import sys
import time

import gymnasium as gym

try:
    import ray
    from ray.rllib.env.multi_agent_env import MultiAgentEnv
    from ray.tune.registry import register_env
except ImportError as exc:  # pragma: no cover - only without the extra
    raise ImportError(
        "catomenv.integrations.rllib needs RLlib: pip install 'catomenv[rllib]'"
    ) from exc

from ..errors import ConfigError

#: names the creators are registered under (:func:`register`)
SINGLE_AGENT_ENV = "catomenv-single-agent"
MULTI_AGENT_ENV = "catomenv-multi-agent"
#: env_config keys understood by the creators
ENV_CONFIG_KEYS = (
    "env_id", "scene", "env_kwargs", "seed", "num_envs_per_env_runner", "numba_threads",
)  # fmt: skip


def _limit_threads(env_config) -> None:
    from ..sweep.worker import limit_numba_threads

    limit_numba_threads(env_config.get("numba_threads"))


def _check_env_config(env_config) -> None:
    from ..validation import check_keys

    check_keys("the RLlib env_config", [k for k in env_config if k != "num_envs"], ENV_CONFIG_KEYS)


class SeedShift(gym.Wrapper):
    """Add ``shift`` to every seed passed to ``reset`` (one copy of a runner's sync vector
    env: copy ``i`` of runner ``w`` gets ``seed + w + i + shift``, ``shift = w * (k - 1)``)."""

    def __init__(self, env, shift: int):
        super().__init__(env)
        self.shift = int(shift)

    def reset(self, *, seed=None, options=None):
        return self.env.reset(seed=None if seed is None else seed + self.shift, options=options)


class RunnerSeeds(gym.vector.VectorWrapper):
    """A runner's vector env of ``k`` copies, reset by RLlib with ``base + w``, reseeded as
    ``base + w * k`` (copies ``+ i``), so runners do not overlap. ``base`` is the training
    seed (``env_config["seed"]``, set by :func:`ppo_config`)."""

    def __init__(self, env, base_seed: int | None):
        super().__init__(env)
        self.base_seed = base_seed

    def reset(self, *, seed=None, options=None):
        if isinstance(seed, int) and self.base_seed is not None:
            seed = self.base_seed + (seed - self.base_seed) * self.num_envs
        return self.env.reset(seed=seed, options=options)


def make_env(env_config):
    """RLlib single-agent creator: ``env_config["env_id"]`` with ``env_config["env_kwargs"]``.

    With ``num_envs`` in ``env_config`` (RLlib's ``vector_entry_point`` mode) a vector env
    of that many copies: the native one where the fidelity has it, else Gymnasium's sync
    vector env; seeds per :class:`RunnerSeeds`. Without, one env (seeds per
    :class:`SeedShift`).
    """
    import catomenv  # noqa: F401 - registers the ids in this (runner) process

    _check_env_config(env_config)
    _limit_threads(env_config)
    env_id = env_config.get("env_id")
    if not env_id:
        raise ConfigError("the RLlib env_config needs env_id, e.g. catomenv/PumpActuator-v1")
    kwargs = dict(env_config.get("env_kwargs") or {})
    if "num_envs" not in env_config:
        w = int(getattr(env_config, "worker_index", 0) or 0)
        k = int(env_config.get("num_envs_per_env_runner", 1))
        return SeedShift(gym.make(env_id, **kwargs), w * (k - 1))
    n = int(env_config["num_envs"])
    from ..envs.dem_vector import DEM_FIDELITIES

    if kwargs.get("fidelity") in DEM_FIDELITIES:
        kwargs.setdefault("workers", 0)  # RLlib's env runners are the processes
    try:
        venv = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kwargs)
    except ConfigError:  # no native vector env for this fidelity
        venv = gym.make_vec(env_id, num_envs=n, vectorization_mode="sync", **kwargs)
    return RunnerSeeds(venv, env_config.get("seed"))


class CatomMultiAgentEnv(MultiAgentEnv):
    """The PettingZoo view of a scene as an RLlib ``MultiAgentEnv`` (module docstring).

    ``env_config``: ``scene`` ("square" | "pump" | "primitive"), ``env_kwargs`` (the
    Gymnasium env's kwargs), ``num_envs_per_env_runner`` (for the seed offset). Agents
    ``catom_0 .. catom_{n-1}`` in module order; each sees ``Box(-1, 1, (14,))`` and acts
    with ``Box(-1, 1, (2,))``; all share the env's reward.
    """

    def __init__(self, env_config=None):
        super().__init__()
        import catomenv

        env_config = env_config if env_config is not None else {}
        _check_env_config(env_config)
        _limit_threads(env_config)
        self.par_env = catomenv.parallel_env(
            env_config.get("scene", "pump"), **dict(env_config.get("env_kwargs") or {})
        )
        self.possible_agents = list(self.par_env.possible_agents)
        self.agents = list(self.possible_agents)
        self.observation_spaces = {a: self.par_env.observation_space(a) for a in self.agents}
        self.action_spaces = {a: self.par_env.action_space(a) for a in self.agents}
        w = int(getattr(env_config, "worker_index", 0) or 0)
        k = int(env_config.get("num_envs_per_env_runner", 1))
        self.seed_shift = w * (k - 1)  # copy i of runner w: seed + w + i -> seed + w k + i

    def reset(self, *, seed=None, options=None):
        obs, infos = self.par_env.reset(
            seed=None if seed is None else seed + self.seed_shift, options=options
        )
        self.agents = list(self.par_env.agents)
        return obs, infos

    def step(self, action_dict):
        obs, rew, term, trunc, infos = self.par_env.step(action_dict)
        term["__all__"] = all(term.values())
        trunc["__all__"] = all(trunc.values())
        self.agents = list(self.par_env.agents)
        return obs, rew, term, trunc, infos

    def render(self):
        return self.par_env.render()

    def close(self):
        self.par_env.close()


def register() -> None:
    """Register :func:`make_env` and :class:`CatomMultiAgentEnv` with Ray Tune under
    :data:`SINGLE_AGENT_ENV` and :data:`MULTI_AGENT_ENV` (idempotent)."""
    register_env(SINGLE_AGENT_ENV, make_env)
    register_env(MULTI_AGENT_ENV, lambda cfg: CatomMultiAgentEnv(cfg))


#: SB3 constructor kwargs of agents/train.py configs -> RLlib training() kwargs (PPO)
PPO_KWARGS = {
    "batch_size": "minibatch_size",
    "n_epochs": "num_epochs",
    "learning_rate": "lr",
    "gamma": "gamma",
    "gae_lambda": "lambda_",
    "ent_coef": "entropy_coeff",
    "clip_range": "clip_param",
    "vf_coef": "vf_loss_coeff",
    "max_grad_norm": "grad_clip",
}
#: ... (SAC); ``learning_rate`` sets the actor, critic and temperature rates
SAC_KWARGS = {
    "batch_size": "train_batch_size_per_learner",
    "gamma": "gamma",
    "tau": "tau",
    "learning_starts": "num_steps_sampled_before_learning_starts",
}
#: defaults of the runner side (see the module docstring)
RUNNER_DEFAULTS = {
    "num_env_runners": 0,
    "sample_timeout_s": None,
    "rollout_fragment_length": "auto",
    "num_cpus_per_env_runner": 1,
}
#: keys of the ``rllib:`` section of an agents/train.py config
RLLIB_KEYS = (*RUNNER_DEFAULTS, "num_envs_per_env_runner", "address", "num_cpus")


def _hidden(policy_kwargs: dict) -> list[int]:
    arch = (policy_kwargs or {}).get("net_arch", [64, 64])
    if isinstance(arch, dict):  # SB3 dict(pi=[...], vf=[...]): RLlib shares one size
        arch = arch.get("pi", [64, 64])
    extra = sorted(set(policy_kwargs or {}) - {"net_arch"})
    if extra:
        raise ConfigError(f"policy_kwargs {extra} have no RLlib equivalent; allowed: net_arch")
    return [int(h) for h in arch]


def algo_config(
    algo: str = "ppo",
    *,
    env_id: str | None = None,
    scene: str | None = None,
    env_kwargs: dict | None = None,
    multi_agent: bool = False,
    n_envs: int = 4,
    seed: int = 0,
    n_steps: int | None = None,
    algo_kwargs: dict | None = None,
    policy_kwargs: dict | None = None,
    rllib: dict | None = None,
    rl_module_spec=None,
):
    """An RLlib ``AlgorithmConfig`` (PPO or SAC) for a catomenv env, with this module's
    creators, seeds and runner defaults; arguments as in an ``agents/train.py`` config
    (SB3 names in ``algo_kwargs``, mapped by :data:`PPO_KWARGS` / :data:`SAC_KWARGS`;
    ``n_steps`` per copy and per iteration, PPO). ``rllib`` overrides
    :data:`RUNNER_DEFAULTS` and sets ``num_envs_per_env_runner`` (default ``n_envs``).
    Multi-agent: one policy ``shared`` for every agent (parameter sharing), PPO only.
    ``rl_module_spec``: an RLlib ``RLModuleSpec`` replacing the default MLP module (the
    shared policy's with ``multi_agent``; e.g. :func:`agents.percatom.rllib_module_spec`,
    the neighbourhood encoder on ``env_kwargs["observation"]="local"``); its spaces are
    filled in from the env, ``policy_kwargs`` must then be empty.
    """
    from ray.rllib.core.rl_module.default_model_config import DefaultModelConfig

    from ..validation import check_choice, check_keys

    register()
    algo = check_choice("algo", algo, ("ppo", "sac"))
    rl = {**RUNNER_DEFAULTS, **(rllib or {})}
    check_keys("the rllib section", rl, RLLIB_KEYS)
    rl.pop("address", None)
    rl.pop("num_cpus", None)
    k = int(rl.pop("num_envs_per_env_runner", n_envs))
    env_config = {"env_kwargs": dict(env_kwargs or {}), "seed": int(seed),
                  "num_envs_per_env_runner": k}  # fmt: skip
    if multi_agent:
        if algo != "ppo":
            raise ConfigError("multi-agent training on RLlib supports algo: ppo only")
        env_config["scene"] = scene or "pump"
        env_name, mode = MULTI_AGENT_ENV, "sync"
    else:
        if not env_id:
            raise ConfigError("env_id is required for single-agent training")
        env_config["env_id"] = env_id
        env_name, mode = SINGLE_AGENT_ENV, "vector_entry_point"
    ak = dict(algo_kwargs or {})
    names = PPO_KWARGS if algo == "ppo" else SAC_KWARGS
    extra = {"n_steps"} if algo == "ppo" else {"learning_rate"}
    unknown = sorted(set(ak) - set(names) - extra)
    if unknown:
        raise ConfigError(
            f"algo_kwargs {unknown} have no RLlib {algo.upper()} equivalent; "
            f"allowed: {sorted(names)}"
        )
    training: dict = {}
    if algo == "ppo":
        from ray.rllib.algorithms.ppo import PPOConfig

        cfg = PPOConfig()
        n_steps = int(ak.pop("n_steps", n_steps or 256))
        runners = max(int(rl["num_env_runners"]), 1)
        training["train_batch_size_per_learner"] = n_steps * k * runners
    else:
        from ray.rllib.algorithms.sac import SACConfig

        cfg = SACConfig()
        lr = ak.pop("learning_rate", None)
        if lr is not None:
            training.update(actor_lr=lr, critic_lr=lr, alpha_lr=lr)
    training.update({names[key]: v for key, v in ak.items()})
    cfg = (
        cfg.environment(env_name, env_config=env_config)
        .env_runners(num_envs_per_env_runner=k, gym_env_vectorize_mode=mode, **rl)
        .training(**training)
        .debugging(seed=int(seed))
        .reporting(metrics_num_episodes_for_smoothing=20)
    )
    if rl_module_spec is None:
        cfg = cfg.rl_module(model_config=DefaultModelConfig(fcnet_hiddens=_hidden(policy_kwargs)))
    else:
        if policy_kwargs:
            raise ConfigError(f"policy_kwargs {sorted(policy_kwargs)} with rl_module_spec: "
                              "the module spec sets the model; give one of them")
        if multi_agent:
            from ray.rllib.core.rl_module.multi_rl_module import MultiRLModuleSpec

            rl_module_spec = MultiRLModuleSpec(rl_module_specs={"shared": rl_module_spec})
        cfg = cfg.rl_module(rl_module_spec=rl_module_spec)
    if multi_agent:
        cfg = cfg.multi_agent(
            policies={"shared"}, policy_mapping_fn=lambda agent_id, episode, **kw: "shared"
        )
    return cfg


def ppo_config(**kwargs):
    """:func:`algo_config` with ``algo="ppo"``."""
    return algo_config("ppo", **kwargs)


def _init_ray(rl: dict) -> bool:
    """Start or join Ray for training; True if this call started it."""
    if ray.is_initialized():
        return False
    address = rl.get("address") or os.environ.get("RAY_ADDRESS") or None
    kw = {"include_dashboard": False, "logging_level": "warning"}
    if address is None and rl.get("num_cpus"):
        kw["num_cpus"] = int(rl["num_cpus"])
    ray.init(address=address or "local", **kw)
    return True


def sampled_steps(result: dict) -> int:
    """Env steps sampled so far, from one ``algo.train()`` result (top level or under
    ``env_runners``, by RLlib version)."""
    er = result.get("env_runners", {})
    return int(result.get("num_env_steps_sampled_lifetime",
                          er.get("num_env_steps_sampled_lifetime", 0)))  # fmt: skip


def train(cfg: dict, progress: bool = True) -> tuple[list[dict], str]:
    """Train per an ``agents/train.py`` config dict (``engine: rllib``); return (the rows of
    progress.csv, the checkpoint directory).

    Iterates ``algo.train()`` until ``total_timesteps`` env steps are sampled; writes
    ``<out>/rllib_checkpoint`` (``Algorithm.from_checkpoint``) and ``<out>/progress.csv``
    (iteration, env steps, episode return mean and, multi-agent, per agent, time s).
    """
    import csv

    from tqdm import tqdm

    rl = dict(cfg.get("rllib") or {})
    started = _init_ray(rl)
    multi = bool(cfg.get("multiagent"))
    ac = algo_config(
        cfg.get("algo", "ppo"),
        env_id=cfg.get("env_id"),
        scene=cfg.get("scene"),
        env_kwargs=cfg.get("env_kwargs"),
        multi_agent=multi,
        n_envs=cfg.get("n_envs", 4),
        seed=cfg.get("seed", 0),
        algo_kwargs=cfg.get("algo_kwargs"),
        policy_kwargs=cfg.get("policy_kwargs"),
        rllib=rl,
    )
    n_agents = 1
    if multi:
        probe = CatomMultiAgentEnv({"scene": cfg.get("scene", "pump"),
                                    "env_kwargs": cfg.get("env_kwargs") or {}})  # fmt: skip
        n_agents = len(probe.possible_agents)
        probe.close()
    os.makedirs(cfg["out"], exist_ok=True)
    total = int(cfg["total_timesteps"])
    algo = ac.build_algo()
    rows: list[dict] = []
    t0 = time.perf_counter()
    bar = tqdm(total=total, unit="step", disable=not progress, file=sys.stderr)
    fh = open(os.path.join(cfg["out"], "progress.csv"), "w", newline="")
    fields = ["iteration", "env_steps", "episode_return_mean", "return_per_agent", "time_s"]
    log = csv.DictWriter(fh, fieldnames=fields)
    log.writeheader()
    try:
        steps = 0
        while steps < total:
            res = algo.train()
            er = res.get("env_runners", {})
            steps = sampled_steps(res)
            ret = float(er.get("episode_return_mean", float("nan")))
            rows.append({"iteration": res["training_iteration"], "env_steps": steps,
                         "episode_return_mean": ret, "return_per_agent": ret / n_agents,
                         "time_s": time.perf_counter() - t0})  # fmt: skip
            log.writerow(rows[-1])  # as it goes: a killed run keeps its curve
            fh.flush()
            bar.n = min(steps, total)
            bar.refresh()
        path = os.path.abspath(os.path.join(cfg["out"], "rllib_checkpoint"))
        algo.save_to_path(path)
    finally:
        bar.close()
        fh.close()
        algo.stop()
        if started:
            ray.shutdown()
    return rows, path


class CheckpointPolicy:
    """A policy of an RLlib checkpoint (``Algorithm.save_to_path``, e.g. :func:`train`'s
    ``<out>/rllib_checkpoint``) with Stable-Baselines3's ``predict``, for evaluation
    loops written for SB3 models (``agents/evaluate.py``: ``rllib:PATH``).

    ``predict(obs, deterministic=True)`` runs the RLModule's ``forward_inference`` on one
    observation (or a batch, e.g. the rows of a parameter-shared multi-agent policy), takes
    the deterministic action of its action distribution (a Gaussian's mean) or samples
    it, and maps it as RLlib's env runner does: with ``normalize_actions`` (RLlib's
    default, the checkpoint's setting is read) from [-1, 1] onto the action space, else
    clipped to it where ``clip_actions``. Checkpoints whose env-to-module connector holds a
    state (an observation filter) are refused: the module alone would see other inputs.
    """

    def __init__(self, path: str, policy_id: str | None = None):
        import pickle

        from ray.rllib.core.rl_module.rl_module import RLModule

        root = self.checkpoint_dir(path)
        mods = os.path.join(root, "learner_group", "learner", "rl_module")
        ids = sorted(d for d in os.listdir(mods) if os.path.isdir(os.path.join(mods, d)))
        if policy_id is None:
            policy_id = next((p for p in ("default_policy", "shared") if p in ids),
                             ids[0] if len(ids) == 1 else None)  # fmt: skip
        if policy_id not in ids:
            raise ConfigError(f"policy_id = {policy_id!r} not in the checkpoint {root}; "
                              f"allowed: {ids}")  # fmt: skip
        conn = os.path.join(root, "env_runner", "env_to_module_connector", "state.pkl")
        if os.path.exists(conn):
            with open(conn, "rb") as fh:
                if pickle.load(fh):
                    raise ConfigError(f"{root}: the env-to-module connector has a state (an "
                                      "observation filter); not supported by "
                                      "CheckpointPolicy")  # fmt: skip
        with open(os.path.join(root, "class_and_ctor_args.pkl"), "rb") as fh:
            conf = pickle.load(fh)["ctor_args_and_kwargs"][0][0]
        self.normalize_actions = bool(conf.get("normalize_actions", True))
        self.clip_actions = bool(conf.get("clip_actions", False))
        self.policy_id = policy_id
        self.module = RLModule.from_checkpoint(os.path.join(mods, policy_id))
        self.module.eval()
        self.observation_space = self.module.observation_space
        self.action_space = self.module.action_space

    @staticmethod
    def checkpoint_dir(path: str) -> str:
        """``path`` or ``path/rllib_checkpoint``, whichever holds an RLlib checkpoint."""
        for p in (path, os.path.join(path, "rllib_checkpoint")):
            if os.path.exists(os.path.join(p, "rllib_checkpoint.json")):
                return p
        raise ConfigError(f"--model / rllib:{path}: no RLlib checkpoint there "
                          "(rllib_checkpoint.json; train one with engine: rllib)")  # fmt: skip

    def predict(self, obs, state=None, episode_start=None, deterministic: bool = True):
        import numpy as np
        import torch
        from ray.rllib.core.columns import Columns
        from ray.rllib.utils.spaces.space_utils import unsquash_action

        x = np.asarray(obs, dtype=np.float32)
        single = x.ndim == 1
        shape = self.observation_space.shape
        if x.shape[-1:] != shape:
            raise ConfigError(f"observation of shape {x.shape} for a checkpoint policy of "
                              f"observation shape {shape} (another env or size)")  # fmt: skip
        with torch.no_grad():
            out = self.module.forward_inference({Columns.OBS: torch.from_numpy(
                x[None] if single else x)})  # fmt: skip
            dist = self.module.get_inference_action_dist_cls().from_logits(
                out[Columns.ACTION_DIST_INPUTS])
            a = (dist.to_deterministic() if deterministic else dist).sample().numpy()
        if self.normalize_actions:
            a = np.stack([unsquash_action(row, self.action_space) for row in a])
        elif self.clip_actions:
            a = np.clip(a, self.action_space.low, self.action_space.high)
        a = a.astype(self.action_space.dtype)
        return (a[0] if single else a), None


__all__ = [
    "CatomMultiAgentEnv",
    "CheckpointPolicy",
    "MULTI_AGENT_ENV",
    "RunnerSeeds",
    "SINGLE_AGENT_ENV",
    "SeedShift",
    "algo_config",
    "make_env",
    "ppo_config",
    "register",
    "sampled_steps",
    "train",
]
