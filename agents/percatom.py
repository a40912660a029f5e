"""Per-catom policies that do not depend on the module count n.

Both act on one agent's observation (:mod:`catomenv.envs.neighbourhood`) and output its
(u_tau, u_rec), so one set of weights runs any actuator size:

* the shared MLP: SB3's ``MlpPolicy`` on the agent's observation (either layout);
* :class:`NeighbourhoodEncoder`: attention of the module over its neighbourhood (itself,
  the neighbour below, the neighbour above; absent neighbours masked) on the
  ``observation="local"`` or ``"local_progress"`` layout; a plain ``torch.nn.Module``,
  wrapped for SB3 as the features extractor :class:`NeighbourhoodExtractor`
  (``policy_kwargs={"features_extractor_class": NeighbourhoodExtractor}``) and for RLlib
  as the PPO RLModule ``NeighbourhoodPPOModule`` (:func:`rllib_module_spec`; built when
  RLlib is installed).

:func:`policy_kwargs` gives the SB3 ``policy_kwargs`` of an architecture name
(:data:`ARCHS`).
"""

from __future__ import annotations

import torch
from torch import nn

from catomenv.envs.neighbourhood import N_BLOCK, N_TAIL

#: architecture name -> per-agent observation layout it needs by default
ARCHS = {"mlp": None, "neighbourhood": "local"}
#: the observation modes the neighbourhood encoder reads (the tail length differs)
NEIGHBOURHOOD_OBSERVATIONS = tuple(N_TAIL)


class NeighbourhoodEncoder(nn.Module):
    """One module's features from its neighbourhood: each of the three blocks (self, below,
    above; :data:`catomenv.envs.neighbourhood.BLOCK_FEATURES`) is embedded with a role
    embedding, the module's own token attends over the present tokens (single-head
    dot-product attention, the absent neighbours masked by their ``present`` flags), and the
    attended message, the own token and the tail entries (wall contact, wall force, cycle
    phase, payload; with ``observation="local_progress"`` also the elongation) go through
    one layer to ``features_dim`` features. Input (B, 39) (``"local"``) or (B, 40)
    (``"local_progress"``), by ``observation``."""

    def __init__(self, dim: int = 32, features_dim: int = 64, observation: str = "local"):
        from catomenv.validation import check_choice

        super().__init__()
        check_choice("observation", observation, NEIGHBOURHOOD_OBSERVATIONS)
        self.dim, self.features_dim, self.observation = dim, features_dim, observation
        self.n_in = 3 * N_BLOCK + 2 + N_TAIL[observation]
        self.embed = nn.Linear(N_BLOCK, dim)
        self.role = nn.Parameter(torch.zeros(3, dim))
        self.q, self.k, self.v = (nn.Linear(dim, dim) for _ in range(3))
        self.out = nn.Linear(2 * dim + N_TAIL[observation], features_dim)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if x.shape[-1] != self.n_in:
            raise ValueError(f"NeighbourhoodEncoder needs observation={self.observation!r} "
                             f"inputs of {self.n_in} entries, got {x.shape[-1]}")  # fmt: skip
        k = N_BLOCK
        own, below, above = x[:, :k], x[:, k : 2 * k], x[:, 2 * k + 1 : 3 * k + 1]
        present = torch.stack([torch.ones_like(x[:, 0]), x[:, 2 * k], x[:, 3 * k + 1]], 1)
        tail = x[:, 3 * k + 2 :]
        tok = torch.tanh(self.embed(torch.stack([own, below, above], 1)) + self.role)
        q = self.q(tok[:, 0])
        score = (self.k(tok) * q[:, None]).sum(-1) / self.dim**0.5
        score = score.masked_fill(present < 0.5, -1e9)
        msg = (torch.softmax(score, 1)[..., None] * self.v(tok)).sum(1)
        return torch.tanh(self.out(torch.cat([tok[:, 0], msg, tail], 1)))


try:  # SB3 wrapper
    from stable_baselines3.common.torch_layers import BaseFeaturesExtractor

    class NeighbourhoodExtractor(BaseFeaturesExtractor):
        """SB3 features extractor of :class:`NeighbourhoodEncoder` (shared by actor and
        critic unless SB3's ``share_features_extractor=False``)."""

        def __init__(self, observation_space, dim: int = 32, features_dim: int = 64,
                     observation: str = "local"):  # fmt: skip
            from catomenv.envs.neighbourhood import check_layout

            check_layout(observation_space.shape, observation, "the neighbourhood policy")
            super().__init__(observation_space, features_dim)
            self.encoder = NeighbourhoodEncoder(dim, features_dim, observation)

        def forward(self, observations: torch.Tensor) -> torch.Tensor:
            return self.encoder(observations)

except ImportError:  # pragma: no cover - SB3 is an extra
    NeighbourhoodExtractor = None


