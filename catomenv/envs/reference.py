"""The rigid model's force under the paper's rule, as the envs' reference (catomenv.analytic).

Light (NumPy only). Three uses, one function (:func:`rule_force`):

* the ``jammed`` flag of the DEM fidelities: the wall force per module below
  :data:`catomenv.envs.spec.JAM_FRACTION` of this force at the same elongation;
* the ``wedged`` flag of the DEM fidelities: the rigid model of the paper's rule is wedged
  at this elongation (``inf`` in :mod:`catomenv.analytic`);
* the lift task's capacity (:func:`lift_capacity`, the minimum of this force over the
  elongations a lift episode measures at) and its default payload
  (:data:`catomenv.defaults.ENV_PAYLOAD_FRACTION` of it).

The paper's rule is every active module at +tau with the highest-index reconnection
(Sec. 3.2-3.3); the forces are Eq. (1) (square), Eqs. (6)-(7) (pump) and Eq. (16) with
the index rule's attachments (M-I primitive), uncapped (``inf`` where wedged). The analytic
backend under the zero action gives the same numbers (tested), capped at ``force_cap``.
"""

from __future__ import annotations

import math

import numpy as np

from .. import analytic as A


def rule_force(scene: str, p: dict, H) -> np.ndarray:
    """Wall force (N) of the rigid model under the paper's rule at elongations ``H`` (m).

    ``scene`` is "square", "pump" or "primitive"; ``p`` its validated parameters
    (:func:`catomenv.fidelity.analytic_backend.scene_params`: r, tau, mu and the sizes).
    ``inf`` where the rigid model is wedged; 0 once every module deactivated.
    """
    H = np.atleast_1d(np.asarray(H, dtype=np.float64))
    r, tau, mu = p["r"], p["tau"], p["mu"]
    if scene == "pump":
        with np.errstate(invalid="ignore"):
            F = A.pump_force(H, r, tau, p["Nz"], mu)
        return np.asarray(F, dtype=np.float64).reshape(H.shape)
    if scene == "square":
        return np.asarray(A.square_force(H, r, tau, p["Nz"], p["Nx"], mu, 1, p["window"]),
                          dtype=np.float64).reshape(H.shape)  # fmt: skip
    # the M-I primitive: the index rule's attachment floor((H + h0) / 2r), at most
    # n_reattach; deactivated at the alignment point after the last one (Eq. (5))
    amax = int(p["n_reattach"])
    a = np.minimum(np.floor((H + A.h0(r)) / (2.0 * r)), amax)
    h = H - 2.0 * r * a
    lo, hi = A.h_range_I(r)
    dead = (a == amax) & (h >= hi)
    f = np.zeros(H.shape)
    live = ~dead
    if np.any(live):
        f[live] = A.f_I(np.clip(h[live], lo, hi), r, tau, mu)
    return f


def stroke_grid(stroke: float, dH: float) -> np.ndarray:
    """The elongations (m) a quasi-static episode from 0 measures at before moving:
    ``k dH`` for ``k = 0 .. ceil(stroke / dH) - 1``."""
    n = max(1, math.ceil(stroke / dH - 1e-9))
    return np.arange(n) * dH


def lift_capacity(scene: str, p: dict, stroke: float, dH: float) -> float:
    """The lift capacity (N): the largest payload the paper's rule lifts over the whole
    stroke at increment ``dH`` (m), i.e. the minimum of :func:`rule_force` over
    :func:`stroke_grid` (a lift step measures at the current elongation and moves if the
    force carries the payload). Wedged points (``inf``) do not limit it."""
    F = rule_force(scene, p, stroke_grid(stroke, dH))
    F = F[np.isfinite(F)]
    return float(max(F.min(), 0.0)) if F.size else 0.0


__all__ = ["rule_force", "stroke_grid", "lift_capacity"]
