"""Fidelity levels behind one interface (:class:`catomenv.fidelity.base.ActuatorBackend`).

* ``elastic``: the full DEM (the paper's model), :mod:`catomenv.physics`.
* ``rigid-frames``: each fixed frame one rigid body; only changeable contacts computed.
* ``analytic``: the rigid quasi-static formulas of :mod:`catomenv.analytic`.

Both drivers, :mod:`catomenv.measure` (the paper's loading programs) and
:mod:`catomenv.envs` (policies), talk to a backend only through this interface.
"""

FIDELITIES = ("elastic", "rigid-frames", "analytic")
