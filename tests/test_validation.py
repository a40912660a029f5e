"""The shared range checks and the CLI's user-error path."""

import math

import numpy as np
import pytest

from catomenv.cli import main
from catomenv.errors import ConfigError
from catomenv.physics import STRONG, WEAK, Bodies, MaterialTable
from catomenv.validation import check_choice, check_int, check_keys, check_real


def test_check_real_names_parameter_and_range():
    assert check_real("mu", 0.2, 0.0, 1.0) == 0.2
    with pytest.raises(ConfigError, match=r"mu = 1.5 is out of range; allowed \[0.0, 1.0\]"):
        check_real("mu", 1.5, 0.0, 1.0)
    with pytest.raises(ConfigError, match="E must be finite"):
        check_real("E", math.nan, 0.0)
    with pytest.raises(ConfigError, match=r"allowed \(0.0, inf\] Pa"):
        check_real("E", 0.0, 0.0, lo_open=True, unit="Pa")
    with pytest.raises(ConfigError, match="must be a real number"):
        check_real("tau", "abc")


def test_check_int_choice_keys():
    assert check_int("Nz", 8, 1) == 8
    assert check_int("Nz", 8.0, 1) == 8
    with pytest.raises(ConfigError, match="Nz = 0 is out of range"):
        check_int("Nz", 0, 1)
    with pytest.raises(ConfigError, match="must be an integer"):
        check_int("Nz", 2.5, 1)
    with pytest.raises(ConfigError, match="window = 3 is not allowed"):
        check_choice("window", 3, (1, 2))
    with pytest.raises(ConfigError, match=r"unknown key\(s\) \['muu'\] in scene"):
        check_keys("scene", {"mu": 0.1, "muu": 0.2}, ["mu", "E"])


def test_bodies_refuse_bad_arrays():
    pos = np.zeros((2, 3))
    b = Bodies.spheres(pos, 65e-6, 0.69e-9, 1e8)
    assert b.inertia == pytest.approx(0.4 * 0.69e-9 * 65e-6**2)
    with pytest.raises(ConfigError, match="radius must be > 0"):
        Bodies.spheres(pos, -1.0, 0.69e-9, 1e8)
    with pytest.raises(ConfigError, match="pos contains NaN"):
        Bodies.spheres(np.full((2, 3), np.nan), 65e-6, 0.69e-9, 1e8)
    joined = Bodies.concatenate([b, b])
    assert joined.n == 4


def test_material_table_symmetrises_pairs():
    t = MaterialTable.from_pairs(3, {(0, 0): STRONG, (0, 2): WEAK})
    assert t.bond[2, 0] == WEAK and t.bond[1, 1] == 0
    with pytest.raises(ConfigError, match="outside 0..2"):
        MaterialTable.from_pairs(3, {(0, 5): WEAK})


def test_cli_reports_user_errors_without_traceback(capsys):
    assert main(["reproduce", "fig999"]) == 2
    err = capsys.readouterr().err
    assert "error: figure 'fig999' is not reproducible" in err
    assert "Traceback" not in err
