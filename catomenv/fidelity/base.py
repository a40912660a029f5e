"""The one interface every fidelity level implements, used by measure/ and envs/.

An :class:`ActuatorBackend` is one actuator scene (M-I primitive, square actuator or pump)
at one fidelity. Its active modules are numbered ``0 .. n_active-1`` in a fixed order
(the scene's order), and that order is the order of every per-module array below.

Controls (set between steps, held until changed):
  * ``torque`` (n_active,) N m, signed along each module's rolling direction: ``+tau``
    is the paper's fixed schedule (the module rolls the way that elongates the actuator);
    a negative torque makes the module resist the elongation.
  * ``reconnect`` (n_active,) int8, one of :data:`catomenv.physics.state.RECONNECT_INDEX_RULE`
    (the highest-index rule of Sec. 3.3), ``RECONNECT_HOLD`` (keep the current weak
    connection, make no new one), ``RECONNECT_RELEASE`` (break the weak connection).

Time advances in one of three ways:
  * :meth:`quasi_static_step` moves the upper wall by ``dH`` and relaxes to equilibrium
    (the paper's loading program of Sec. 4.1, Fig. 7, one increment A-B-C-D);
  * :meth:`lift_step` is the same increment under a payload ``P`` on the upper wall: the
    wall advances only if the actuator carries the payload (the ``lift`` task);
  * :meth:`dynamic_steps` advances a fixed number of DEM steps with the wall moving at
    ``wall_velocity`` (DEM fidelities only).

Per-module status codes (``module_state()["status"]``), shared by all fidelities:
  * :data:`STATUS_ENGAGED`: weakly attached and pushing (contributes force);
  * :data:`STATUS_STUCK`: attached but blocked at a reattachment point because it holds
    its old connection (contributes nothing until it reconnects);
  * :data:`STATUS_RELEASED`: no weak connection (contributes nothing);
  * :data:`STATUS_DEACTIVATED`: reached the end of its path (Sec. 3.1.1, Fig. 4(e)); final;
  * :data:`STATUS_IDLE`: weakly attached, not stuck, but not pressing on what it pushes
    (DEM fidelities only: a jammed module, or one whose torque cannot load its contact).

Per-module contact state (``module_state()``): ``contact_force`` (N, on what the module
pushes; > 0 = touching) and ``sliding`` (bool: that contact is at the Coulomb limit).

Scale attributes (``phase_scale``, ``attachment_scale``, ``force_scale``, ``stroke``,
``cycle``) let the environments normalise observations the same way for every fidelity.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

# Reconnection modes: the values of catomenv.physics.state.RECONNECT_* (tested equal),
# repeated here so that the env layer does not import the physics package (Numba).
RECONNECT_INDEX_RULE = np.int8(0)
RECONNECT_HOLD = np.int8(1)
RECONNECT_RELEASE = np.int8(2)

STATUS_ENGAGED = np.int8(0)
STATUS_STUCK = np.int8(1)
STATUS_RELEASED = np.int8(2)
STATUS_DEACTIVATED = np.int8(3)
STATUS_IDLE = np.int8(4)


class ActuatorBackend(ABC):
    """Abstract actuator scene at one fidelity level (all quantities SI)."""

    #: one of catomenv.fidelity.FIDELITIES
    fidelity: str = ""
    #: "square", "pump" or "primitive"
    scene_name: str = ""
    #: the validated scene keyword arguments (catomenv.defaults.backend_kwargs)
    scene_params: dict = {}
    #: number of active modules (fixed for the life of the backend)
    n_active: int = 0
    #: module radius r (m) and maximal actuation torque tau (N m)
    r: float = 0.0
    tau: float = 0.0
    #: rad; |phase| / phase_scale <= 1 over one attachment
    phase_scale: float = 1.0
    #: attachment indices are normalised by this (>= 1)
    attachment_scale: float = 1.0
    #: N; typical magnitude of one module's contact force
    force_scale: float = 1.0
    #: m; elongation at full extension (end of the actuator's stroke)
    stroke: float = 0.0
    #: m; elongation of one cycle (2r for all scenes of the paper)
    cycle: float = 0.0
    #: rad; rolling angle of one module over one cycle, Delta phi of Eq. (8)
    dphi_cycle: float = 1.0

    @abstractmethod
    def reset(self, seed: int | None = None, elongation: float = 0.0) -> None:
        """Return to the initial configuration at ``elongation`` (m, default 0).

        Every module is attached as the paper's index rule would have it at that
        elongation; the reconnection control is the index rule. The torque control is
        zero for the analytic fidelity; the DEM fidelities keep the fixed schedule
        (``+tau``) under which their structure was relaxed (a DEM structure at rest under
        zero torque is not the loaded state the paper measures). The envs set both
        controls before every step.
        """

    @abstractmethod
    def set_controls(self, torque: np.ndarray, reconnect: np.ndarray) -> None:
        """Set the per-active-module torque (N m) and reconnection mode until changed."""

    @abstractmethod
    def quasi_static_step(self, dH: float) -> float:
        """Move the upper wall by ``dH`` (m, + = elongation), relax, return the wall force (N).

        The wall force is positive when the actuator pushes the wall outwards.
        ``dH = 0`` only applies the reconnection controls and measures.
        """

    def lift_step(self, dH: float, payload: float) -> tuple[float, bool]:
        """One increment under a payload ``payload`` (N) on the upper wall.

        Default: measure the force at the current elongation with the current controls;
        if it carries the payload (force >= payload) move by ``dH``, else stay (stall).
        Returns ``(wall force in N after the step, moved)``.
        """
        f0 = self.quasi_static_step(0.0)
        if f0 >= payload:
            return self.quasi_static_step(dH), True
        return f0, False

    def dynamic_steps(self, n_steps: int, wall_velocity: float) -> float:
        """Advance ``n_steps`` DEM steps with the upper wall at ``wall_velocity`` (m/s).

        Returns the wall force (N) averaged over the steps. Only DEM fidelities have it.
        """
        from ..errors import ConfigError

        raise ConfigError(f"time_mode='dynamic' needs a DEM fidelity; this is {self.fidelity!r}")

    def dynamic_step_length(self, n_steps: int, wall_velocity: float) -> float:
        """Wall travel (m) of one :meth:`dynamic_steps` call: ``n_steps dt wall_velocity``
        (DEM fidelities; sizes a dynamic episode to the stroke)."""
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
        attachment), ``attachment`` (int, number of reattachments made since the start,
        i.e. which fixed module of its line it is attached to), ``contact_force`` (N, the
        force it exerts on the pushed frame or module), ``status`` (int8, STATUS_*),
        ``working`` (bool, status == STATUS_ENGAGED), ``sliding`` (bool, the pushing
        contact slides: DEM at the Coulomb limit; the rigid model: touching).
        """

    @abstractmethod
    def torque_work(self) -> float:
        """Energy drawn by the actuation torques since reset (J): sum of |tau_i dphi_i|.

        Counted only for modules in contact (engaged) while they roll; actuators are
        assumed unable to recover energy, hence the absolute value.
        """
