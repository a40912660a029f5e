"""Bits and columns of the small state arrays shared by the Numba kernels (no logic here).

The groups themselves are in :mod:`catomenv.physics.groups`; here are the columns of their
packed arrays: a contact row's small integers (``Contacts.meta``), its interaction state
(``Contacts.state``: the 64 bytes the law streams every step and the strong-bond state),
its ids (``Contacts.ids``), a pair class's constants (``PairTable.values``), the per-body energy
ledger (``Run.energy``), the accumulators (``Run.acc``), the integer status
(``Run.status``), and the kernel's return codes. Module-level integers are compile-time
constants for Numba.
"""

from __future__ import annotations

# ---- Contacts.meta: int8 columns of a contact row --------------------------------------
M_FLAGS = 0  # bit mask F_LIVE | F_BROKEN
M_KIND = 1  # current bond: NO_BOND / WEAK / STRONG (state.py)
M_PAIRKIND = 2  # bond kind the MaterialTable allows for the pair
M_ACTIVE = 3  # 1 if i or j is an ACTIVE module (the index rule applies)
NMETA = 4

F_LIVE = 1  # the interaction exists (Yade: I->isReal())
F_BROKEN = 2  # cohesion broken by strength (Yade: cohesionBroken); no re-bond until erased

# ---- Contacts.ids: int32 columns of a contact row ---------------------------------------
ID_I = 0  # body 1 (i < j)
ID_J = 1  # body 2
ID_CLS = 2  # pair class: the row of PairTable.values with the pair's constants
NID = 3

# ---- Contacts.state: float64 columns of a contact row -----------------------------------
# columns 0..7, the interaction state the contact law reads and writes every step (one
# 64-byte line):
ST_FS = 0  # 0..2 shear force Fs, N (Yade phys->shearForce)
ST_N = 3  # 3..5 contact normal of the last evaluation (ScGeom::normal, from i to j)
ST_FN = 6  # normal force Fn, N, > 0 in compression
ST_UN = 7  # overlap un = R1 + R2 - |d| of the last evaluation (penetrationDepth), m
# columns 8..15, the state of a strong bond (read by the law only for strong bonds):
BD_Q0 = 8  # 8..11 initial relative orientation conj(q1_0) q2_0 (ScGeom6D::initRotations)
BD_MB = 12  # 12..14 bending moment kr * bending, N m
BD_MT = 15  # twist moment ktw * twist (along the normal), N m
NST = 16

# ---- PairTable.values: the contact constants of a pair class ----------------------------
PT_KN = 0  # kn, N/m
PT_KS = 1  # ks, N/m
PT_KR = 2  # kr, N m/rad
PT_KTW = 3  # ktw, N m/rad
PT_MU = 4  # tan(min(phi1, phi2)), -
PT_ADHN = 5  # Cn min(R1, R2)^2, N (tensile adhesion of a bond)
PT_ADHS = 6  # Cs min(R1, R2)^2, N (shear adhesion of a bond)
PT_IKN = 7  # 1/kn, m/N (0 if kn = 0): inverse stiffnesses keep divisions out of the law
PT_IKS = 8  # 1/ks, m/N
PT_IKR = 9  # 1/kr, rad/(N m)
PT_IKTW = 10  # 1/ktw, rad/(N m)
PT_IRS = 11  # 1/(R1 + R2), 1/m
NPAIR = 12

# ---- EN: per-body energy bookkeeping (previous-step forces for trapezoidal work) -----
EN_FD = 0  # 0..5 damping force and torque of the previous step
EN_FE = 6  # 6..8 external force of the previous step
EN_TE = 9  # 9..11 external torque of the previous step
EN_FB = 12  # 12..17 boundary force/torque: contact force on a kinematic body, or the
#             constraint force of blocked DOFs of a dynamic body
EN_DRIFT = 18  # 18..23 velocity and angular velocity used in the last position update
EN_VPREV = 24  # 24..29 the drift velocity of the step before (v_{n-1/2})
NEN = 30

# ---- ACC: global float accumulators ---------------------------------------------------
A_FRIC = 0  # friction (plastic sliding) dissipation, J
A_DAMP = 1  # Cundall damping dissipation, J
A_TORQUE = 2  # work of Bodies.torque, J
A_EXT = 3  # work of Bodies.force, J
A_KIN = 4  # work done on the scene by kinematic bodies, J
A_CON = 5  # work of blocked-DOF constraint forces, J
A_REF = 6  # reference value of the balance (set after the first step), J
A_TIME = 7  # simulated time, s
A_FRAC = 8  # elastic energy lost when bonds/contacts are erased or unloaded, J
NACC = 9

# ---- IST: global integer state ---------------------------------------------------------
S_NSTEPS = 0
S_REBUILD = 1  # 1 when some body moved more than skin/2 since the last Verlet build
S_BAD_STEP = 2
S_BAD_BODY = 3
S_BAD_QTY = 4  # 1 velocity, 2 angular velocity, 3 position
S_REFSET = 5
S_NBREAK = 6  # number of bonds broken by strength
NIST = 7

# kernel return codes
RUN_OK = 0
RUN_REBUILD = 1
RUN_UNSTABLE = 2

QTY_NAMES = {1: "velocity", 2: "angular velocity", 3: "position"}
