"""catomenv: a fast DEM simulator and RL environments for spherical modular robots (catoms).

After J. Lengiewicz, M. Kursa, P. Holobut, "Modular-robotic structures for scalable
collective actuation". SI units throughout.
"""

__version__ = "0.1.0"

# Paper constants (Sec. 4): module radius, actuation torque, module mass.
R_MODULE = 65e-6  # m
TAU_MODULE = 16e-12  # N m
MASS_MODULE = 0.69e-9  # kg (0.69 micrograms)

# Gymnasium 1.x loads no entry-point plugins: register the env ids on import (cheap: no
# Numba compilation, no torch).
from .envs.registration import register_envs as _register  # noqa: E402

_register()

from .envs.parallel import parallel_env  # noqa: E402, F401