def policy_kwargs(arch: str, log_std_init: float = -2.0, observation: str = "local") -> dict:
    """SB3 ``policy_kwargs`` of ``arch`` ("mlp" | "neighbourhood"); exploration around
    the paper's rule (the zero action) as the RL benchmark (std e^-2). The neighbourhood
    encoder reads ``observation`` ("local" | "local_progress"); the MLP any mode."""
    from catomenv.validation import check_choice

    check_choice("arch", arch, tuple(ARCHS))
    if arch == "mlp":
        return {"net_arch": [64, 64], "log_std_init": log_std_init}
    fx = {"dim": 32, "features_dim": 64}
    if check_choice("observation", observation, NEIGHBOURHOOD_OBSERVATIONS) != "local":
        fx["observation"] = observation  # "local" models keep their saved kwargs
    return {"features_extractor_class": NeighbourhoodExtractor,
            "features_extractor_kwargs": fx, "net_arch": [64],
            "log_std_init": log_std_init}  # fmt: skip


def _rllib_module_class():  # pragma: no cover - needs the rllib extra
    """The RLlib (new API stack) PPO RLModule of the neighbourhood encoder, built on first
    use (RLlib is an extra); ``agents.percatom.NeighbourhoodPPOModule`` resolves to it in
    any process (module ``__getattr__``), so env runners unpickle it by name."""
    cls = globals().get("_NeighbourhoodPPOModule")
    if cls is not None:
        return cls
    try:
        from ray.rllib.core.columns import Columns
        from ray.rllib.core.rl_module.apis.value_function_api import ValueFunctionAPI
        from ray.rllib.core.rl_module.torch import TorchRLModule
    except ImportError as exc:
        raise ImportError("the RLlib neighbourhood module needs RLlib: "
                          "pip install 'catomenv[rllib]'") from exc  # fmt: skip

    class NeighbourhoodPPOModule(TorchRLModule, ValueFunctionAPI):
        """PPO RLModule: :class:`NeighbourhoodEncoder` (``model_config``: ``observation``
        "local" | "local_progress", ``dim``, ``features_dim``), a linear policy head (mean
        and log std of the diagonal Gaussian of the (u_tau, u_rec) action, RLlib's
        default distribution of a Box) and a linear value head on the same features;
        the same forward pass for inference, exploration and training."""

        def setup(self):
            mc = dict(self.model_config or {})
            obs = mc.get("observation", "local")
            from catomenv.envs.neighbourhood import check_layout

            check_layout(self.observation_space.shape, obs, "the neighbourhood RLModule")
            self.nb = NeighbourhoodEncoder(int(mc.get("dim", 32)),
                                           int(mc.get("features_dim", 64)), obs)
            self.pi_head = nn.Linear(self.nb.features_dim, 2 * self.action_space.shape[0])
            self.vf_head = nn.Linear(self.nb.features_dim, 1)

        def _forward(self, batch, **kwargs):
            h = self.nb(batch[Columns.OBS])
            return {Columns.ACTION_DIST_INPUTS: self.pi_head(h), Columns.EMBEDDINGS: h}

        def _forward_train(self, batch, **kwargs):
            return self._forward(batch, **kwargs)

        def compute_values(self, batch, embeddings=None):
            h = self.nb(batch[Columns.OBS]) if embeddings is None else embeddings
            return self.vf_head(h).squeeze(-1)

    NeighbourhoodPPOModule.__module__ = __name__
    NeighbourhoodPPOModule.__qualname__ = "NeighbourhoodPPOModule"
    globals()["_NeighbourhoodPPOModule"] = NeighbourhoodPPOModule
    return NeighbourhoodPPOModule


def __getattr__(name):
    if name == "NeighbourhoodPPOModule":
        return _rllib_module_class()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def rllib_module_spec(observation: str = "local", dim: int = 32, features_dim: int = 64):
    """The ``RLModuleSpec`` of the neighbourhood PPO module for RLlib (new API stack), to
    pass as ``rl_module_spec`` of :func:`catomenv.integrations.rllib.algo_config` (with
    ``multi_agent=True`` it becomes the shared policy's). Needs ``catomenv[rllib]``."""
    from ray.rllib.core.rl_module.rl_module import RLModuleSpec

    from catomenv.validation import check_choice

    check_choice("observation", observation, NEIGHBOURHOOD_OBSERVATIONS)
    return RLModuleSpec(module_class=_rllib_module_class(),
                        model_config={"observation": observation, "dim": dim,
                                      "features_dim": features_dim})  # fmt: skip


def register_rllib() -> str:
    """The class path of the neighbourhood PPO RLModule (``RLModuleSpec(module_class=...)``);
    kept for callers of earlier versions, :func:`rllib_module_spec` gives the whole spec.
    Needs ``catomenv[rllib]``."""
    _rllib_module_class()
    return f"{__name__}.NeighbourhoodPPOModule"


__all__ = ["ARCHS", "NEIGHBOURHOOD_OBSERVATIONS", "NeighbourhoodEncoder",
           "NeighbourhoodExtractor", "policy_kwargs", "rllib_module_spec",
           "register_rllib"]  # fmt: skip
