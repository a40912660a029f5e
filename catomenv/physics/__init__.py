"""Pure DEM physics core: numpy arrays in, arrays out. Imports nothing above it (no gym, no YAML).

The model is Yade 2023.02a's CohFrictMat / CohFrictPhys / Law2_ScGeom6D_CohFrictPhys_
CohesionMoment with NewtonIntegrator, plus the modified cohesion rule of Sec. 3.3.
"""

from ._cache import invalidate_stale_cache

invalidate_stale_cache()  # before any kernel module is imported (see _cache.py)

from .params import DEMParams, critical_dt  # noqa: E402, F401
from .sim import Simulation  # noqa: E402, F401
from .state import (  # noqa: E402, F401
    ACTIVE,
    BLOCK_ALL,
    BLOCK_RX,
    BLOCK_RY,
    BLOCK_RZ,
    BLOCK_X,
    BLOCK_Y,
    BLOCK_Z,
    FIXED,
    NO_BOND,
    RECONNECT_HOLD,
    RECONNECT_INDEX_RULE,
    RECONNECT_RELEASE,
    STRONG,
    WEAK,
    Bodies,
    MaterialTable,
)
