"""The observation of the DEM fidelities' modules (:meth:`ElasticBackend.module_state`) in
one Numba call on the contact rows.

The NumPy version (``Simulation.contacts()``, the rolling angles of Eq. (17) with
``np.add.at``, the weak partners, the pushed contacts and their friction mobilisation) cost
~150 us per call on the pump Nz = 4, 5-15 % of a dynamic env step. These kernels read the
live rows of the contact arrays directly, with every sum in the NumPy version's order
(module as body i over the rows, then as body j; a row's ``np.einsum("ij,ij->i")`` of three
columns is ``(x0 + x2) + x1``, NumPy's two-lane SIMD loop) and the same operations, so they give
the same numbers bit for bit (tested against the NumPy version in
tests/fidelity/test_module_state_kernel.py). One physical idea per function:

* :func:`catomenv.measure._deactivation.weak_partners` (shared with the deactivation test:
  the sum of the weak partners' positions) and :func:`partner_index` (the highest partner
  index), Sec. 3.3;
* :func:`rolling_phase`: the rolling angle alpha of Eq. (17) about them;
* :func:`pushed_contacts`: the normal force on what each module pushes, whether that
  contact slides (Coulomb limit), whether the module is blocked at a reattachment point;
* :func:`module_status`: the status code from these (catomenv.fidelity.base.STATUS_*);
* :func:`module_state_rows`: the four in order (the backend's single call).
"""

from __future__ import annotations

import math

from numba import njit

from .._numba import invalidate_stale_kernels
from ..measure._deactivation import weak_partners
from ..physics._jit import EXACT
from ..physics.layout import F_LIVE, ID_I, ID_J, M_FLAGS, M_KIND, ST_FN, ST_FS
from ..physics.state import FIXED, NO_BOND, WEAK
from .base import (
    STATUS_DEACTIVATED,
    STATUS_ENGAGED,
    STATUS_IDLE,
    STATUS_RELEASED,
    STATUS_STUCK,
)

invalidate_stale_kernels()

_WEAK, _NO_BOND, _FIXED = int(WEAK), int(NO_BOND), int(FIXED)
_ENG, _IDLE, _STUCK = int(STATUS_ENGAGED), int(STATUS_IDLE), int(STATUS_STUCK)
_REL, _DEACT = int(STATUS_RELEASED), int(STATUS_DEACTIVATED)
#: partner index of a module without a weak partner (int64 min, as the NumPy version)
NO_PARTNER = -(2**63)


@njit(**EXACT)
def partner_index(n_rows, ids, meta, index, act_of, partner):
    """The highest ``Bodies.index`` of each module's weak partners into ``partner``
    (:data:`NO_PARTNER` without one), over the live WEAK rows (Sec. 3.3)."""
    for a in range(partner.shape[0]):
        partner[a] = NO_PARTNER
    for k in range(n_rows):
        if (meta[k, M_FLAGS] & F_LIVE) == 0 or meta[k, M_KIND] != _WEAK:
            continue
        for side in range(2):
            a = act_of[ids[k, ID_I]] if side == 0 else act_of[ids[k, ID_J]]
            j = ids[k, ID_J] if side == 0 else ids[k, ID_I]
            if a >= 0 and index[j] > partner[a]:
                partner[a] = index[j]


@njit(**EXACT)
def rolling_phase(pos, active_ids, roll_radial, rolling_direction, acc, cnt, phase):
    """Rolling angle alpha (rad) of Eq. (17) of every module about the mean position of its
    weak partners, in the plane (roll_radial, z), climbing positive; 0 without a partner
    (and where it is not finite: NaN -> 0 as ``np.nan_to_num``)."""
    for a in range(phase.shape[0]):
        if not cnt[a] > 0.0:
            phase[a] = 0.0
            continue
        q = active_ids[a]
        d0 = pos[q, 0] - acc[a, 0] / cnt[a]
        d1 = pos[q, 1] - acc[a, 1] / cnt[a]
        d2 = pos[q, 2] - acc[a, 2] / cnt[a]
        # np.einsum("ij,ij->i") of three columns sums (x0 + x2) + x1 (two SIMD lanes)
        x = d0 * roll_radial[a, 0] + d2 * roll_radial[a, 2] + d1 * roll_radial[a, 1]
        alpha = math.atan2(rolling_direction[a] * d2, x)
        phase[a] = 0.0 if alpha != alpha else alpha


