"""The one interface every fidelity level implements, used by measure/ and envs/.

An :class:`ActuatorBackend` is one actuator scene (M-I primitive, square actuator or pump)
at one fidelity. Its active modules are numbered ``0 .. n_active-1`` in a fixed order
(the scene's order), and that order is the order of every per-module array below.

Controls (set between steps):
  * ``torque`` (n_active,) N m, signed along each module's rolling direction: ``+tau``
    is the paper's fixed schedule (the module rolls the way that elongates the actuator).
  * ``reconnect`` (n_active,) int8, one of :data:`catomenv.physics.RECONNECT_INDEX_RULE`
    (the highest-index rule of Sec. 3.3), ``RECONNECT_HOLD`` (keep the current weak
    connection, make no new one), ``RECONNECT_RELEASE`` (break the weak connection).

Time advances in one of two ways:
  * :meth:`quasi_static_step` moves the upper wall by ``dH`` and relaxes to equilibrium
    (the paper's loading program of Sec. 4.1, Fig. 7, one increment A-B-C-D);
  * :meth:`dynamic_steps` advances a fixed number of DEM steps with the wall moving at
    ``wall_velocity`` (DEM fidelities only).
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np


class ActuatorBackend(ABC):
    """Abstract actuator scene at one fidelity level (all quantities SI)."""

    #: one of catomenv.fidelity.FIDELITIES
    fidelity: str = ""
    #: number of active modules (fixed for the life of the backend)
    n_active: int = 0
    #: module radius r (m) and maximal actuation torque tau (N m)
    r: float = 0.0
    tau: float = 0.0

    @abstractmethod
    def reset(self, seed: int | None = None) -> None:
        """Return to the initial configuration (elongation 0, all modules at their start)."""

    @abstractmethod
    def set_controls(self, torque: np.ndarray, reconnect: np.ndarray) -> None:
        """Set the per-active-module torque (N m) and reconnection mode until changed."""

    @abstractmethod
    def quasi_static_step(self, dH: float) -> float:
        """Move the upper wall by ``dH`` (m, + = elongation), relax, return the wall force (N).

        The wall force is positive when the actuator pushes the wall outwards.
        """

    def dynamic_steps(self, n_steps: int, wall_velocity: float) -> float:
        """Advance ``n_steps`` DEM steps with the upper wall at ``wall_velocity`` (m/s).

        Returns the wall force (N) averaged over the steps. Only DEM fidelities have it.
        """
        from ..errors import ConfigError

        raise ConfigError(f"time_mode='dynamic' needs a DEM fidelity; this is {self.fidelity!r}")

    @property
    @abstractmethod
    def elongation(self) -> float:
        """Current elongation Delta H of the actuator (m)."""

    @abstractmethod
    def module_state(self) -> dict[str, np.ndarray]:
        """Per-active-module observation arrays, each of length n_active.

        Keys: ``phase`` (rad, rolling angle alpha of Eq. (17) within the current
        attachment), ``attachment`` (int, index of the fixed module it is weakly attached
        to, -1 if none), ``contact_force`` (N, magnitude of the force it exerts on the
        pushed frame or module), ``working`` (bool, not deactivated: still pushing).
        """

    @abstractmethod
    def torque_work(self) -> float:
        """Cumulative work of the actuation torques since reset (J)."""
