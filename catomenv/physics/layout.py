"""Column layout of the flat state arrays shared by the Numba kernels (no logic here).

Contacts live in two parallel row-major arrays sized by a capacity: ``CI`` (int64, one row
per candidate pair of the Verlet list) and ``CF`` (float64). Module-level integers are
compile-time constants for Numba.
"""

from __future__ import annotations

# ---- CI: integer columns of a contact row -------------------------------------------
CI_I = 0  # body id 1 (i < j)
CI_J = 1  # body id 2
CI_FLAGS = 2  # bit mask F_LIVE | F_BROKEN
CI_KIND = 3  # current bond: NO_BOND / WEAK / STRONG (state.py)
CI_PAIRKIND = 4  # bond kind the material table allows for this pair
CI_ACT = 5  # 1 if i or j is an ACTIVE module (the index rule must be evaluated)
NCI = 6

F_LIVE = 1  # the interaction exists (Yade: I->isReal())
F_BROKEN = 2  # cohesion broken by strength (Yade: cohesionBroken); no re-bond until erased

# ---- CF: float columns of a contact row ----------------------------------------------
CF_FS = 0  # 0..2 shear force vector Fs, N (Yade phys->shearForce, force on body 2 is -Fs...)
CF_NP = 3  # 3..5 contact normal of the previous step (ScGeom::normal before precompute)
CF_Q0 = 6  # 6..9 initial relative orientation conj(q1_0) * q2_0 (ScGeom6D::initRotations)
CF_FN = 10  # normal force, N, > 0 compression
CF_UN = 11  # overlap (penetrationDepth), m
CF_KN = 12  # N/m
CF_KS = 13  # N/m
CF_KR = 14  # N m / rad
CF_KTW = 15  # N m / rad
CF_MU = 16  # tan(min(phi1, phi2))
CF_ADHN = 17  # Cn * min(R1, R2)^2, N (used only while bonded)
CF_ADHS = 18  # Cs * min(R1, R2)^2, N
CF_MB = 19  # 19..21 bending moment kr * bending, N m
CF_MT = 22  # twist moment ktw * twist (along the normal), N m
CF_IKN = 23  # 1/kn (0 if kn = 0): inverse stiffnesses keep divisions out of the hot loop
CF_IKS = 24
CF_IKR = 25
CF_IKTW = 26
CF_IRS = 27  # 1/(R1 + R2), 1/m
NCF = 28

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

# ---- PRM: float parameters passed to the kernel ---------------------------------------
P_DT = 0
P_DAMP = 1
P_HALFSKIN2 = 2  # (skin/2)^2, m^2
P_WATCH = 3  # 1.0 to run the watchdog
P_TRACK = 4  # 1.0 to track the energy ledger
P_MAXDISP = 5  # watchdog: max displacement per step as a fraction of the radius
NPRM = 6

# kernel return codes
RUN_OK = 0
RUN_REBUILD = 1
RUN_UNSTABLE = 2

QTY_NAMES = {1: "velocity", 2: "angular velocity", 3: "position"}
