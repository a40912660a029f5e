"""Bits and columns of the small state arrays shared by the Numba kernels (no logic here).

The contact rows and the bodies are named fields of :mod:`catomenv.physics.groups`; what
remains here are the flag bits of a contact row, the columns of the per-body energy
ledger (``Run.energy``), of the accumulators (``Run.acc``) and of the integer status
(``Run.status``), and the kernel's return codes. Module-level integers are compile-time
constants for Numba.
"""

from __future__ import annotations

# ---- Contacts.flags bits ----------------------------------------------------------------
F_LIVE = 1  # the interaction exists (Yade: I->isReal())
F_BROKEN = 2  # cohesion broken by strength (Yade: cohesionBroken); no re-bond until erased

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
