"""Yade 2023.02a as the reference simulator of the benchmarks (never used by tests).

Everything here is pure Python and importable without Yade. The reference scenes are the
self-contained Yade scripts in ``catomenv/bench/yade_scripts/``; each one reads a JSON
parameter file named by ``$CATOMENV_YADE_PARAMS`` and writes a JSON result to
``$CATOMENV_YADE_OUT``. They are run as ``yade -j1 -n -x <script>`` (single thread, no GUI,
exit when done). The scenes and the measured numbers are described in
``docs/yade-reference.md``. SI units throughout.
"""

from __future__ import annotations

import json
import math
import os
import resource
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

from ..errors import CatomenvError, ConfigError
from ..validation import check_int, check_real

SCRIPTS_DIR = Path(__file__).with_name("yade_scripts")
_ENV_EXE = "CATOMENV_YADE"  # optional path of the yade executable


def yade_executable() -> str | None:
    """Path of the ``yade`` executable ($CATOMENV_YADE or ``yade`` on PATH), or None."""
    exe = os.environ.get(_ENV_EXE) or "yade"
    return shutil.which(exe)


def yade_available() -> bool:
    """True if a ``yade`` executable is found (see :func:`yade_executable`)."""
    return yade_executable() is not None


def scripts() -> list[str]:
    """Names of the runnable Yade scripts (``yade_scripts/*.py``; ``_*.py`` are modules they
    import, e.g. ``_shared.py``)."""
    return sorted(p.stem for p in SCRIPTS_DIR.glob("*.py") if not p.stem.startswith("_"))


def _script_path(name: str) -> Path:
    stem = name[:-3] if name.endswith(".py") else name
    path = SCRIPTS_DIR / f"{stem}.py"
    if stem.startswith("_") or not path.is_file():
        known = scripts()
        raise ConfigError(f"Yade script {name!r} unknown; choose one of {known}")
    return path


def _tail(text: str, n: int = 25) -> str:
    return "\n".join(text.strip().splitlines()[-n:])


def run_yade_script(
    name: str, params: dict, timeout: float = 600.0, usage: dict | None = None
) -> dict:
    """Run ``yade -j1 -n -x yade_scripts/<name>.py`` with ``params`` and return its JSON result.

    Parameters
    ----------
    name : str
        Script name in ``catomenv/bench/yade_scripts`` (with or without ``.py``).
    params : dict
        JSON-serialisable parameters (SI units); they override the script's defaults.
    timeout : float
        Wall-clock limit in s, in (0, 86400].
    usage : dict, optional
        Filled with the Yade process's ``cpu_s`` (user + system CPU time of the child,
        getrusage; start-up included) and ``wall_s`` (s).

    Raises
    ------
    CatomenvError
        If Yade is not installed, times out, exits with an error (the message carries the
        tail of Yade's stderr) or writes no valid JSON.
    """
    timeout = check_real("timeout", timeout, 0.0, 86400.0, lo_open=True, unit="s")
    script = _script_path(name)
    exe = yade_executable()
    if exe is None:
        where = os.environ.get(_ENV_EXE)
        hint = f"$CATOMENV_YADE = {where!r} is not executable" if where else "no 'yade' on PATH"
        raise CatomenvError(
            f"Yade is not available ({hint}); install it with `apt-get install yade` "
            "(or point $CATOMENV_YADE at the executable) to run the reference benchmarks"
        )
    try:
        payload = json.dumps(params)
    except (TypeError, ValueError) as e:
        raise ConfigError(f"params must be JSON-serialisable: {e}") from None
    with tempfile.TemporaryDirectory(prefix="catomenv-yade-") as tmp:
        p_path = os.path.join(tmp, "params.json")
        o_path = os.path.join(tmp, "result.json")
        with open(p_path, "w") as f:
            f.write(payload)
        env = dict(os.environ, CATOMENV_YADE_PARAMS=p_path, CATOMENV_YADE_OUT=o_path)
        cmd = [exe, "-j1", "-n", "-x", str(script)]
        r0, w0 = resource.getrusage(resource.RUSAGE_CHILDREN), time.perf_counter()
        try:
            proc = subprocess.run(
                cmd, cwd=tmp, env=env, capture_output=True, text=True, timeout=timeout
            )
        except subprocess.TimeoutExpired as e:
            err = e.stderr or ""
            if isinstance(err, bytes):
                err = err.decode(errors="replace")
            raise CatomenvError(
                f"Yade script {script.name} timed out after {timeout:g} s; "
                f"stderr tail:\n{_tail(err)}"
            ) from None
        if usage is not None:
            r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
            usage["cpu_s"] = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
            usage["wall_s"] = time.perf_counter() - w0
        if proc.returncode != 0:
            raise CatomenvError(
                f"Yade script {script.name} failed (exit code {proc.returncode}); "
                f"stderr tail:\n{_tail(proc.stderr)}"
            )
        try:
            with open(o_path) as f:
                return json.load(f)
        except (OSError, ValueError) as e:
            raise CatomenvError(
                f"Yade script {script.name} wrote no valid result ({e}); "
                f"stderr tail:\n{_tail(proc.stderr)}"
            ) from None


