"""The modified cohesion law of Sec. 3.3 (module type, material, index), applied every step.

Rule (paper, Sec. 3.3): a FIXED module can attach to a neighbour if their materials
cohere; an ACTIVE module can attach to a neighbour if their materials cohere and that
neighbour has the highest index among ALL its contacting neighbours (ties: every cohering
neighbour with that index). Two modules cohere when each can attach to the other. The
bond kind (WEAK or STRONG) comes from the MaterialTable. Breaking a bond by the rule is
Yade's SetBreakingState: the contact stays frictional until it separates.

Per active module a reconnect mode (Bodies.reconnect) overrides the rule for WEAK pairs:
HOLD keeps the current weak bonds and makes none; RELEASE breaks them and makes none.
"""

from __future__ import annotations

from numba import njit

from .contact import make_bond
from .layout import CF_MB, CF_MT, CI_FLAGS, CI_I, CI_J, CI_KIND, CI_PAIRKIND, F_BROKEN, F_LIVE
from .state import (
    ACTIVE,
    NO_BOND,
    RECONNECT_HOLD,
    RECONNECT_RELEASE,
    STRONG,
    WEAK,
)

_ACTIVE = int(ACTIVE)
_NO_BOND = int(NO_BOND)
_WEAK = int(WEAK)
_STRONG = int(STRONG)
_HOLD = int(RECONNECT_HOLD)
_RELEASE = int(RECONNECT_RELEASE)
NO_NEIGHBOUR = -(2**62)


@njit(cache=True, error_model="numpy")
def max_neighbour_index(act, n_act, CI, role, index, maxidx):
    """Highest index among all live neighbours of every ACTIVE body (Sec. 3.3), in maxidx.

    Only the contact slots in ``act`` (those with an active body) are visited; bodies with
    no live neighbour get NO_NEIGHBOUR.
    """
    for a in range(n_act):
        k = act[a]
        maxidx[CI[k, CI_I]] = NO_NEIGHBOUR
        maxidx[CI[k, CI_J]] = NO_NEIGHBOUR
    for a in range(n_act):
        k = act[a]
        if CI[k, CI_FLAGS] & F_LIVE == 0:
            continue
        i = CI[k, CI_I]
        j = CI[k, CI_J]
        if role[i] == _ACTIVE and index[j] > maxidx[i]:
            maxidx[i] = index[j]
        if role[j] == _ACTIVE and index[i] > maxidx[j]:
            maxidx[j] = index[i]


@njit(cache=True, inline="always", error_model="numpy")
def can_attach(a, b, role, index, maxidx):
    """Whether module a may attach to neighbour b (materials already cohere): Sec. 3.3."""
    if role[a] != _ACTIVE:
        return True
    return index[b] == maxidx[a]


@njit(cache=True, inline="always", error_model="numpy")
def wanted_bond(k, CI, role, index, reconnect, maxidx):
    """Bond kind pair k should have now: the rule, or -1 for 'keep as is' (HOLD)."""
    pk = CI[k, CI_PAIRKIND]
    if pk == _NO_BOND:
        return _NO_BOND
    i = CI[k, CI_I]
    j = CI[k, CI_J]
    if pk == _WEAK:
        mi = reconnect[i] if role[i] == _ACTIVE else 0
        mj = reconnect[j] if role[j] == _ACTIVE else 0
        if mi == _RELEASE or mj == _RELEASE:
            return _NO_BOND
        if mi == _HOLD or mj == _HOLD:
            cur = CI[k, CI_KIND]
            return cur if cur == _NO_BOND else -1
    if can_attach(i, j, role, index, maxidx) and can_attach(j, i, role, index, maxidx):
        return pk
    return _NO_BOND


@njit(cache=True, inline="always", error_model="numpy")
def set_bond(k, kind, CI, CF, quat):
    """Bond contact k (:func:`catomenv.physics.contact.make_bond`) unless its cohesion was
    broken by strength (cohesionBroken, latched until the interaction is erased).
    Returns whether the bond was made."""
    if CI[k, CI_FLAGS] & F_BROKEN:
        return False
    make_bond(k, kind, CI, CF, quat)
    return True


@njit(cache=True, inline="always", error_model="numpy")
def release_bond(k, CI, CF):
    """SetBreakingState without the cohesionBroken latch: adhesion off, moments off."""
    CI[k, CI_KIND] = _NO_BOND
    for c in range(CF_MB, CF_MB + 3):
        CF[k, c] = 0.0
    CF[k, CF_MT] = 0.0


@njit(cache=True, inline="always", error_model="numpy")
def apply_rule(k, CI, CF, role, index, reconnect, maxidx, quat):
    """Apply the Sec. 3.3 rule to live contact k: create, keep or break its bond."""
    want = wanted_bond(k, CI, role, index, reconnect, maxidx)
    if want < 0:
        return
    cur = CI[k, CI_KIND]
    if want == cur:
        return
    if want == _NO_BOND:
        release_bond(k, CI, CF)
    else:
        if cur != _NO_BOND:
            release_bond(k, CI, CF)
        set_bond(k, want, CI, CF, quat)
