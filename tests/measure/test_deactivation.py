"""Deactivated modules (Sec. 3.1.1, Fig. 4(e)): release vs remove.

Eq. (1) counts only the modules of groups 1 and 2; a module past the end of its line
exerts nothing. ``program.deactivation = remove`` takes it out of the mechanics; the default
``release`` leaves a free sphere between the sliding layers. Fig. 8's actuator (8x2 single
window, mu = 0.2, E = 200 MPa) on the Fig. 8 point spacing (0.2 r), past the first
deactivation (dH = 3.4 r).
"""

import numpy as np
import pytest

from catomenv.config import configs_dir, load_config
from catomenv.errors import ConfigError
from catomenv.measure.quasistatic import (
    Approach,
    analytic_columns,
    driver_from_config,
    run_program,
)

R = 65e-6
#: dH (units of r) after the first deactivation, away from the 2r multiple (4 r, the dip)
LATE = (3.8, 4.2, 4.4)


def _cfg(mode):
    # the fixed program (tolerance 0): the converged one re-measures the scattered points
    # (docs/reproduction.md: most of the scatter was friction the fast program left)
    return load_config(configs_dir() / "square_8x2_single.yaml").with_overrides(
        {"module.E": 200e6, "program.deactivation": mode, "program.kind": "lifting",
         "program.dH_start_r": 0.0, "program.dH_end_r": 4.4, "program.n_points": 23,
         "program.tolerance": 0.0}
    )  # fmt: skip


def _late_deviation(mode):
    cfg = _cfg(mode)
    a = run_program(cfg).arrays()
    dev = a["lifting_N"] / analytic_columns(cfg, a["dH_m"])["analytic_lifting_N"] - 1.0
    d = a["dH_m"] / R
    return np.array([dev[np.argmin(abs(d - x))] for x in LATE])


def test_removed_modules_follow_eq_1_released_ones_scatter():
    removed = _late_deviation("remove")
    released = _late_deviation("release")
    assert np.all(np.abs(removed) < 5e-3), removed
    # the free spheres of "release" push or brake the sliding layers: percent-level errors
    assert np.sum(np.abs(released) > 2e-2) >= 2, released


def test_remove_takes_the_module_out_of_every_contact():
    cfg = _cfg("remove").with_overrides({"program.dH_end_r": 3.6, "program.n_points": 19})
    drv = driver_from_config(cfg)
    drv.relax(1e-3, 1e-3)
    while drv.dH < 3.6 * R - 1e-12:
        drv.increment(0.2 * R)
    gone = np.flatnonzero(drv.removed)
    assert gone.size > 0 and drv.released.sum() == gone.size
    b = drv.sim.bodies
    assert np.all(b.radius[gone] == 0.0) and not b.dynamic[gone].any()
    assert np.all(b.vel[gone] == 0.0) and np.all(b.angvel[gone] == 0.0)
    c = drv.sim.contacts()
    touch = np.isin(c["i"], gone) | np.isin(c["j"], gone)
    assert np.all(c["fn"][touch] == 0.0) and np.all(c["fs"][touch] == 0.0)
    assert np.all(drv.sim.stress()[gone] == 0.0)


def test_deactivation_mode_is_validated():
    with pytest.raises(ConfigError, match="deactivation"):
        Approach(deactivation="delete")
    with pytest.raises(ConfigError, match="program.deactivation"):
        _cfg("vanish")