def bench_dem_packing(
    nx: int = 13,
    ny: int = 13,
    nz: int = 10,
    young: float = 1e8,
    steps: int = 2000,
    torque_every: int = 7,
    *,
    ks_ratio: float = 0.3,
    damping: float = 0.3,
    dt_factor: float = 0.3,
    warmup: int = 50,
    timeout: float = 900.0,
) -> dict:
    """Yade throughput on a strongly bonded simple-cubic packing (scene in docs/yade-reference.md).

    nx*ny*nz catoms (r = 65 um, m = 0.69 ug) at spacing 2r, every touching pair a strong
    bond (CohFrictMat, momentRotationLaw, cohesion 1e12 Pa), bottom layer blocked, torque
    16 pN m about z on every body with id % torque_every == 0, young E (Pa),
    ks/kn = ks_ratio, Cundall damping, dt = dt_factor * PWaveTimeStep (s). Only ``steps``
    steps after ``warmup`` are timed, single thread.

    Returns
    -------
    dict
        ``steps_per_s``, ``contact_updates_per_s`` (steps * contacts / wall), ``n_bodies``,
        ``n_contacts``, ``wall_s`` (s), plus ``dt_s``, ``pwave_dt_s``, ``n_bonds_initial``,
        ``n_bonds_final``, ``n_torqued``, ``max_displacement_m``, ``yade_version``, ``params``.
    """
    params = {
        "nx": check_int("nx", nx, 1, 200),
        "ny": check_int("ny", ny, 1, 200),
        "nz": check_int("nz", nz, 1, 200),
        "young": check_real("young", young, 0.0, 1e12, lo_open=True, unit="Pa"),
        "steps": check_int("steps", steps, 1, 10**8),
        "torque_every": check_int("torque_every", torque_every, 1, 10**9),
        "ks_ratio": check_real("ks_ratio", ks_ratio, 0.0, 10.0),
        "damping": check_real("damping", damping, 0.0, 1.0, hi_open=True),
        "dt_factor": check_real("dt_factor", dt_factor, 0.0, 2.0, lo_open=True),
        "warmup": check_int("warmup", warmup, 0, 10**8),
    }
    return run_yade_script("dem_packing", params, timeout)


