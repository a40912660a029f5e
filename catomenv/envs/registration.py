"""Gymnasium registration of the catomenv ids (Gymnasium 1.x loads no entry-point plugins).

Called from ``catomenv/__init__.py``; importing this module imports only gymnasium's
registry (no Numba compilation, no torch).
"""

from __future__ import annotations

ENV_IDS = {
    "catomenv/SquareActuator-v0": ("square", "catomenv.envs.square:SquareActuatorEnv"),
    "catomenv/PumpActuator-v0": ("pump", "catomenv.envs.pump:PumpActuatorEnv"),
    "catomenv/PrimitiveMI-v0": ("primitive", "catomenv.envs.primitive:PrimitiveMIEnv"),
}


def register_envs() -> None:
    """Register every id in :data:`ENV_IDS` (idempotent)."""
    from gymnasium.envs.registration import register, registry

    for env_id, (scene, entry) in ENV_IDS.items():
        if env_id in registry:
            continue
        register(
            id=env_id,
            entry_point=entry,
            vector_entry_point=f"catomenv.envs.vector:make_{scene}_vector",
            disable_env_checker=False,
        )
