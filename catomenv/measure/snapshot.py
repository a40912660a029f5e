"""Seeing a point: its final state as VTK PolyData (ParaView) and a PNG projection.

``catomenv measure CONFIG --snapshots`` calls a :class:`SnapshotWriter` after every
measured point (lifting and yield). Each point gives ``<kind>_<k>_dH<dH/r>r.vtp`` and a
``.png`` of the same name:

* points: the sphere centres (m), with ``radius_m``, ``role`` (0 fixed, 1 active),
  ``state`` (:data:`BODY_STATES`), ``frame``, ``partner`` (the first weakly bonded body,
  -1 if none), ``index`` (the reconnection index of Sec. 3.3) and ``residual_N`` (|net
  contact + external force|, the body's share of the unbalanced force);
* cells: one vertex per sphere, then one line per live contact between the two centres,
  with ``kind`` (0 frictional, 1 weak, 2 strong; -1 on the vertices), ``fn_N``,
  ``fs_N`` (vector, on body j), ``normal``, ``mobilisation`` (|Fs|/(mu Fn), -1 where
  undefined), ``slip_m`` (over the final approach) and ``flag`` (1 friction below the
  Coulomb limit, 2 friction along its slip, 0 otherwise; see
  :mod:`catomenv.measure.diagnose`).

The VTK files are written with pyevtk (a small pure-Python writer of VTK's XML formats,
numpy only), so ParaView reads them as they are: open the .vtp, colour the lines by
``fn_N`` or ``flag`` and show the points as spheres with ``Glyph`` scaled by
``radius_m``. The PNG is a side view (x-z) coloured by state, with the contacts drawn in
proportion to their force and the flagged ones in red.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import ConfigError
from ..physics.state import ACTIVE, NO_BOND, WEAK
from .diagnose import contact_table
from .equilibrium import SLIDING_TOL

#: per-body state codes of a snapshot
BODY_STATES = {"fixed": 0, "engaged": 1, "released": 2, "removed": 3, "kinematic": 4}


def body_fields(drv) -> dict:
    """Per-body snapshot fields of a :class:`QuasiStaticDriver` (see the module doc)."""
    sim = drv.sim
    b = sim.bodies
    c = sim.contacts()
    partner = np.full(b.n, -1, dtype=np.int64)
    w = c["kind"] == WEAK
    partner[c["j"][w]] = c["i"][w]
    partner[c["i"][w]] = c["j"][w]
    state = np.where(b.dynamic, BODY_STATES["fixed"], BODY_STATES["kinematic"]).astype(np.int64)
    act = b.role == ACTIVE
    state[act] = BODY_STATES["engaged"]
    sc = drv.scene
    rel = np.zeros(b.n, dtype=bool)
    rel[sc.active_ids[drv.released]] = True
    state[act & (rel | (partner < 0))] = BODY_STATES["released"]
    state[drv.removed] = BODY_STATES["removed"]
    res = np.linalg.norm(sim.body_forces + b.force, axis=1) * b.dynamic
    return {
        "radius_m": b.radius.astype(float),
        "role": b.role.astype(np.int64),
        "state": state,
        "frame": b.frame.astype(np.int64),
        "partner": partner,
        "index": b.index.astype(np.int64),
        "residual_N": res,
    }


def contact_fields(drv) -> dict:
    """Per-contact snapshot fields (see the module doc) and the pair ids ``i``, ``j``."""
    t = contact_table(drv)
    mob = t["mobilisation"]
    slipped = np.linalg.norm(t["slip_m"], axis=1) > t["slip_length_m"]
    flag = np.zeros(mob.size, dtype=np.int64)
    flag[t["considered"] & (mob < 1.0 - SLIDING_TOL)] = 1
    flag[t["considered"] & slipped & (t["cos_slip"] > 0)] = 2
    kind = t["kind"].astype(np.int64)
    kind[kind == int(NO_BOND)] = 0
    return {
        "i": t["i"],
        "j": t["j"],
        "kind": kind,
        "fn_N": t["fn"],
        "fs_N": t["fs"],
        "normal": t["normal"],
        "mobilisation": np.where(np.isfinite(mob), mob, -1.0),
        "slip_m": t["slip_m"],
        "flag": flag,
    }


def write_vtp(path: str | Path, pos: np.ndarray, bodies: dict, contacts: dict) -> str:
    """Write one snapshot as VTK XML PolyData (``path`` without or with ``.vtp``); returns
    the file name. ``pos`` (n, 3) m; ``bodies``/``contacts`` as :func:`body_fields` and
    :func:`contact_fields`."""
    from pyevtk.vtk import VtkFile, VtkPolyData

    path = str(path)
    if path.endswith(".vtp"):
        path = path[:-4]
    n = pos.shape[0]
    k = contacts["i"].size
    x, y, z = (np.ascontiguousarray(pos[:, e], dtype=np.float64) for e in range(3))
    v_conn = np.arange(n, dtype=np.int64)
    v_off = np.arange(1, n + 1, dtype=np.int64)
    l_conn = np.ascontiguousarray(np.stack([contacts["i"], contacts["j"]], axis=1).ravel(),
                                  dtype=np.int64)  # fmt: skip
    l_off = np.arange(2, 2 * k + 1, 2, dtype=np.int64)

    def cell(a, fill):
        """Cell data: vertices first (``fill``), then the contact lines."""
        a = np.asarray(a)
        if a.ndim == 2:
            return tuple(np.ascontiguousarray(np.concatenate([np.full(n, fill, float), a[:, e]]))
                         for e in range(3))  # fmt: skip
        return np.ascontiguousarray(np.concatenate([np.full(n, fill, a.dtype), a]))

    cdata = {name: cell(contacts[name], 0 if name != "kind" else -1)
             for name in ("kind", "fn_N", "fs_N", "normal", "mobilisation", "slip_m", "flag")}
    pdata = {name: np.ascontiguousarray(v) for name, v in bodies.items()}
    w = VtkFile(path, VtkPolyData)
    w.openGrid()
    w.openPiece(npoints=n, nverts=n, nlines=k)
    w.openElement("Points")
    w.addData("points", (x, y, z))
    w.closeElement("Points")
    w.openElement("Verts")
    w.addData("connectivity", v_conn)
    w.addData("offsets", v_off)
    w.closeElement("Verts")
    w.openElement("Lines")
    w.addData("connectivity", l_conn)
    w.addData("offsets", l_off)
    w.closeElement("Lines")
    w.openData("Point", scalars="state")
    for name, v in pdata.items():
        w.addData(name, v)
    w.closeData("Point")
    w.openData("Cell", scalars="fn_N")
    for name, v in cdata.items():
        w.addData(name, v)
    w.closeData("Cell")
    w.closePiece()
    w.closeGrid()
    w.appendData((x, y, z))
    w.appendData(v_conn).appendData(v_off)
    w.appendData(l_conn).appendData(l_off)
    for v in pdata.values():
        w.appendData(v)
    for v in cdata.values():
        w.appendData(v)
    w.save()
    return w.getFileName()


_STATE_COLOURS = {0: "#9ecae1", 1: "#d62728", 2: "#fdae6b", 3: "#dddddd", 4: "#636363"}


def write_png(path: str | Path, pos: np.ndarray, bodies: dict, contacts: dict,
              title: str = "") -> None:  # fmt: skip
    """Side view (x-z, m -> units of r) of one snapshot: spheres coloured by state,
    contacts as lines of width ~ |F|, flagged contacts (friction not mobilised) in red."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection, PatchCollection
    from matplotlib.patches import Circle

    rad = bodies["radius_m"]
    r = float(np.median(rad[rad > 0])) if np.any(rad > 0) else 1.0
    show = (rad > 0) & (rad < 50 * r)  # leave out the pump's huge device sphere
    order = np.argsort(pos[:, 1])  # far spheres first
    fig, ax = plt.subplots(figsize=(6, 7))
    patches = [Circle((pos[b, 0] / r, pos[b, 2] / r), rad[b] / r) for b in order if show[b]]
    cols = [_STATE_COLOURS.get(int(bodies["state"][b]), "k") for b in order if show[b]]
    ax.add_collection(PatchCollection(patches, facecolor=cols, edgecolor="k", lw=0.3,
                                      alpha=0.6))  # fmt: skip
    i, j = contacts["i"], contacts["j"]
    keep = show[i] & show[j]
    f = np.linalg.norm(contacts["fn_N"][:, None] * contacts["normal"] + contacts["fs_N"], axis=1)
    seg = np.stack([pos[i][:, [0, 2]], pos[j][:, [0, 2]]], axis=1) / r
    fmax = float(f[keep].max()) if keep.any() else 1.0
    lw = 0.3 + 3.0 * f / max(fmax, 1e-300)
    colour = np.where(contacts["flag"] > 0, "red", np.where(contacts["kind"] == 1, "green",
                                                            "black"))  # fmt: skip
    fric = keep & (contacts["kind"] != 2)
    ax.add_collection(LineCollection(seg[fric], linewidths=lw[fric], colors=colour[fric]))
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.set_xlabel("x / r")
    ax.set_ylabel("z / r")
    ax.set_title(title + "\nred: active/engaged, orange: released; contacts: green weak, "
                 "black frictional, red flagged", fontsize=7)  # fmt: skip
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