def mi_primitive(
    mu: float = 0.2,
    young: float = 1e8,
    ks_ratio: float = 0.3,
    damping: float = 0.3,
    n_points: int = 12,
    h_range: tuple[float, float] | None = None,
    *,
    down_step: float | None = None,
    move_steps: int = 40000,
    down_steps: int = 4000,
    relax_tol: float = 1e-4,
    avg_steps: int = 100,
    dt_factor: float = 0.3,
    do_yield: bool = True,
    timeout: float = 1800.0,
) -> dict:
    """Yade lifting and yield forces of the M-I primitive vs Eq. (16) (Appendix A.1, Fig. 21).

    Fixed column B (B0 at the origin), active module A weakly bonded to B0 under torque
    16 pN m, module C at (2r, 2r + h) moved vertically with the Fig. 7 program: smooth move
    up to each h (``move_steps`` steps), relax until unbalancedForce < ``relax_tol``, average
    the vertical force on C over ``avg_steps`` steps (lifting force, Eq. (16) with eps = +1);
    then move down by ``down_step`` (m, default 1e-4 r) in ``down_steps`` steps, relax,
    average (yield force, eps = -1). ``h_range`` = (h_lo, h_hi) in m; default alpha in
    [-25 deg, 50 deg] of I_alpha = [-30 deg, 60 deg). mu = tan(frictionAngle).

    Returns
    -------
    dict
        ``points``: list of dicts with ``h_m``, ``h_over_r``, ``alpha_deg``, ``lifting_N``,
        ``analytic_lifting_N``, ``rel_dev_lifting``, ``h_yield_m``, ``yield_N``,
        ``analytic_yield_N`` (None when wedged), ``wedged_analytic``, ``rel_dev_yield``,
        ``relax_steps_lifting``, ``relax_steps_yield``, ``steps``, ``wall_s_lifting``,
        ``wall_s_yield``, ``wall_s`` (s per measured point); and ``max_abs_rel_dev_lifting``,
        ``max_abs_rel_dev_yield``, ``mean_abs_rel_dev_*``, ``wall_s``, ``wall_s_per_point``,
        ``steps_total``, ``bonds``, ``dt_s``, ``down_step_m``, ``yade_version``, ``params``.
    """
    r = 65e-6
    params = {
        "mu": check_real("mu", mu, 0.0, 1.0),
        "young": check_real("young", young, 0.0, 1e12, lo_open=True, unit="Pa"),
        "ks_ratio": check_real("ks_ratio", ks_ratio, 0.0, 10.0),
        "damping": check_real("damping", damping, 0.0, 1.0, hi_open=True),
        "n_points": check_int("n_points", n_points, 1, 10000),
        "move_steps": check_int("move_steps", move_steps, 1, 10**9),
        "down_steps": check_int("down_steps", down_steps, 1, 10**9),
        "relax_tol": check_real("relax_tol", relax_tol, 0.0, 1.0, lo_open=True),
        "avg_steps": check_int("avg_steps", avg_steps, 1, 10**8),
        "dt_factor": check_real("dt_factor", dt_factor, 0.0, 2.0, lo_open=True),
        "do_yield": bool(do_yield),
    }
    if down_step is not None:
        params["down_step"] = check_real("down_step", down_step, 0.0, 0.1 * r, lo_open=True)
    if h_range is not None:
        # I_alpha = [-30 deg, 60 deg) (k = 1) maps to h in about [-1.018 r, 1.464 r).
        h_min = 2 * r * (-0.5 + math.sqrt(1 - (1 - math.cos(math.pi / 6)) ** 2)) - 2 * r
        h_max = 2 * r * math.sqrt(3.0) - 2 * r
        try:
            h_lo, h_hi = h_range
        except (TypeError, ValueError):
            raise ConfigError(
                f"h_range must be a pair (h_lo, h_hi) in m, got {h_range!r}"
            ) from None
        h_lo = check_real("h_range[0]", h_lo, h_min, h_max, hi_open=True, unit="m")
        h_hi = check_real("h_range[1]", h_hi, h_lo, h_max, hi_open=True, unit="m")
        params["h_range"] = [h_lo, h_hi]
    return run_yade_script("mi_primitive", params, timeout)


def _elongation_params(
    n_points,
    dH_range,
    dH_points,
    mu,
    young,
    ks_ratio,
    damping,
    do_yield,
    down_step,
    move_steps,
    down_steps,
    relax_tol,
    avg_steps,
    dt_factor,
    reconnect_every,
    dH_max,
) -> dict:
    r = 65e-6
    params = {
        "mu": check_real("mu", mu, 0.0, 1.0),
        "young": check_real("young", young, 0.0, 1e12, lo_open=True, unit="Pa"),
        "ks_ratio": check_real("ks_ratio", ks_ratio, 0.0, 10.0),
        "damping": check_real("damping", damping, 0.0, 1.0, hi_open=True),
        "n_points": check_int("n_points", n_points, 1, 10000),
        "do_yield": bool(do_yield),
        "move_steps": check_int("move_steps", move_steps, 1, 10**9),
        "down_steps": check_int("down_steps", down_steps, 1, 10**9),
        "relax_tol": check_real("relax_tol", relax_tol, 0.0, 1.0, lo_open=True),
        "avg_steps": check_int("avg_steps", avg_steps, 1, 10**8),
        "dt_factor": check_real("dt_factor", dt_factor, 0.0, 2.0, lo_open=True),
        "reconnect_every": check_int("reconnect_every", reconnect_every, 1, 10**6),
    }
    if down_step is not None:
        params["down_step"] = check_real("down_step", down_step, 0.0, 0.1 * r, lo_open=True)
    if dH_points is not None:
        pts = [
            check_real(f"dH_points[{i}]", x, 0.0, dH_max, unit="m") for i, x in enumerate(dH_points)
        ]
        if not pts:
            raise ConfigError("dH_points must not be empty")
        params["dH_points"] = pts
    elif dH_range is not None:
        try:
            lo, hi = dH_range
        except (TypeError, ValueError):
            raise ConfigError(f"dH_range must be a pair (lo, hi) in m, got {dH_range!r}") from None
        lo = check_real("dH_range[0]", lo, 0.0, dH_max, unit="m")
        hi = check_real("dH_range[1]", hi, lo, dH_max, unit="m")
        params["dH_range"] = [lo, hi]
    return params


