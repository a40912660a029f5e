"""Fidelity levels behind one interface (:class:`catomenv.fidelity.base.ActuatorBackend`).

* ``elastic``: the full DEM (the paper's model), :mod:`catomenv.physics`.
* ``rigid-frames``: each fixed frame one rigid body; only changeable contacts computed.
* ``analytic``: the rigid quasi-static formulas of :mod:`catomenv.analytic`.

Both drivers, :mod:`catomenv.measure` (the paper's loading programs) and
:mod:`catomenv.envs` (policies), talk to a backend only through this interface and get
one from :func:`make_backend`.
"""

from __future__ import annotations

import importlib

from ..errors import ConfigError

FIDELITIES = ("elastic", "rigid-frames", "analytic")
SCENES = ("square", "pump", "primitive")

#: fidelity -> (module, class name); modules are imported lazily (Numba, DEM scenes)
_REGISTRY = {
    "analytic": ("catomenv.fidelity.analytic_backend", "AnalyticBackend"),
    "elastic": ("catomenv.fidelity.elastic", "ElasticBackend"),
    "rigid-frames": ("catomenv.fidelity.rigid_frames", "RigidFramesBackend"),
}


def backend_class(fidelity: str):
    """The ActuatorBackend class of ``fidelity``; ConfigError if unknown or not available."""
    if fidelity not in _REGISTRY:
        raise ConfigError(
            f"fidelity = {fidelity!r} is not allowed; choose one of {list(FIDELITIES)}"
        )
    mod_name, cls_name = _REGISTRY[fidelity]
    try:
        mod = importlib.import_module(mod_name)
    except ModuleNotFoundError as exc:
        if exc.name == mod_name:
            raise ConfigError(f"fidelity {fidelity!r} not available yet") from None
        raise
    cls = getattr(mod, cls_name, None)
    if cls is None:
        raise ConfigError(
            f"fidelity {fidelity!r} not available yet ({mod_name}.{cls_name} missing)"
        )
    return cls


def make_backend(scene: str, fidelity: str = "analytic", **scene_kwargs):
    """Build the backend of ``scene`` ("square", "pump", "primitive") at ``fidelity``.

    ``scene_kwargs`` are the scene's keyword arguments (sizes, ``mu``, ``E``, ...); each
    backend refuses unknown ones by name. Raises ConfigError "fidelity 'elastic' not
    available yet" while a fidelity's module is missing.
    """
    if scene not in SCENES:
        raise ConfigError(f"scene = {scene!r} is not allowed; choose one of {list(SCENES)}")
    cls = backend_class(fidelity)
    return cls(scene, **scene_kwargs)
