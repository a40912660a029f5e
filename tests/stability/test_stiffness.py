"""Soft (E = 1 MPa) and stiff (E = 10 GPa) modules, and a stiffness contrast in one scene.

The quasi-static forces of the paper do not depend on E in the rigid limit (Eq. (16));
the elastic corrections scale with the static overlaps tau/(r kn) / r, 6e-5 for 1 MPa and
6e-9 for 10 GPa, so the M-I force must match Eq. (16) across four decades of E with the
same program settings, and the run must stay stable at the time step of the stiffest body.
"""

import math

import numpy as np
import pytest

from catomenv import analytic as A
from catomenv.config import ModuleConfig
from catomenv.errors import ConfigError
from catomenv.measure.quasistatic import Approach, QuasiStaticDriver
from catomenv.physics import DEMParams, Simulation, critical_dt
from catomenv.scenes import build_m1

R = 65e-6  # m
TAU = 16e-12  # N m
M = 0.69e-9  # kg
E_SOFT, E_STIFF = 1e6, 1e10  # Pa


def _lift(scene, h):
    drv = QuasiStaticDriver(scene, damping=0.3, dt_safety=0.5, approach=Approach())
    a = drv.approach
    drv.relax(10 * a.unbalanced_tol, 10 * a.force_rtol)
    p = drv.increment(drv.creep)
    assert p.converged
    return drv, p


@pytest.mark.parametrize("E", [E_SOFT, 1e8, E_STIFF])
@pytest.mark.parametrize("mu, h_r", [(0.0, 0.5), (0.2, 0.0)])
def test_mi_lifting_force_is_independent_of_E_over_four_decades(E, mu, h_r):
    h = h_r * R
    drv, p = _lift(build_m1(h, mu=mu, E=E), h)
    b = drv.sim.bodies
    assert np.all(np.isfinite(b.pos)) and np.all(np.isfinite(b.vel))
    assert drv.sim.dt == pytest.approx(0.5 * R / math.sqrt(E / (M / (4 / 3 * math.pi * R**3))))
    rigid = A.f_I(h + drv.creep, R, TAU, mu, 1)
    assert p.force == pytest.approx(rigid, rel=5e-3)
    # the overlaps are elastic and tiny: Fn = kn un on the A-C contact, un ~ F / (E r)
    c = drv.sim.contacts()
    assert np.all(c["overlap"][c["fn"] > 0] < 10 * TAU / R / (E * R))


def test_stiffness_contrast_in_one_scene():
    """A soft active module (1 MPa) between a stiff column (10 GPa) and a medium frame
    (100 MPa): the mixed contacts take Yade's harmonic kn, dt comes from the stiffest body,
    and the force is still Eq. (16)."""
    h = 0.3 * R
    sc = build_m1(h, mu=0.1, E=1e8)
    b = sc.bodies
    young = np.full(b.n, 1e8)
    young[sc.lower_ids] = E_STIFF
    young[sc.active_ids] = E_SOFT
    b.young[:] = young
    drv, p = _lift(sc, h)
    sim = drv.sim
    assert sim.critical_dt == pytest.approx(critical_dt(b))
    assert sim.critical_dt == pytest.approx(R / math.sqrt(E_STIFF / (M / (4 / 3 * math.pi * R**3))))
    c = sim.contacts()
    a = int(sc.active_ids[0])
    for other, e_other in ((int(sc.upper_ids[0]), 1e8), (int(sc.meta["b_ids"][2]), E_STIFF)):
        k = np.flatnonzero(
            ((c["i"] == a) & (c["j"] == other)) | ((c["j"] == a) & (c["i"] == other))
        )
        assert k.size == 1, other
        k = int(k[0])
        kn = 2 * E_SOFT * R * e_other * R / (E_SOFT * R + e_other * R)
        assert c["fn"][k] > 0
        assert c["fn"][k] / c["overlap"][k] == pytest.approx(kn, rel=1e-9)
    assert p.force == pytest.approx(A.f_I(h + drv.creep, R, TAU, 0.1, 1), rel=5e-3)
    assert np.all(np.isfinite(sim.bodies.pos))


def test_dt_of_the_soft_module_is_refused_in_a_contrast_scene():
    sc = build_m1(0.0, E=E_SOFT)
    sc.bodies.young[sc.lower_ids] = E_STIFF
    soft_dt = R / math.sqrt(E_SOFT / (M / (4 / 3 * math.pi * R**3)))
    with pytest.raises(ConfigError, match=r"DEMParams\.dt = .*above the critical"):
        Simulation(sc.bodies, sc.materials, DEMParams(dt=0.5 * soft_dt))


@pytest.mark.parametrize("E", [1e4, 1e13, -1e8, math.nan, math.inf])
def test_module_E_outside_the_supported_range_is_refused(E):
    with pytest.raises(ConfigError, match=r"module\.E"):
        ModuleConfig(E=E)