def square_4x1_points(
    mu: float = 0.0,
    young: float = 1e8,
    ks_ratio: float = 0.3,
    damping: float = 0.3,
    n_points: int = 24,
    dH_range: tuple[float, float] | None = None,
    *,
    Nz: int = 4,
    dH_points: list[float] | None = None,
    do_yield: bool = False,
    down_step: float | None = None,
    move_steps: int = 40000,
    down_steps: int = 4000,
    relax_tol: float = 1e-4,
    avg_steps: int = 100,
    dt_factor: float = 0.3,
    reconnect_every: int = 1,
    dynamic_frames: bool = False,
    timeout: float = 3600.0,
) -> dict:
    """Yade force-elongation points of the Nz x 1 single-window square actuator vs Eq. (1).

    Scene and program in docs/yade-reference.md (frame E = centre line + top plane moved up
    by dH (m), frame O = ring + bottom plane static, 4 ceil((Nz-1)/2) active modules with
    index-based reconnection every ``reconnect_every`` steps). Default dH in
    [0.05 r, 3.3 r] (r = 65 um): spacing <= 0.15 r per point keeps the moves quasi-static.
    ``dynamic_frames=True`` makes the centre-line and ring modules dynamic (held by their
    strong bonds, elastic frames as in catomenv's scene); only the two planes stay kinematic
    (bottom fixed, top moved by dH). Default False: both frames rigid.

    Returns
    -------
    dict
        ``points``: list of dicts with ``dH_m``, ``dH_over_2r``, ``lifting_N`` (vertical
        force on frame E), ``force_on_O_N``, ``analytic_lifting_N`` (Eq. (1), None if
        wedged), ``n1``, ``n2`` (Eqs. (4)-(5)), ``rel_dev_lifting``, ``weak_bonds``,
        ``relax_steps_lifting``, ``steps``, ``wall_s`` (s per point) and, with do_yield,
        ``dH_yield_m``, ``yield_N``, ``analytic_yield_N``, ``rel_dev_yield``; plus
        ``wall_s_per_point``, ``n_bodies``, ``n_active``, ``max_abs_rel_dev_lifting``,
        ``steps_total``, ``dt_s``, ``yade_version``, ``params``.
    """
    r = 65e-6
    params = _elongation_params(
        n_points,
        dH_range,
        dH_points,
        mu,
        young,
        ks_ratio,
        damping,
        do_yield,
        down_step,
        move_steps,
        down_steps,
        relax_tol,
        avg_steps,
        dt_factor,
        reconnect_every,
        dH_max=2 * r * check_int("Nz", Nz, 2, 100),
    )
    params["Nz"] = Nz
    params["dynamic_frames"] = bool(dynamic_frames)
    return run_yade_script("square_actuator", params, timeout)


