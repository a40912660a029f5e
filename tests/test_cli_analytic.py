"""CLI tests: ``catomenv analytic`` and ``catomenv reproduce fig18/fig19`` into tmp_path."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest

from catomenv import analytic as A
from catomenv.cli import main

R = 65e-6
TAU = 16e-12


def read_csv(path):
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    return rows[0], rows[1:]


def test_cli_square_csv(tmp_path, capsys):
    assert (
        main(
            [
                "analytic",
                "square",
                "--Nz",
                "8",
                "--Nx",
                "2",
                "--mu",
                "0.2",
                "--points",
                "401",
                "--out",
                str(tmp_path),
            ]
        )
        == 0
    )
    head, rows = read_csv(tmp_path / "analytic_square.csv")
    assert head[:4] == ["dH_m", "F_lifting_N", "F_yield_N", "F_frictionless_N"]
    assert (tmp_path / "analytic_square.png").stat().st_size > 10_000
    data = np.array([[float(x) for x in r] for r in rows])
    assert data.shape == (401, len(head))
    # dH = 0: 12 modules per level x ceil(7/2) = 4 levels, each at alpha = 0 pushing with
    # tau/(r (1 + mu)) (lifting), tau/r (frictionless), tau/(r (1 - mu)) (yield)
    assert data[0, 1] == pytest.approx(48 * TAU / (R * 1.2), rel=1e-9)
    assert data[0, 3] == pytest.approx(48 * TAU / R, rel=1e-9)
    assert data[0, 2] == pytest.approx(48 * TAU / (R * 0.8), rel=1e-9)
    lift, yld, free = data[:, 1], data[:, 2], data[:, 3]
    pushing = free > 0
    assert np.all(lift[pushing] < free[pushing]) and np.all(free[pushing] < yld[pushing])
    assert np.isinf(yld).any()  # wedged near the alignment in group 2 (Eqs. (20)-(21))
    assert lift[-1] == 0.0  # fully extended
    assert "eta" in capsys.readouterr().out


def test_cli_pump_csv(tmp_path):
    assert (
        main(
            [
                "analytic",
                "pump",
                "--Nz",
                "10",
                "--mu",
                "0.04",
                "--points",
                "301",
                "--out",
                str(tmp_path),
            ]
        )
        == 0
    )
    head, rows = read_csv(tmp_path / "analytic_pump.csv")
    assert head[0] == "dH_m" and "F_lifting_N" in head and "F_yield_N" in head
    data = np.array([[float(x) for x in r] for r in rows])
    dH = data[:, head.index("dH_m")]
    F = data[:, head.index("F_lifting_N")]
    assert dH[-1] == pytest.approx(2 * R)
    np.testing.assert_allclose(F, A.pump_force(dH, R, TAU, 10, 0.04), rtol=1e-12)
    # dH = 0 and 2r are the same configuration (period 2r, Eq. (7))
    assert F[0] == pytest.approx(F[-1], rel=1e-9)
    assert (tmp_path / "analytic_pump.png").stat().st_size > 10_000


def test_cli_bad_input_is_one_line_error(tmp_path, capsys):
    assert main(["analytic", "pump", "--Nz", "0", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "Nz" in err and "Traceback" not in err


def test_reproduce_fig18(tmp_path, capsys):
    assert main(["reproduce", "fig18", "--quick", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "Fig. 18" in out and (tmp_path / "fig18.png").exists()
    head, rows = read_csv(tmp_path / "fig18.csv")
    assert head == ["mu", "Nz", "dH_m", "F_lifting_per_module_N"]
    mus = {float(r[0]) for r in rows}
    nzs = {int(r[1]) for r in rows}
    assert mus == {0.0, 0.04} and len(nzs) == 4
    # per-module force of one module at mu = 0: tau/(k r cos alpha), alpha in I_alpha^III
    f1 = np.array([float(r[3]) for r in rows if float(r[0]) == 0 and int(r[1]) == 1])
    k = math.sqrt(3) / 2
    assert f1.min() == pytest.approx(TAU / (k * R), rel=1e-4)
    assert f1.max() == pytest.approx(TAU / (k * R * math.sqrt(1 - 1 / (4 * k * k))), rel=1e-3)


def test_reproduce_fig19(tmp_path, capsys):
    import catomenv.figures.fig19 as fig19

    rows = fig19.run(tmp_path, quick=True)
    assert (tmp_path / "fig19.csv").exists() and (tmp_path / "fig19.png").exists()
    eta0 = np.array([r["eta(mu=0)"] for r in rows])
    np.testing.assert_allclose(eta0, 1.0, atol=1e-6)  # frictionless: scalable (Fig. 19(a))
    for key in ("eta(mu=0.02)", "eta(mu=0.04)", "eta(mu=0.08)"):
        e = np.array([r[key] for r in rows])
        assert np.all(np.diff(e) < 0) and np.all(e < 1)  # drops with height
    assert rows[-1]["eta(mu=0.08)"] < rows[-1]["eta(mu=0.02)"]
    head, data = read_csv(tmp_path / "fig19.csv")
    assert head == ["panel", "Nz", "mu", "eta"]
    assert {r[0] for r in data} == {"a", "b"}