@njit(**EXACT)
def pushed_contacts(n_rows, ids, meta, state, index, role, material, act_of, weak_mat, pump,
                    next_up, upper_mask, partner, mu, slide_factor, force, sliding,
                    stuck):  # fmt: skip
    """Normal force (N, compression > 0, summed) of each module on what it pushes: M-I the
    fixed modules it cannot bond to (``weak_mat[a, material]`` False), M-III (``pump``) the
    next module up (``next_up``), the upper wall for the top one (``upper_mask``);
    ``sliding[a]``: a loaded pushed contact is at the Coulomb limit, |Fs| >= slide_factor
    mu Fn; ``stuck[a]``: it touches a cohering fixed module of higher index than its weak
    partner (the index rule would reconnect to it). Unbonded live rows in order, the module
    as body i, then as j."""
    n = force.shape[0]
    for a in range(n):
        force[a] = 0.0
        sliding[a] = False
        stuck[a] = False
    for side in range(2):
        for k in range(n_rows):
            if (meta[k, M_FLAGS] & F_LIVE) == 0 or meta[k, M_KIND] != _NO_BOND:
                continue
            i = ids[k, ID_I] if side == 0 else ids[k, ID_J]
            o = ids[k, ID_J] if side == 0 else ids[k, ID_I]
            a = act_of[i]
            if a < 0:
                continue
            fn = state[k, ST_FN]
            fn = fn if (fn >= 0.0 or fn != fn) else 0.0  # np.maximum(fn, 0)
            fixed = role[o] == _FIXED
            cohere = weak_mat[a, material[o]]
            if pump:
                pushed = upper_mask[o] if a == n - 1 else o == next_up[a]
            else:
                pushed = fixed and not cohere
            if pushed:
                force[a] += fn
                if fn > 0.0:
                    f0, f1, f2 = state[k, ST_FS], state[k, ST_FS + 1], state[k, ST_FS + 2]
                    fs = math.sqrt(f0 * f0 + f2 * f2 + f1 * f1)  # the einsum's order
                    if fs >= slide_factor * (mu * fn):
                        sliding[a] = True
            if (fixed and cohere and index[o] > partner[a] and fn > 0.0
                    and partner[a] != NO_PARTNER):  # fmt: skip
                stuck[a] = True


@njit(**EXACT)
def module_status(partner, force, stuck, released, status):
    """Status of every module (catomenv.fidelity.base): DEACTIVATED if released by the
    driver, else RELEASED without a weak partner, else STUCK, else IDLE without compressive
    force on what it pushes, else ENGAGED."""
    for a in range(status.shape[0]):
        s = _ENG
        if force[a] <= 0.0:
            s = _IDLE
        if stuck[a]:
            s = _STUCK
        if partner[a] == NO_PARTNER:
            s = _REL
        if released[a]:
            s = _DEACT
        status[a] = s


@njit(**EXACT)
def module_state_rows(n_rows, ids, meta, state, pos, index, role, material, act_of,
                      active_ids, roll_radial, rolling_direction, weak_mat, pump, next_up,
                      upper_mask, index0, released, mu, slide_factor, acc, cnt, first,
                      partner, stuck, phase, attachment, force, status, sliding,
                      working):  # fmt: skip
    """Every array of :meth:`ElasticBackend.module_state` from the contact rows (n_rows,
    ids, meta, state of the contact arrays) and the bodies: phase (rad), attachment
    (partner index - ``index0``, -1 without a partner), contact force (N), status, sliding
    (only where the force is compressive) and working (status ENGAGED). ``acc``, ``cnt``,
    ``first``, ``partner``, ``stuck`` are scratch."""
    weak_partners(n_rows, ids, meta, pos, act_of, acc, cnt, first)
    partner_index(n_rows, ids, meta, index, act_of, partner)
    rolling_phase(pos, active_ids, roll_radial, rolling_direction, acc, cnt, phase)
    pushed_contacts(n_rows, ids, meta, state, index, role, material, act_of, weak_mat, pump,
                    next_up, upper_mask, partner, mu, slide_factor, force, sliding,
                    stuck)  # fmt: skip
    module_status(partner, force, stuck, released, status)
    for a in range(status.shape[0]):
        attachment[a] = partner[a] - index0[a] if partner[a] != NO_PARTNER else -1
        sliding[a] = sliding[a] and force[a] > 0.0
        working[a] = status[a] == _ENG