def pump_column_points(
    Nz: int = 4,
    mu: float = 0.0,
    young: float = 1e8,
    ks_ratio: float = 0.3,
    damping: float = 0.3,
    n_points: int = 14,
    dH_range: tuple[float, float] | None = None,
    *,
    dH_points: list[float] | None = None,
    do_yield: bool = False,
    down_step: float | None = None,
    move_steps: int = 40000,
    down_steps: int = 4000,
    relax_tol: float = 1e-4,
    avg_steps: int = 100,
    dt_factor: float = 0.3,
    reconnect_every: int = 1,
    timeout: float = 3600.0,
) -> dict:
    """Yade force-elongation points of a one-column pump with Nz modules vs Eqs. (6), (25).

    Scene and program in docs/yade-reference.md (two double-column walls 2 sqrt(3) r apart,
    Nz counter-rotating active modules, box-shaped measuring device moved up by dH (m),
    index-based reconnection every ``reconnect_every`` steps). Default dH in [0.05 r, 1.9 r].

    Returns
    -------
    dict
        ``points``: list of dicts with ``dH_m``, ``dH_over_2r``, ``h_m`` (Eq. (7)),
        ``lifting_N`` (vertical force on the device), ``analytic_lifting_N`` (Eq. (26),
        None if wedged), ``rel_dev_lifting``, ``weak_bonds``, ``active_z_over_r``,
        ``relax_steps_lifting``, ``steps``, ``wall_s`` (s per point) and, with do_yield,
        ``dH_yield_m``, ``yield_N``, ``analytic_yield_N``, ``rel_dev_yield``; plus
        ``wall_s_per_point``, ``sides``, ``levels``, ``initial_positions_over_r``,
        ``max_abs_rel_dev_lifting``, ``steps_total``, ``dt_s``, ``yade_version``, ``params``.
    """
    r = 65e-6
    Nz = check_int("Nz", Nz, 1, 100)
    params = _elongation_params(
        n_points,
        dH_range,
        dH_points,
        mu,
        young,
        ks_ratio,
        damping,
        do_yield,
        down_step,
        move_steps,
        down_steps,
        relax_tol,
        avg_steps,
        dt_factor,
        reconnect_every,
        dH_max=2 * r,
    )
    params["Nz"] = Nz
    return run_yade_script("pump_column", params, timeout)


def scene_params(scene) -> dict:
    """The ``scene`` JSON of ``yade_scripts/scene_points.py`` for a catomenv
    :class:`catomenv.scenes.scene.Scene` (bodies, materials, torques, measured wall; SI)."""
    b = scene.bodies
    torque = b.torque.copy()
    torque[scene.active_ids] = scene.tau * scene.torque_axis
    return {
        "pos": b.pos.tolist(),
        "radius": b.radius.tolist(),
        "mass": b.mass.tolist(),
        "young": b.young.tolist(),
        "ks_ratio": b.ks_ratio.tolist(),
        "friction": b.friction.tolist(),
        "role": [int(x) for x in b.role],
        "material": [int(x) for x in b.material],
        "index": [int(x) for x in b.index],
        "dynamic": [bool(x) for x in b.dynamic],
        "blocked": [int(x) for x in b.blocked],
        "torque": torque.tolist(),
        "bond": scene.materials.bond.astype(int).tolist(),
        "upper": [int(x) for x in scene.upper_ids],
    }


def scene_points(
    scene,
    dH_points,
    *,
    move_steps: int = 40000,
    relax_tol: float = 1e-4,
    avg_steps: int = 100,
    dt_factor: float = 0.3,
    damping: float = 0.3,
    reconnect_every: int = 1,
    dump_contacts: bool = False,
    timeout: float = 7200.0,
) -> dict:
    """Lifting force of a catomenv ``scene`` in Yade at the elongations ``dH_points`` (m):
    the same bodies, bonds, indexes and torques (``yade_scripts/scene_points.py``), the
    Fig. 7 program with sin^2 moves of ``move_steps`` steps and relaxation to
    ``unbalancedForce < relax_tol``. Returns the script's JSON (``points``: ``dH_m``,
    ``lifting_N``, ``steps``, ``wall_s``, with ``contacts`` when ``dump_contacts``)."""
    pts = [check_real(f"dH_points[{i}]", x, 0.0, 1.0, unit="m") for i, x in enumerate(dH_points)]
    if not pts:
        raise ConfigError("dH_points must not be empty")
    params = {
        "scene": scene_params(scene),
        "dH_points": pts,
        "move_steps": check_int("move_steps", move_steps, 1, 10**9),
        "relax_tol": check_real("relax_tol", relax_tol, 0.0, 1.0, lo_open=True),
        "avg_steps": check_int("avg_steps", avg_steps, 1, 10**8),
        "dt_factor": check_real("dt_factor", dt_factor, 0.0, 2.0, lo_open=True),
        "damping": check_real("damping", damping, 0.0, 1.0, hi_open=True),
        "reconnect_every": check_int("reconnect_every", reconnect_every, 1, 10**6),
        "dump_contacts": bool(dump_contacts),
    }
    return run_yade_script("scene_points", params, timeout=timeout)


