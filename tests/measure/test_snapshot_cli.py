"""``catomenv measure --snapshots`` (VTK PolyData + PNG per point) and the evidence
columns of force.csv; the mobilisation kernels on hand-made states."""

import json
import xml.etree.ElementTree as ET

import numpy as np

from catomenv.cli import main
from catomenv.config import configs_dir
from catomenv.measure import read_csv
from catomenv.physics.mobilisation import contact_slip, friction_mobilisation
from catomenv.physics.state import NO_BOND, WEAK


def test_measure_writes_status_columns_and_snapshots(tmp_path):
    cfg = tmp_path / "m1.yaml"
    cfg.write_text((configs_dir() / "primitive_m1.yaml").read_text()
                   .replace("n_points: 25", "n_points: 2"))  # fmt: skip
    out = tmp_path / "o"
    assert main(["measure", str(cfg), "--out", str(out), "--no-progress", "--snapshots",
                 "--tolerance", "0.02"]) == 0  # fmt: skip
    cols = read_csv(out / "force.csv")
    assert list(cols["lifting_status"]) == ["converged", "converged"]
    assert list(cols["yield_status"]) == ["converged", "converged"]
    for key in ("lifting_estimate_rel", "lifting_creep_s0", "lifting_speed_m_per_s",
                "lifting_friction_deficit_rel", "lifting_unique", "yield_measured_N"):  # fmt: skip
        assert np.all(np.isfinite(cols[key]))
    s = json.loads((out / "summary.json").read_text())
    assert s["tolerance"] == 0.02 and s["lifting_converged"] == 2
    snaps = sorted((out / "snapshots").glob("*.vtp"))
    assert len(snaps) == 4 and len(list((out / "snapshots").glob("*.png"))) == 4
    # the XML header of the PolyData: one point and one vertex per sphere, one line per contact
    head = snaps[0].read_bytes().split(b"<AppendedData")[0] + b"</VTKFile>"
    piece = ET.fromstring(head).find("PolyData/Piece")
    n = int(piece.get("NumberOfPoints"))
    assert n == 7 and int(piece.get("NumberOfVerts")) == n
    assert int(piece.get("NumberOfLines")) >= 2  # the weak bond to B0 and the pushed contact C
    names = {a.get("Name") for a in piece.iter("DataArray")}
    assert {"radius_m", "role", "state", "partner", "fn_N", "fs_N", "mobilisation",
            "flag"} <= names  # fmt: skip


def test_slip_is_zero_for_rolling_and_the_translation_for_sliding():
    r = 1.0
    pos0 = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0]])
    q0 = np.array([[1.0, 0, 0, 0], [1.0, 0, 0, 0]])
    n = np.array([[1.0, 0.0, 0.0]])
    ci, cj = np.array([0]), np.array([1])
    rad = np.array([r, r])
    # j slides up by 0.01 without turning: slip of j relative to i = +0.01 z
    pos = pos0.copy()
    pos[1, 2] = 0.01
    s = contact_slip(pos, q0, pos0, q0, rad, ci, cj, n, np.zeros(1))
    assert np.allclose(s, [[0.0, 0.0, 0.01]], atol=1e-12)
    # j rolls on i without slip: its centre moves up by r*phi*2 ... i.e. rotation about y by
    # -phi with the centre following the arc; to first order the material points coincide
    phi = 1e-4
    pos = pos0.copy()
    pos[1] = [2.0 * np.cos(phi), 0.0, 2.0 * np.sin(phi)]
    q = q0.copy()
    q[1] = [np.cos(-phi), 0.0, np.sin(-phi), 0.0]  # rotation by -2 phi about y
    nn = np.array([[np.cos(phi), 0.0, np.sin(phi)]])
    s = contact_slip(pos, q, pos0, q0, rad, ci, cj, nn, np.zeros(1))
    assert np.linalg.norm(s) < 1e-7


def test_mobilisation_is_one_at_the_coulomb_limit_and_undefined_for_bonds():
    fn = np.array([2.0, 2.0, 2.0])
    fs = np.array([[0.2, 0.0, 0.0], [0.1, 0.0, 0.0], [5.0, 0.0, 0.0]])
    kind = np.array([NO_BOND, NO_BOND, WEAK], dtype=np.int8)
    ci, cj = np.array([0, 0, 0]), np.array([1, 1, 1])
    mob, lam = friction_mobilisation(fn, fs, kind, ci, cj, np.array([0.1, 0.1]),
                                     np.array([1e8, 1e8]), np.array([0.3, 0.3]),
                                     np.array([1e-4, 1e-4]), int(NO_BOND))  # fmt: skip
    assert mob[0] == 1.0 and mob[1] == 0.5 and np.isnan(mob[2])
    assert lam[0] == 0.1 * 2.0 / (0.3 * 1e8 * 1e-4) and lam[2] == 0.0
