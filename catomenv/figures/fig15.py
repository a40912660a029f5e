"""Fig. 15: sigma_zz of the 12x6 double-window actuator at dH = 0 and dH = r (section y = 2r)."""

from ._stressfig import run_stress

TITLE = "Fig. 15: sigma_zz, 12x6 double-window square actuator, dH = 0 and r (E = 100 MPa)"


def run(out_dir, quick: bool = False):
    return run_stress(out_dir, "fig15", TITLE, "square_12x6_double", (0.0, 1.0), quick)