#: catomenv.measure.quasistatic.Approach fields that yade_scripts/scene_program.py takes
PROGRAM_KEYS = ("speed", "creep_profile", "creep_chunk", "unbalanced_tol", "force_rtol",
                "check_every", "max_relax_steps", "average_steps", "average_samples")  # fmt: skip


def scene_program_params(
    scene, plan, *, dt: float, approach, creep: float, creep_steps: int, damping: float,
    reconnect_every: int = 1, cpu_budget_s: float | None = None,
) -> dict:  # fmt: skip
    """Parameters of ``yade_scripts/scene_program.py``: catomenv's fixed quasi-static program
    (:meth:`catomenv.measure.quasistatic.QuasiStaticDriver.increment`) on ``scene``.

    ``plan``: [(kind, dz), ...], kind ``"lifting"`` or ``"yield"``, dz the wall increment
    (m; + up, - down), as a catomenv run took them; ``dt`` (s) catomenv's time step;
    ``approach`` an :class:`~catomenv.measure.quasistatic.Approach` (speed m/s, tolerances,
    check interval, average); ``creep`` (m) and ``creep_steps`` the driver's final approach
    (``QuasiStaticDriver.creep`` / ``.creep_steps``, scaled for the scene);
    ``damping`` Cundall's (-); ``cpu_budget_s`` (s): the script stops after the point at
    which its CPU time passes it (at least one point; None: no limit).
    """
    pts = []
    for k, item in enumerate(plan):
        try:
            kind, dz = item
        except (TypeError, ValueError):
            raise ConfigError(f"plan[{k}] must be (kind, dz), got {item!r}") from None
        if kind not in ("lifting", "yield"):
            raise ConfigError(f"plan[{k}] kind must be 'lifting' or 'yield', got {kind!r}")
        dz = check_real(f"plan[{k}] dz", dz, -1e-2, 1e-2, unit="m")
        if (kind == "lifting") != (dz > 0):
            need = "> 0" if kind == "lifting" else "< 0"
            raise ConfigError(f"plan[{k}]: a {kind} increment needs dz {need} (m), got {dz!r}")
        pts.append([kind, dz])
    if not pts:
        raise ConfigError("plan must not be empty")
    params = {
        "scene": scene_params(scene),
        "plan": pts,
        "dt": check_real("dt", dt, 0.0, 1.0, lo_open=True, unit="s"),
        "creep": check_real("creep", creep, 0.0, 1e-2, unit="m"),
        "creep_steps": check_int("creep_steps", creep_steps, 1, 10**9),
        "damping": check_real("damping", damping, 0.0, 1.0, hi_open=True),
        "reconnect_every": check_int("reconnect_every", reconnect_every, 1, 10**6),
        "cpu_budget_s": 1e30 if cpu_budget_s is None else check_real(
            "cpu_budget_s", cpu_budget_s, 0.0, 1e6, lo_open=True, unit="s"),
    }  # fmt: skip
    for k in PROGRAM_KEYS:
        v = getattr(approach, k)
        params[k] = v if isinstance(v, str) else float(v) if isinstance(v, float) else int(v)
    return params


def scene_program(scene, plan, *, timeout: float = 3600.0, usage: dict | None = None,
                  **kwargs) -> dict:  # fmt: skip
    """Run catomenv's fixed quasi-static program in Yade on ``scene`` (same dt, increments,
    final approach and tolerances; ``yade_scripts/scene_program.py``; the parameters:
    :func:`scene_program_params`). ``usage`` gets the Yade process's CPU and wall time (s).

    Returns the script's JSON: ``points`` (per increment: ``kind``, ``dz_m``, ``dH_m``,
    ``force_N``, ``converged``, ``unbalanced``, ``weak_bonds``, ``steps``, ``cpu_s``,
    ``wall_s``, ``reconnect_cpu_s``), ``settle`` (the initial relaxation: ``steps``,
    ``cpu_s``, ``wall_s``), ``n_bodies``, ``n_interactions``, ``dt_s``, ``steps_total``,
    ``cpu_s_process``, ``budget_hit``, ``yade_version``, ``params``.
    """
    params = scene_program_params(scene, plan, **kwargs)
    return run_yade_script("scene_program", params, timeout=timeout, usage=usage)
