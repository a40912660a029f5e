"""Pure DEM physics core: arrays in, arrays out. Imports nothing above it (no gym, no YAML)."""

from .state import (  # noqa: F401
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
