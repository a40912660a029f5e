"""Fig. 17 helpers: the sawtooth tooth count and the breakpoint mask (Eqs. (25)-(30))."""

import numpy as np

from catomenv import analytic as an
from catomenv.figures.fig17 import count_teeth, near_breakpoints

R = 65e-6


def test_count_teeth_counts_drops_only():
    assert count_teeth([1.0, 1.1, 0.5, 0.6, 0.7, 0.2]) == 2
    assert count_teeth([1.0, 0.95, 0.9]) == 0  # 5 % steps are not teeth at drop = 0.1
    assert count_teeth([1.0, np.nan, 0.1]) == 0  # no pair of finite neighbours


def test_near_breakpoints_marks_exactly_the_jumps_of_eq_25():
    b = an.pump_breakpoints(R, 4)
    # the straight column (h = 0) is a sliding-direction flip; it recurs every 2r
    assert np.isclose(b, 0.0, atol=1e-9 * R).any()
    dH = np.array([0.0, 2 * R, 0.5 * R, b[1], b[1] + 0.05 * R, 2 * R + b[1]])
    got = near_breakpoints(dH, R, 4, 1e-3 * R)
    assert got.tolist() == [True, True, False, True, False, True]
    # the mask follows the local h of Eq. (7): shifting h_start shifts it
    assert not near_breakpoints(np.array([0.0]), R, 4, 1e-3 * R, h_start=0.3 * R)[0]
    # the analytic force really jumps at the marked points and not at the others
    f = an.pump_force
    eps = 1e-6 * R
    jump = abs(f(b[1] + eps, R, 16e-12, 4, 0.04) / f(b[1] - eps, R, 16e-12, 4, 0.04) - 1)
    smooth = abs(f(0.5 * R + eps, R, 16e-12, 4, 0.04) / f(0.5 * R - eps, R, 16e-12, 4, 0.04) - 1)
    assert jump > 1e-3 > 1e-5 > smooth
