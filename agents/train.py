"""Train PPO or SAC on a catomenv env from a YAML config, with Stable-Baselines3 or RLlib.

Usage::

    python agents/train.py configs/train_ppo_pump.yaml [--total-timesteps N] [--out DIR]
                                                       [--seed S] [--engine sb3|rllib]
                                                       [--no-progress]

Config keys (YAML mapping):

* ``engine`` (default "sb3"): the training library, one function per engine in
  :data:`ENGINES` -- "sb3" (Stable-Baselines3, below) or "rllib" (Ray RLlib, extra
  ``rllib``; :func:`catomenv.integrations.rllib.train`, which reads the same keys: SB3
  names in ``algo_kwargs`` are mapped, ``n_envs`` copies per env runner, and an optional
  ``rllib:`` section sets ``num_env_runners``, ``num_envs_per_env_runner``,
  ``num_cpus_per_env_runner``, ``sample_timeout_s``, ``rollout_fragment_length``,
  ``address``, ``num_cpus``). The same YAML trains on either engine.
* ``algo``: "ppo" or "sac".
* ``env_id``: a registered id (e.g. ``catomenv/PumpActuator-v1``); ``env_kwargs``: its
  kwargs (scene size, mu, task, w_energy, ...).
* ``multiagent`` (default false): train one parameter-shared policy over the PettingZoo
  ``catomenv.parallel_env`` (one agent per active catom) through SuperSuit; then
  ``scene`` ("square" | "pump" | "primitive") replaces ``env_id``. PPO only.
* ``n_envs`` (default 4): copies in an SB3 DummyVecEnv (single-agent) or SuperSuit copies.
* ``total_timesteps``, ``seed``, ``policy`` (default "MlpPolicy"), ``policy_kwargs``,
  ``algo_kwargs`` (passed to the SB3 constructor), ``out`` (output directory, default
  ``out/train/<config name>``).

SB3 writes ``<out>/model.zip`` and TensorBoard logs under ``<out>/tb`` (``tensorboard
--logdir <out>/tb``); RLlib writes ``<out>/rllib_checkpoint`` and ``<out>/progress.csv``.
Both write the resolved config ``<out>/config.yaml`` and show a tqdm progress bar.
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np
import yaml

ALLOWED = (
    "engine",
    "rllib",
    "algo",
    "env_id",
    "env_kwargs",
    "multiagent",
    "scene",
    "n_envs",
    "total_timesteps",
    "seed",
    "policy",
    "policy_kwargs",
    "algo_kwargs",
    "out",
)


def load_config(path: str) -> dict:
    from catomenv.errors import ConfigError
    from catomenv.validation import check_choice, check_int, check_keys

    with open(path) as fh:
        cfg = yaml.safe_load(fh) or {}
    if not isinstance(cfg, dict):
        raise ConfigError(f"{path}: the config must be a mapping")
    check_keys(path, cfg, ALLOWED)
    cfg["engine"] = check_choice("engine", cfg.get("engine", "sb3"), tuple(ENGINES))
    cfg["rllib"] = dict(cfg.get("rllib") or {})
    cfg["algo"] = check_choice("algo", cfg.get("algo", "ppo"), ("ppo", "sac"))
    cfg["multiagent"] = bool(cfg.get("multiagent", False))
    if cfg["multiagent"]:
        cfg["scene"] = check_choice(
            "scene", cfg.get("scene", "pump"), ("square", "pump", "primitive")
        )
        if cfg["algo"] != "ppo":
            raise ConfigError("multiagent training supports algo: ppo only")
    elif "env_id" not in cfg:
        raise ConfigError(f"{path}: env_id is required (or multiagent: true with scene)")
    cfg["env_kwargs"] = dict(cfg.get("env_kwargs") or {})
    cfg["n_envs"] = check_int("n_envs", cfg.get("n_envs", 4), 1, 1024)
    cfg["total_timesteps"] = check_int("total_timesteps", cfg.get("total_timesteps", 50_000), 1)
    cfg["seed"] = check_int("seed", cfg.get("seed", 0), 0)
    cfg["policy"] = cfg.get("policy", "MlpPolicy")
    cfg["policy_kwargs"] = dict(cfg.get("policy_kwargs") or {})
    cfg["algo_kwargs"] = dict(cfg.get("algo_kwargs") or {})
    name = os.path.splitext(os.path.basename(path))[0]
    cfg["out"] = cfg.get("out") or os.path.join("out", "train", name)
    return cfg


def make_single_vec_env(env_id: str, env_kwargs: dict, n_envs: int, seed: int):
    """SB3 DummyVecEnv of ``n_envs`` ``gym.make`` envs (Monitor-wrapped), seeded seed + i."""
    import gymnasium as gym
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv

    import catomenv  # noqa: F401  (registers the ids)

    def factory(i):
        def _make():
            env = Monitor(gym.make(env_id, **env_kwargs))
            env.reset(seed=seed + i)
            return env

        return _make

    venv = DummyVecEnv([factory(i) for i in range(n_envs)])
    venv.seed(seed)
    return venv


class _SeedableConcat:
    """Give SuperSuit's ConcatVecEnv the ``seed`` method SB3's wrapper forwards to."""

    def __init__(self, venv):
        self._venv = venv

    def __getattr__(self, name):
        return getattr(self._venv, name)

    def seed(self, seed=None):
        self._venv.reset(seed=seed)
        return [seed] * self._venv.num_envs


def make_parallel_vec_env(scene: str, env_kwargs: dict, n_envs: int, seed: int):
    """Parameter-shared multi-agent training env: PettingZoo -> SuperSuit -> SB3 VecEnv.

    Every agent (active catom) of every copy is one row of the SB3 batch.
    """
    import supersuit as ss

    import catomenv

    penv = catomenv.parallel_env(scene, **env_kwargs)
    venv = ss.pettingzoo_env_to_vec_env_v1(penv)
    venv = ss.concat_vec_envs_v1(venv, n_envs, num_cpus=0, base_class="stable_baselines3")
    venv.venv = _SeedableConcat(venv.venv)
    venv.seed(seed)
    return venv


class TqdmProgress:
    """SB3 callback factory showing a tqdm progress bar (SB3's own needs ``rich``)."""

    @staticmethod
    def make(total: int, enabled: bool = True):
        from stable_baselines3.common.callbacks import BaseCallback
        from tqdm import tqdm

        class _Cb(BaseCallback):
            def _on_training_start(self):
                self.bar = tqdm(total=total, unit="step", disable=not enabled, file=sys.stderr)

            def _on_step(self):
                self.bar.n = min(self.num_timesteps, total)
                self.bar.refresh() if self.n_calls % 64 == 0 else None
                return True

            def _on_training_end(self):
                self.bar.n = min(self.num_timesteps, total)
                self.bar.close()

        return _Cb()


def train(cfg: dict, progress: bool = True):
    """Train per ``cfg`` on its ``engine`` (see module docstring); return (what the engine
    trained, path of the saved policy)."""
    return ENGINES[cfg.get("engine", "sb3")](cfg, progress)


def _write_config(cfg: dict) -> None:
    with open(os.path.join(cfg["out"], "config.yaml"), "w") as fh:
        yaml.safe_dump(cfg, fh, sort_keys=False)


def train_sb3(cfg: dict, progress: bool = True):
    """Stable-Baselines3: return (model, path of model.zip)."""
    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.utils import set_random_seed

    os.makedirs(cfg["out"], exist_ok=True)
    set_random_seed(cfg["seed"])
    if cfg["multiagent"]:
        venv = make_parallel_vec_env(cfg["scene"], cfg["env_kwargs"], cfg["n_envs"], cfg["seed"])
    else:
        venv = make_single_vec_env(cfg["env_id"], cfg["env_kwargs"], cfg["n_envs"], cfg["seed"])
    algo = {"ppo": PPO, "sac": SAC}[cfg["algo"]]
    model = algo(
        cfg["policy"],
        venv,
        seed=cfg["seed"],
        verbose=0,
        tensorboard_log=os.path.join(cfg["out"], "tb"),
        policy_kwargs=cfg["policy_kwargs"] or None,
        **cfg["algo_kwargs"],
    )
    model.learn(
        total_timesteps=cfg["total_timesteps"],
        callback=TqdmProgress.make(cfg["total_timesteps"], progress),
        tb_log_name=cfg["algo"],
    )
    path = os.path.join(cfg["out"], "model.zip")
    model.save(path)
    _write_config(cfg)
    venv.close()
    return model, path


def train_rllib(cfg: dict, progress: bool = True):
    """RLlib (:func:`catomenv.integrations.rllib.train`): return (progress rows, checkpoint
    directory)."""
    from catomenv.integrations.rllib import train as train_on_rllib

    rows, path = train_on_rllib(cfg, progress=progress)
    _write_config(cfg)
    return rows, path


#: engine name -> training function (cfg, progress) -> (result, saved path)
ENGINES = {"sb3": train_sb3, "rllib": train_rllib}


def main(argv=None) -> int:
    from catomenv.errors import CatomenvError

    p = argparse.ArgumentParser(description="Train PPO/SAC on a catomenv env from a YAML config")
    p.add_argument("config", help="YAML config, e.g. configs/train_ppo_pump.yaml")
    p.add_argument("--total-timesteps", type=int, default=None, help="override the config")
    p.add_argument("--seed", type=int, default=None, help="override the config")
    p.add_argument("--out", default=None, help="output directory (override the config)")
    p.add_argument("--engine", default=None, choices=("sb3", "rllib"), help="override the config")
    p.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    a = p.parse_args(argv)
    try:
        cfg = load_config(a.config)
        if a.total_timesteps is not None:
            cfg["total_timesteps"] = a.total_timesteps
        if a.seed is not None:
            cfg["seed"] = a.seed
        if a.out is not None:
            cfg["out"] = a.out
        if a.engine is not None:
            cfg["engine"] = a.engine
        _, path = train(cfg, progress=not a.no_progress)
    except CatomenvError as exc:
        print(f"train: error: {exc}", file=sys.stderr)
        return 2
    print(f"saved {path}")
    return 0


if __name__ == "__main__":
    np.set_printoptions(precision=4)
    sys.exit(main())
