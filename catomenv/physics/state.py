"""Structure-of-arrays state of a DEM scene: bodies and the material cohesion table.

This is the contract between the scene builders (:mod:`catomenv.scenes`), the kernels
(:mod:`catomenv.physics`) and the drivers (:mod:`catomenv.measure`, :mod:`catomenv.envs`).
Everything is SI: metres, kilograms, seconds, newtons, pascals, radians.

Vocabulary follows the paper (Sec. 2.2 and 3.3):

* ``role``: :data:`FIXED` (has strong connections, belongs to a frame) or :data:`ACTIVE`
  (only weak connections, rolls under a torque).
* ``material``: an integer id; the :class:`MaterialTable` says which pairs cohere and how
  (no cohesion, weak = normal + shear cohesion, strong = all six degrees of freedom).
* ``index``: the reconnection index of Sec. 3.3. An active module attaches only to the
  cohering neighbours with the highest index among all its neighbours.
* ``frame``: id of the fixed structure a module belongs to (``-1`` for active modules).
  Frames that move as one body can be reduced to one rigid body by the ``rigid-frames``
  fidelity.
* ``group``: id used to sum reaction forces (e.g. the upper wall of a measurement).
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields

import numpy as np

from ..errors import ConfigError

FIXED = np.int8(0)
ACTIVE = np.int8(1)

# Cohesion kinds of a material pair (MaterialTable.bond).
NO_BOND = np.int8(0)
WEAK = np.int8(1)  # normal + shear cohesion, free rolling and twisting (Sec. 3.2)
STRONG = np.int8(2)  # cohesion on all six degrees of freedom (Sec. 3.2)

# Reconnection modes of an active module (Bodies.reconnect), set between steps by drivers.
RECONNECT_INDEX_RULE = np.int8(0)  # the paper's highest-index rule (Sec. 3.3)
RECONNECT_HOLD = np.int8(1)  # keep the current weak connections, make no new ones
RECONNECT_RELEASE = np.int8(2)  # break all weak connections, make none

# Bits of Bodies.blocked (as Yade's blockedDOFs "xyzXYZ").
BLOCK_X, BLOCK_Y, BLOCK_Z = 1, 2, 4
BLOCK_RX, BLOCK_RY, BLOCK_RZ = 8, 16, 32
BLOCK_ALL = 63


@dataclass
class Bodies:
    """Spherical bodies as parallel arrays (length N).

    Attributes (shape, unit)
    ------------------------
    pos (N,3) m; vel (N,3) m/s; angvel (N,3) rad/s; quat (N,4) orientation (w, x, y, z);
    radius (N,) m; mass (N,) kg; inertia (N,) kg m^2 (sphere: 2/5 m r^2);
    young (N,) Pa, Young's modulus E; ks_ratio (N,) -, shear-to-normal stiffness ratio
    (Yade's ``poisson``); friction (N,) -, Coulomb coefficient mu = tan(phi);
    role (N,) int8 FIXED/ACTIVE; material (N,) int32; index (N,) int64; frame (N,) int32;
    group (N,) int32; dynamic (N,) bool (False: kinematic, moved by its prescribed vel and
    angvel); blocked (N,) uint8 bit mask of BLOCK_*; torque (N,3) N m, external torque
    (the actuation of an active module); force (N,3) N, external force (e.g. a payload);
    reconnect (N,) int8 RECONNECT_* mode of active modules.
    """

    pos: np.ndarray
    radius: np.ndarray
    mass: np.ndarray
    young: np.ndarray
    ks_ratio: np.ndarray
    friction: np.ndarray
    role: np.ndarray
    material: np.ndarray
    index: np.ndarray
    frame: np.ndarray
    group: np.ndarray
    dynamic: np.ndarray
    blocked: np.ndarray
    vel: np.ndarray = field(default=None)
    angvel: np.ndarray = field(default=None)
    quat: np.ndarray = field(default=None)
    inertia: np.ndarray = field(default=None)
    torque: np.ndarray = field(default=None)
    force: np.ndarray = field(default=None)
    reconnect: np.ndarray = field(default=None)

    @property
    def n(self) -> int:
        return int(self.pos.shape[0])

    @classmethod
    def spheres(
        cls,
        pos,
        radius: float,
        mass: float,
        young: float,
        ks_ratio: float = 0.3,
        friction: float = 0.0,
        role=FIXED,
        material=0,
        index=0,
        frame=-1,
        group=-1,
        dynamic=True,
        blocked=0,
    ) -> Bodies:
        """Build N equal spheres at ``pos`` (N,3) m; scalars broadcast to all bodies."""
        pos = np.ascontiguousarray(pos, dtype=np.float64).reshape(-1, 3)
        n = pos.shape[0]

        def full(v, dtype):
            return np.ascontiguousarray(np.broadcast_to(np.asarray(v, dtype=dtype), (n,))).copy()

        return cls(
            pos=pos.copy(),
            radius=full(radius, np.float64),
            mass=full(mass, np.float64),
            young=full(young, np.float64),
            ks_ratio=full(ks_ratio, np.float64),
            friction=full(friction, np.float64),
            role=full(role, np.int8),
            material=full(material, np.int32),
            index=full(index, np.int64),
            frame=full(frame, np.int32),
            group=full(group, np.int32),
            dynamic=full(dynamic, np.bool_),
            blocked=full(blocked, np.uint8),
        )

    def __post_init__(self):
        n = self.pos.shape[0]
        z3 = lambda: np.zeros((n, 3), dtype=np.float64)
        if self.vel is None:
            self.vel = z3()
        if self.angvel is None:
            self.angvel = z3()
        if self.quat is None:
            self.quat = np.zeros((n, 4), dtype=np.float64)
            self.quat[:, 0] = 1.0
        if self.inertia is None:
            self.inertia = 0.4 * np.asarray(self.mass) * np.asarray(self.radius) ** 2
        if self.torque is None:
            self.torque = z3()
        if self.force is None:
            self.force = z3()
        if self.reconnect is None:
            self.reconnect = np.zeros(n, dtype=np.int8)
        self.validate()

    def validate(self) -> None:
        """Check shapes, dtypes and physical ranges; raise ConfigError naming the field."""
        n = self.pos.shape[0]
        for f in fields(self):
            a = getattr(self, f.name)
            if not isinstance(a, np.ndarray):
                raise ConfigError(f"Bodies.{f.name} must be a numpy array, got {type(a).__name__}")
            want = (
                (n, 3)
                if f.name in ("pos", "vel", "angvel", "torque", "force")
                else ((n, 4) if f.name == "quat" else (n,))
            )
            if a.shape != want:
                raise ConfigError(f"Bodies.{f.name} has shape {a.shape}, expected {want}")
            if a.dtype.kind == "f" and not np.all(np.isfinite(a)):
                raise ConfigError(f"Bodies.{f.name} contains NaN or inf")
        for name in ("radius", "mass", "young", "inertia"):
            a = getattr(self, name)
            if n and np.any(a <= 0):
                raise ConfigError(f"Bodies.{name} must be > 0 for every body (min {a.min()!r})")
        if n and (np.any(self.ks_ratio < 0) or np.any(self.friction < 0)):
            raise ConfigError("Bodies.ks_ratio and Bodies.friction must be >= 0")
        if n and not np.all(np.isin(self.role, (FIXED, ACTIVE))):
            raise ConfigError("Bodies.role must be FIXED (0) or ACTIVE (1)")

    @staticmethod
    def concatenate(parts: list[Bodies]) -> Bodies:
        """Join several body sets into one (ids of the later parts are shifted)."""
        kw = {f.name: np.concatenate([getattr(p, f.name) for p in parts]) for f in fields(Bodies)}
        return Bodies(**kw)

    def copy(self) -> Bodies:
        return Bodies(**{f.name: getattr(self, f.name).copy() for f in fields(Bodies)})


@dataclass
class MaterialTable:
    """Cohesion per material pair (Sec. 3.3: "the strength of cohesion for each pair of materials").

    Attributes
    ----------
    bond : (M, M) int8
        NO_BOND, WEAK or STRONG for each pair; symmetric.
    normal_strength : (M, M) float, Pa
        Yade's ``normalCohesion`` Cn; the bond's tensile adhesion is Cn * min(R1, R2)^2 (N).
        ``inf`` makes the bond unbreakable in tension.
    shear_strength : (M, M) float, Pa
        Yade's ``shearCohesion`` Cs; shear adhesion Cs * min(R1, R2)^2 (N).
    """

    bond: np.ndarray
    normal_strength: np.ndarray
    shear_strength: np.ndarray

    @classmethod
    def from_pairs(
        cls,
        n_materials: int,
        pairs: dict[tuple[int, int], int],
        normal_strength: float = np.inf,
        shear_strength: float = np.inf,
    ) -> MaterialTable:
        """Table with the given (a, b) -> WEAK/STRONG pairs (symmetrised) and uniform strengths."""
        bond = np.zeros((n_materials, n_materials), dtype=np.int8)
        for (a, b), kind in pairs.items():
            if not (0 <= a < n_materials and 0 <= b < n_materials):
                raise ConfigError(f"material pair {(a, b)} outside 0..{n_materials - 1}")
            bond[a, b] = bond[b, a] = kind
        cn = np.full((n_materials, n_materials), float(normal_strength))
        cs = np.full((n_materials, n_materials), float(shear_strength))
        return cls(bond=bond, normal_strength=cn, shear_strength=cs)

    def __post_init__(self):
        m = self.bond.shape[0]
        for name in ("bond", "normal_strength", "shear_strength"):
            a = np.asarray(getattr(self, name))
            if a.shape != (m, m):
                raise ConfigError(f"MaterialTable.{name} has shape {a.shape}, expected {(m, m)}")
            if not np.array_equal(a, a.T):
                raise ConfigError(f"MaterialTable.{name} must be symmetric")
        self.bond = np.ascontiguousarray(self.bond, dtype=np.int8)
        self.normal_strength = np.ascontiguousarray(self.normal_strength, dtype=np.float64)
        self.shear_strength = np.ascontiguousarray(self.shear_strength, dtype=np.float64)
        if np.any(self.normal_strength < 0) or np.any(self.shear_strength < 0):
            raise ConfigError("MaterialTable strengths must be >= 0 Pa (inf = unbreakable)")

    @property
    def n_materials(self) -> int:
        return int(self.bond.shape[0])
