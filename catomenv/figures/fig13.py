"""Fig. 13: sigma_zz of the 8x6 single-window actuator at dH = 0 and dH = r (section y = 2r)."""

from ._stressfig import run_stress

TITLE = "Fig. 13: sigma_zz, 8x6 single-window square actuator, dH = 0 and r (E = 100 MPa)"


def run(out_dir, quick: bool = False):
    return run_stress(out_dir, "fig13", TITLE, "square_8x6_single", (0.0, 1.0), quick)
