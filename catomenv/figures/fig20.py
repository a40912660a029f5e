"""Fig. 20: sigma_zz of the Nz = 10 pump at the initial and an intermediate stage (dH = 0, r/2)."""

from ._stressfig import run_stress

TITLE = "Fig. 20: sigma_zz, pump Nz = 10, mu = 0.04, dH = 0 and r/2 (E = 100 MPa)"


def run(out_dir, quick: bool = False):
    return run_stress(out_dir, "fig20", TITLE, "pump_nz10", (0.0, 0.5), quick)