class SnapshotWriter:
    """Callback writing each measured point's final state (VTK + PNG) into ``directory``.

    Called by :func:`catomenv.measure.quasistatic.run_program` as
    ``writer(drv, point, kind, k)`` after the point (kind ``"lifting"``/``"yield"``);
    ``written`` lists the files.
    """

    def __init__(self, directory: str | Path, png: bool = True):
        self.directory = Path(directory)
        self.directory.mkdir(parents=True, exist_ok=True)
        self.png = png
        self.written: list[str] = []

    def __call__(self, drv, point, kind: str, k: int) -> None:
        r = drv.scene.r
        stem = self.directory / f"{kind}_{k:03d}_dH{point.dH / r:+.4f}r"
        pos = drv.sim.bodies.pos
        bodies = body_fields(drv)
        contacts = contact_fields(drv)
        self.written.append(write_vtp(stem, pos, bodies, contacts))
        if self.png:
            title = (f"{kind} dH = {point.dH / r:.4f} r: {point.measured * 1e9:.1f} nN, "
                     f"{point.status}")  # fmt: skip
            write_png(str(stem) + ".png", pos, bodies, contacts, title)
            self.written.append(str(stem) + ".png")


def require_dem(fidelity: str) -> None:
    """Snapshots need a DEM state: refuse the analytic fidelity by name."""
    if fidelity == "analytic":
        raise ConfigError("--snapshots needs a DEM fidelity (elastic or rigid-frames); "
                          "fidelity = analytic has no state to write")  # fmt: skip
