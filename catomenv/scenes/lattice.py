"""Lattice helpers shared by the scene builders: a body accumulator and geometric checks.

All lengths in metres. Modules sit on a cubic lattice of spacing 2r (touching, zero
overlap) unless a builder places them elsewhere (rolling active modules, pump walls).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..physics.state import ACTIVE, FIXED, Bodies

#: group id of the lower (fixed) wall and of the upper (moving, measured) wall
LOWER_GROUP = 0
UPPER_GROUP = 1


@dataclass
class BodyList:
    """Accumulates spheres one by one, then turns them into a :class:`Bodies` record.

    ``add`` takes the position (m) and the per-body contract fields of
    :mod:`catomenv.physics.state`; ``build`` broadcasts the shared radius, mass, E,
    ks_ratio and friction.
    """

    pos: list = field(default_factory=list)
    role: list = field(default_factory=list)
    material: list = field(default_factory=list)
    index: list = field(default_factory=list)
    frame: list = field(default_factory=list)
    group: list = field(default_factory=list)
    dynamic: list = field(default_factory=list)
    blocked: list = field(default_factory=list)
    radius: list = field(default_factory=list)
    tag: list = field(default_factory=list)

    def add(
        self,
        pos,
        *,
        role=FIXED,
        material: int = 0,
        index: int = 0,
        frame: int = -1,
        group: int = -1,
        dynamic: bool = True,
        blocked: int = 0,
        radius: float | None = None,
        tag: str = "",
    ) -> int:
        """Append one sphere; return its body id."""
        self.pos.append(np.asarray(pos, dtype=float).reshape(3))
        self.role.append(role)
        self.material.append(material)
        self.index.append(index)
        self.frame.append(frame)
        self.group.append(group)
        self.dynamic.append(dynamic)
        self.blocked.append(blocked)
        self.radius.append(radius)
        self.tag.append(tag)
        return len(self.pos) - 1

    def __len__(self) -> int:
        return len(self.pos)

    def build(self, r: float, mass: float, young: float, ks_ratio: float, mu: float) -> Bodies:
        """Bodies with radius r (m, unless overridden per body), mass (kg), E (Pa), ks/kn, mu."""
        n = len(self.pos)
        radius = np.array([r if x is None else x for x in self.radius], dtype=float)
        # a body of another radius (a measuring device) keeps the module density
        m = mass * (radius / r) ** 3
        b = Bodies.spheres(
            np.array(self.pos).reshape(n, 3),
            radius=r,
            mass=mass,
            young=young,
            ks_ratio=ks_ratio,
            friction=mu,
            role=np.array(self.role, dtype=np.int8),
            material=np.array(self.material, dtype=np.int32),
            index=np.array(self.index, dtype=np.int64),
            frame=np.array(self.frame, dtype=np.int32),
            group=np.array(self.group, dtype=np.int32),
            dynamic=np.array(self.dynamic, dtype=bool),
            blocked=np.array(self.blocked, dtype=np.uint8),
        )
        b.radius[:] = radius
        b.mass[:] = m
        b.inertia[:] = 0.4 * m * radius**2
        b.validate()
        return b


def pair_gaps(pos: np.ndarray, radius: np.ndarray, cutoff: float) -> tuple[np.ndarray, ...]:
    """(i, j, gap) for all pairs i < j whose surface gap (m) is below ``cutoff`` (m).

    ``gap = |x_i - x_j| - R_i - R_j``; negative is an overlap. Uses a uniform grid so it
    stays near-linear for the scene sizes of the paper.
    """
    pos = np.asarray(pos, dtype=float)
    n = pos.shape[0]
    if n < 2:
        e = np.zeros(0, dtype=np.int64)
        return e, e, np.zeros(0)
    rmax = float(np.max(radius))
    big = radius > 4.0 * np.median(radius)
    out_i, out_j, out_g = [], [], []
    # big bodies (measuring devices) against everything, by brute force
    for b in np.flatnonzero(big):
        d = np.linalg.norm(pos - pos[b], axis=1) - radius - radius[b]
        js = np.flatnonzero((d < cutoff) & (np.arange(n) != b))
        for j in js:
            i0, j0 = (b, j) if b < j else (j, b)
            out_i.append(i0)
            out_j.append(j0)
            out_g.append(d[j])
    small = np.flatnonzero(~big)
    rs = float(np.max(radius[small])) if small.size else rmax
    cell = 2.0 * rs + cutoff
    keys = np.floor(pos[small] / cell).astype(np.int64)
    table: dict[tuple, list] = {}
    for a, key in zip(small, map(tuple, keys)):
        table.setdefault(key, []).append(a)
    offsets = [(dx, dy, dz) for dx in (-1, 0, 1) for dy in (-1, 0, 1) for dz in (-1, 0, 1)]
    for key, members in table.items():
        cand = []
        for o in offsets:
            cand.extend(table.get((key[0] + o[0], key[1] + o[1], key[2] + o[2]), ()))
        cand = np.array(sorted(cand))
        for a in members:
            c = cand[cand > a]
            if c.size == 0:
                continue
            d = np.linalg.norm(pos[c] - pos[a], axis=1) - radius[c] - radius[a]
            sel = d < cutoff
            out_i.extend([a] * int(sel.sum()))
            out_j.extend(c[sel].tolist())
            out_g.extend(d[sel].tolist())
    i = np.array(out_i, dtype=np.int64)
    j = np.array(out_j, dtype=np.int64)
    g = np.array(out_g, dtype=float)
    order = np.lexsort((j, i))
    key = i[order] * n + j[order]
    _, first = np.unique(key, return_index=True)
    sel = order[first]
    return i[sel], j[sel], g[sel]


def touching_pairs(bodies: Bodies, rel_tol: float = 1e-6) -> tuple[np.ndarray, np.ndarray]:
    """Pairs (i, j), i < j, in contact within ``rel_tol * r`` (the lattice neighbours)."""
    r = float(np.median(bodies.radius))
    i, j, _ = pair_gaps(bodies.pos, bodies.radius, rel_tol * r)
    return i, j


def min_gap(bodies: Bodies, dynamic_only: bool = True) -> float:
    """Smallest surface gap between two bodies (m); negative means an overlap.

    With ``dynamic_only`` pairs of two kinematic bodies (walls, measuring devices, which
    exert no force on anything that moves) are ignored.
    """
    r = float(np.median(bodies.radius))
    i, j, g = pair_gaps(bodies.pos, bodies.radius, 0.5 * r)
    if dynamic_only:
        keep = bodies.dynamic[i] | bodies.dynamic[j]
        g = g[keep]
    return float(g.min()) if g.size else np.inf


__all__ = [
    "ACTIVE",
    "FIXED",
    "LOWER_GROUP",
    "UPPER_GROUP",
    "BodyList",
    "pair_gaps",
    "touching_pairs",
    "min_gap",
]
