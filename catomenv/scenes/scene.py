"""The :class:`Scene` record every builder returns: bodies, materials and metadata."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..physics.state import Bodies, MaterialTable


@dataclass
class Scene:
    """One paper scene ready for a DEM :class:`Simulation` or another fidelity.

    Attributes
    ----------
    name, kind : str
        Scene name and builder kind (``primitive_m1``, ``square``, ``pump``,
        ``primitive_m2``, ``primitive_m4``, ``primitive_m5``).
    bodies : Bodies
        All spheres (SI). Walls are kinematic (``dynamic=False``).
    materials : MaterialTable
        Cohesion kind per material pair (Sec. 3.3).
    active_ids : (n_active,) int64
        Body ids of the active modules, in the scene's fixed order (the order of every
        per-module array of :class:`catomenv.fidelity.base.ActuatorBackend`).
    torque_axis : (n_active, 3) float
        Unit vector of the torque that makes each module roll the way that elongates the
        actuator; the applied torque is ``tau * torque_axis`` (N m).
    rolling_direction : (n_active,) int8
        +1 if the module climbs up its rolling line, -1 if it climbs down (Sec. 2.3).
    roll_radial : (n_active, 3) float
        Unit horizontal vector from the module's rolling line (fixed module it is attached
        to) towards the module; used to measure the rolling angle alpha of Eq. (17).
    attached_ids : (n_active, 2) int64
        Fixed module(s) each active module is weakly attached to at the start (-1: none).
    line_end : (n_active, 2) int64
        The last fixed module(s) of each module's rolling line (-1: none). A module that
        has rolled past them to the alignment angle ``alpha_align`` has *deactivated*
        (Sec. 3.1.1, Fig. 4(e)); drivers then release it (see
        :mod:`catomenv.measure.quasistatic`).
    alpha_align : float
        arccos(k/(k+1)), rad: alignment of B, A and C (end of I_alpha^I, Appendix A.1).
    upper_group, lower_group : int
        ``Bodies.group`` ids of the moving (measured) wall and of the fixed wall.
    upper_ids, lower_ids : (k,) int64
        Body ids of the kinematic bodies of those walls.
    n_active_analytic : int
        Active-module count of the rigid model (Eqs. (4)-(5) at dH = 0 for the square
        actuator, Nz for the pump, 1 for M-I); the builder asserts it equals n_active.
    r, tau : float
        Module radius (m) and actuation torque (N m).
    meta : dict
        Builder parameters and derived geometry (e.g. ``h_start`` for M-I, m).
    """

    name: str
    kind: str
    bodies: Bodies
    materials: MaterialTable
    active_ids: np.ndarray
    torque_axis: np.ndarray
    rolling_direction: np.ndarray
    roll_radial: np.ndarray
    attached_ids: np.ndarray
    line_end: np.ndarray
    alpha_align: float
    upper_group: int
    lower_group: int
    upper_ids: np.ndarray
    lower_ids: np.ndarray
    n_active_analytic: int
    r: float
    tau: float
    meta: dict = field(default_factory=dict)

    @property
    def n_active(self) -> int:
        return int(self.active_ids.size)

    def apply_torques(self, scale: np.ndarray | float = 1.0) -> None:
        """Write ``scale * tau * torque_axis`` into ``bodies.torque`` of the active modules."""
        s = np.broadcast_to(np.asarray(scale, dtype=float), (self.n_active,))
        self.bodies.torque[self.active_ids] = (s * self.tau)[:, None] * self.torque_axis

    def summary(self) -> dict:
        """Counts for logs and tests."""
        b = self.bodies
        return {
            "name": self.name,
            "kind": self.kind,
            "n_bodies": b.n,
            "n_active": self.n_active,
            "n_active_analytic": self.n_active_analytic,
            "n_kinematic": int((~b.dynamic).sum()),
            "n_materials": self.materials.n_materials,
        }
