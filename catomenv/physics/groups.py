"""The state a DEM step reads and writes, in named groups (no logic here).

Every kernel of :mod:`catomenv.physics` takes these NamedTuples of arrays instead of long
lists of loose arrays; each field is documented once, here, with its shape and unit (SI).
``N`` is the number of bodies, ``C`` the number of contact rows (Verlet candidate pairs,
live or not), ``K`` the number of pair classes (distinct contact constants).

The groups hold arrays only (and a few counts), never Python objects, so an njit
function can build them from slices of larger arrays and call the step on them: one copy
of a batch of scenes is stepped by :func:`catomenv.physics.step.run_steps` on that copy's
groups (see :mod:`catomenv.physics.step`). Mutable counts live in arrays (``Run.status``);
the integer fields of :class:`Contacts` change only when the Verlet list is rebuilt, which
makes a new :class:`Contacts`.

Sizes of a contact row (what the contact law streams per update): 8 B ids, 4 B pair class,
4 B flags/kinds, 64 B of interaction state (Fs, previous normal, Fn, un) and 64 B of
strong-bond state (initial rotation, moments; read only for strong bonds): 144 B, against
272 B when every row carried its own copy of the 12 pair constants and 48 B of int64
bookkeeping. The per-pair constants live once per pair class in :class:`PairTable`.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class BodyState(NamedTuple):
    """Per-body arrays of a step: the :class:`catomenv.physics.Bodies` arrays the kernel
    uses, their inverses and the contact loads it writes.

    pos (N,3) m; vel (N,3) m/s; angvel (N,3) rad/s; quat (N,4) unit quaternion (w, x, y,
    z); radius (N,) m; mass (N,) kg; inertia (N,) kg m^2; inv_mass (N,) 1/kg;
    inv_inertia (N,) 1/(kg m^2); dynamic (N,) bool (False: kinematic); blocked (N,) uint8
    BLOCK_* bit mask; force (N,3) N, external force; torque (N,3) N m, external torque;
    role (N,) int8 FIXED/ACTIVE; index (N,) int64 reconnection index (Sec. 3.3);
    reconnect (N,) int8 RECONNECT_* mode; contact_force (N,3) N and contact_torque (N,3)
    N m: sum of the contact loads on each body at the last step (written by the step).
    """

    pos: np.ndarray
    vel: np.ndarray
    angvel: np.ndarray
    quat: np.ndarray
    radius: np.ndarray
    mass: np.ndarray
    inertia: np.ndarray
    inv_mass: np.ndarray
    inv_inertia: np.ndarray
    dynamic: np.ndarray
    blocked: np.ndarray
    force: np.ndarray
    torque: np.ndarray
    role: np.ndarray
    index: np.ndarray
    reconnect: np.ndarray
    contact_force: np.ndarray
    contact_torque: np.ndarray


class Contacts(NamedTuple):
    """The Verlet list and the state of its interactions (one row per candidate pair).

    Rows are sorted by (i, j), i < j. A row is *live* when the interaction exists (Yade:
    ``I->isReal()``); a non-live row is a candidate pair within the Verlet skin.

    n : int, rows in use (``ids.shape[0]`` is the capacity);
    ids (C,2) int32, body ids i < j (body 1, body 2 of Yade's conventions);
    cls (C,) int32, pair class: row of :class:`PairTable` with this pair's constants;
    flags (C,) int8, bit mask F_LIVE | F_BROKEN (:mod:`catomenv.physics.layout`);
    kind (C,) int8, current bond NO_BOND / WEAK / STRONG;
    pair_kind (C,) int8, bond kind the MaterialTable allows for the pair;
    has_active (C,) int8, 1 if i or j is an ACTIVE module (the index rule applies);
    fs (C,3) N, shear force Fs (Yade ``phys->shearForce``);
    normal (C,3) -, contact normal of the last evaluation (ScGeom::normal, from i to j);
    fn (C,) N, normal force, > 0 in compression;
    un (C,) m, overlap R1 + R2 - |d| (penetrationDepth) of the last evaluation;
    q0 (C,4) -, initial relative orientation conj(q1_0) q2_0 of a strong bond
    (ScGeom6D::initRotations);
    mb (C,3) N m, bending moment; mt (C,) N m, twist moment along the normal;
    act (A,) int64, the rows with an active module (``n_act`` in use);
    n_act : int;
    row_start (N+1,) int64, the rows with i = b are ``row_start[b]`` to
    ``row_start[b+1] - 1`` (the *segment* of body b);
    pos_build (N,3) m, body positions at the last Verlet build.
    """

    n: int
    ids: np.ndarray
    cls: np.ndarray
    flags: np.ndarray
    kind: np.ndarray
    pair_kind: np.ndarray
    has_active: np.ndarray
    fs: np.ndarray
    normal: np.ndarray
    fn: np.ndarray
    un: np.ndarray
    q0: np.ndarray
    mb: np.ndarray
    mt: np.ndarray
    act: np.ndarray
    n_act: int
    row_start: np.ndarray
    pos_build: np.ndarray


class PairTable(NamedTuple):
    """Contact constants of each pair class (Ip2_CohFrictMat_CohFrictMat_CohFrictPhys).

    Rows that share all these values share a class (a packing of equal catoms has one).
    n : int, classes in use; kn (K,) N/m; ks (K,) N/m; kr (K,) N m/rad; ktw (K,) N m/rad;
    mu (K,) -, tan(min(phi1, phi2)); adhn (K,) N, Cn min(R1, R2)^2 (tensile adhesion of a
    bond); adhs (K,) N, Cs min(R1, R2)^2 (shear adhesion); ikn, iks (K,) m/N and ikr,
    iktw (K,) rad/(N m): inverse stiffnesses (0 where the stiffness is 0); irs (K,) 1/m,
    1/(R1 + R2). The values are those of the bodies when the row was created.
    """

    n: int
    kn: np.ndarray
    ks: np.ndarray
    kr: np.ndarray
    ktw: np.ndarray
    mu: np.ndarray
    adhn: np.ndarray
    adhs: np.ndarray
    ikn: np.ndarray
    iks: np.ndarray
    ikr: np.ndarray
    iktw: np.ndarray
    irs: np.ndarray


class ContactModel(NamedTuple):
    """What a Verlet rebuild needs to make new rows (:func:`catomenv.physics.detect.rebuild`).

    material (N,) int32, young (N,) Pa, ks_ratio (N,) -, friction (N,) -: the bodies'
    material ids and properties (as in :class:`catomenv.physics.Bodies`); bond (M,M) int64,
    normal_strength (M,M) Pa, shear_strength (M,M) Pa: the MaterialTable; alpha_kr,
    alpha_ktw : float, Yade's CohFrictMat alphaKr, alphaKtw; skin : float, m, Verlet
    cut-off beyond contact; skip_kinematic : bool, no rows for pairs of two kinematic
    FIXED bodies (DEMParams.skip_kinematic_pairs).
    """

    material: np.ndarray
    young: np.ndarray
    ks_ratio: np.ndarray
    friction: np.ndarray
    bond: np.ndarray
    normal_strength: np.ndarray
    shear_strength: np.ndarray
    alpha_kr: float
    alpha_ktw: float
    skin: float
    skip_kinematic: bool


class Scratch(NamedTuple):
    """Per-body buffers of a step.

    j_loads (N,6): force (N) and torque (N m) accumulated during a step on each body from
    the rows where it is body j (all in earlier segments); consumed, and zeroed, when the
    body's own segment is reached; maxidx (N,) int64, highest neighbour index of each
    active module (Sec. 3.3); works (5,) float64, the step's running (damping, torque,
    external, kinematic, constraint) work sums over bodies, J x 2
    (:func:`catomenv.physics.integrate.integrate_block`).
    """

    j_loads: np.ndarray
    maxidx: np.ndarray
    works: np.ndarray


class Run(NamedTuple):
    """Counters, accumulators and the energy ledger of a run (columns in layout.py).

    energy (N, NEN) float64, per-body previous-step loads and drift velocities of the
    ledger (EN_*); acc (NACC,) float64, accumulated works, dissipations (J) and time (s)
    (A_*); status (NIST,) int64, step count, rebuild flag, watchdog report (S_*).
    """

    energy: np.ndarray
    acc: np.ndarray
    status: np.ndarray


class StepParams(NamedTuple):
    """Scalar parameters of a step.

    dt : float, s; damping : float, Cundall coefficient in [0, 1); half_skin2 : float, m^2,
    (skin/2)^2, the displacement since the last build that triggers a rebuild;
    watchdog : bool; max_disp : float, watchdog limit of |v| dt (and |w| dt r) per step as
    a fraction of r; track_energy : bool, keep the energy ledger.
    """

    dt: float
    damping: float
    half_skin2: float
    watchdog: bool
    max_disp: float
    track_energy: bool
