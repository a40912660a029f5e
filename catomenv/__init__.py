"""catomenv: a fast DEM simulator and RL environments for spherical modular robots (catoms).

After J. Lengiewicz, M. Kursa, P. Holobut, "Modular-robotic structures for scalable
collective actuation". SI units throughout.
"""

__version__ = "0.1.0"

# Paper constants (Sec. 4): module radius (m), actuation torque (N m), module mass (kg,
# 0.69 micrograms); every default lives in catomenv.defaults.
from .defaults import MASS_MODULE, R_MODULE, TAU_MODULE  # noqa: E402, F401

# Gymnasium 1.x loads no entry-point plugins: register the env ids on import (cheap: no
# Numba compilation, no torch).
from .envs.registration import register_envs as _register  # noqa: E402

_register()

from .envs.parallel import parallel_env  # noqa: E402, F401
