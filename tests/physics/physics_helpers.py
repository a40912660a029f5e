"""Shared constants and tiny scene builders for the physics tests (catom parameters)."""

import numpy as np

from catomenv.physics import Bodies

R = 65e-6  # m
E = 1e8  # Pa
M = 0.69e-9  # kg
TAU = 16e-12  # N m
KN = E * R  # N/m, Yade kn for equal spheres
KS_RATIO = 0.3
KS = KS_RATIO * KN
KR = 2.0 * R * R * KS  # alphaKr = 2


def spheres(pos, **kw):
    """Catom spheres at ``pos`` given in units of R."""
    kw.setdefault("ks_ratio", KS_RATIO)
    return Bodies.spheres(np.asarray(pos, dtype=float) * R, R, M, E, **kw)
