"""The implicit solver (catomenv.physics.implicit, catomenv.measure.implicit) against the
relaxation program, its own parts against references, and its errors."""

from __future__ import annotations

import copy

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from catomenv.errors import ConfigError
from catomenv.fidelity import make_backend
from catomenv.measure.quasistatic import Approach
from catomenv.physics import implicit as I

PUMP = dict(Nz=4, mu=0.3)


@pytest.fixture(scope="module")
def pump_pair():
    """(relax, implicit) backends of the pump Nz = 4 at rigid-frames, mu = 0.3."""
    return (make_backend("pump", "rigid-frames", solver="relax", **PUMP),
            make_backend("pump", "rigid-frames", solver="implicit", **PUMP))  # fmt: skip


def test_bad_solver_settings_are_refused_by_name():
    with pytest.raises(ConfigError, match="Approach.solver"):
        Approach(solver="newton")
    with pytest.raises(ConfigError, match="Approach.implicit_tol"):
        Approach(implicit_tol=0.0)
    with pytest.raises(ConfigError, match="Approach.implicit_substeps"):
        Approach(implicit_substeps=0)
    from catomenv.config import ProgramConfig

    with pytest.raises(ConfigError, match="program.solver"):
        ProgramConfig(solver="explicit")
    with pytest.raises(ConfigError, match="solver"):
        make_backend("pump", "rigid-frames", solver="fast", Nz=2)


def test_implicit_increments_equal_the_relaxation_program_on_the_first_strokes(pump_pair):
    """Pump Nz = 4, rigid frames, mu = 0.3, the paper's rule: the first eight increments
    (before the first reconnection event) agree within 2e-3 of the relaxed force, and
    every solve converged (the first from rest: no secant predictor yet)."""
    relax, imp = (copy.deepcopy(b) for b in pump_pair)
    dH = relax.cycle / 32
    for _ in range(8):
        f0 = relax.quasi_static_step(dH)
        f1 = imp.quasi_static_step(dH)
        st = imp.solver_stats
        assert st["status"] == "converged", st
        assert st["fallbacks"] == 0 and st["relax_steps"] == 0
        assert st["ratio"] < imp.driver.approach.implicit_tol
        assert st["evaluations"] > 0 and st["iterations"] >= 1
        assert abs(f1 - f0) <= 2e-3 * abs(f0), (f0, f1)
    assert relax.solver_stats is None


def test_implicit_is_deterministic(pump_pair):
    a, b = (copy.deepcopy(pump_pair[1]) for _ in range(2))
    dH = a.cycle / 32
    fa = [a.quasi_static_step(dH) for _ in range(4)]
    fb = [b.quasi_static_step(dH) for _ in range(4)]
    assert fa == fb  # the same compiled code, the same numbers bit for bit
    assert np.array_equal(a.driver.sim.bodies.pos, b.driver.sim.bodies.pos)


def test_a_failing_solve_falls_back_to_the_relaxation_and_says_so(pump_pair):
    relax = copy.deepcopy(pump_pair[0])
    b = make_backend("pump", "rigid-frames", solver="implicit", implicit_tol=1e-12, **PUMP)
    b.driver.approach = Approach(**{**b.driver.approach.__dict__, "implicit_max_iter": 1,
                                    "implicit_max_depth": 0})  # fmt: skip
    dH = b.cycle / 32
    relax.quasi_static_step(dH)
    b.quasi_static_step(dH)  # the explicit first increment (no predictor yet)
    f = b.quasi_static_step(dH)
    st = b.solver_stats
    assert st["fallbacks"] == 1 and st["status"] in ("fallback", "failed")
    assert st["relax_steps"] > 0 and st["failure"] == "max_iter"
    f0 = relax.quasi_static_step(dH)
    assert abs(f - f0) <= 2e-3 * abs(f0)


def _pump_work(backend, dz):
    drv = backend.driver
    sim = drv.sim
    W = drv.implicit._work()
    B, C, P, S = sim._B, sim._C, sim._P, sim._S
    I.save_start(B, C, W)
    W.disp[:] = 0.0
    W.disp[drv._wall, 2] = dz
    W.u[:] = 0.0
    return W, (B, C, P, S)


def test_the_coloured_tangent_is_the_directional_derivative_of_the_law(pump_pair):
    """J v equals (R(u + e v) - R(u)) / e, the colouring separating the columns: every
    DOF of every body perturbed at once."""
    b = copy.deepcopy(pump_pair[0])
    W, (B, C, P, S) = _pump_work(b, 0.0)
    I.evaluate(W.u, B, C, P, S, W, W.R)
    R0 = W.R.copy()
    I.jacobian(W.u, B, C, P, S, W, 1e-9, 1e-9)
    J = W.J.copy()
    rng = np.random.default_rng(1)
    r = b.r
    for _ in range(3):
        v = rng.normal(size=W.u.size)
        v.reshape(-1, 6)[:, :3] *= r
        e = 3e-10
        Rt = np.zeros_like(R0)
        I.evaluate(e * v, B, C, P, S, W, Rt)
        fd = (Rt - R0) / e
        # contacts at the Coulomb limit make the law piecewise smooth: the forward
        # differences of the tangent (step 1e-9 r) and of this check (3e-10 r) straddle
        # a few kinks, measured 1.2e-3 relative; a wrong or mixed-up column is O(1)
        assert np.linalg.norm(J @ v - fd) <= 5e-3 * np.linalg.norm(fd)
    I.restore_start(B, C, W)


def test_distance2_colouring_and_components():
    rng = np.random.default_rng(2)
    n = 40
    edges = {(int(a), int(b)) for a, b in rng.integers(0, n, size=(60, 2)) if a != b}
    nb = [set() for _ in range(n)]
    for a, b in edges:
        nb[a].add(b)
        nb[b].add(a)
    ptr = np.zeros(n + 1, dtype=np.int64)
    ptr[1:] = np.cumsum([len(x) for x in nb])
    adj = np.array([t for x in nb for t in sorted(x)], dtype=np.int64)
    color = np.zeros(n, dtype=np.int64)
    I.distance2_coloring(ptr, adj, color)
    for s in range(n):
        near = nb[s] | {v for t in nb[s] for v in nb[t]}
        near.discard(s)
        assert all(color[t] != color[s] for t in near)
    comp = np.zeros(n, dtype=np.int64)
    k = I.components(ptr, adj, comp)
    for a, b in edges:
        assert comp[a] == comp[b]
    assert k == len(set(comp.tolist()))


def test_dense_lu_solves_like_numpy():
    rng = np.random.default_rng(3)
    for m in (1, 6, 24, 37):
        A = rng.normal(size=(m, m)) + m * np.eye(m) * rng.choice([-1.0, 1.0])
        b = rng.normal(size=m)
        F = A.copy()
        piv = np.zeros(m, dtype=np.int64)
        assert I.lu_factor(F, m, piv)
        x = b.copy()
        I.lu_solve(F, m, piv, x)
        ref = np.linalg.solve(A, b)
        # a few ulps of the condition number times the solution (NumPy's LAPACK rounds in
        # another order; the bound is relative, not bitwise)
        assert np.allclose(x, ref, rtol=1e-10, atol=1e-12)
    Z = np.zeros((3, 3))
    assert not I.lu_factor(Z, 3, np.zeros(3, dtype=np.int64))


# ---------------------------------------------------------------- two spheres, analytic
def _sphere_on_sphere(mu, fz, fx, shift=0.0):
    """A sphere (rotations blocked) resting on a fixed one, pressed down by fz and pushed
    sideways by fx (N); the implicit solve from contact at zero overlap. Returns (status,
    displacement (3,) m, simulation). ``shift``: newton_solve's pseudo-transient term."""
    from catomenv.physics import BLOCK_RX, BLOCK_RY, BLOCK_RZ, Bodies, MaterialTable, Simulation

    r, e, ks_ratio = 65e-6, 1e8, 0.3  # m, Pa, -: the paper's catom
    kn = e * r  # Yade's kn of two equal spheres, N/m
    un0 = 1e-13  # m: touching with a small force (at zero force a one-sided difference of
    # the normal spring sees the contact open and no stiffness)
    b = Bodies.spheres(np.array([[0, 0, 0], [0, 0, 2.0 * r - un0]]), r, 0.69e-9, e,
                       ks_ratio=ks_ratio, friction=mu, dynamic=[False, True],
                       blocked=[0, BLOCK_RX | BLOCK_RY | BLOCK_RZ])  # fmt: skip
    b.force[1] = (fx, 0.0, -fz)
    sim = Simulation(b, MaterialTable.from_pairs(1, {}))
    C = sim._C
    W = I.make_work(sim.bodies.n, C.n, C.ids.shape[0], C.ids, sim.bodies.dynamic)
    I.save_start(sim._B, C, W)
    out = np.zeros(4)
    st = I.newton_solve(sim._B, C, sim._P, sim._S, W, 1e-8, 60, 1e-9, 1e-9, 0.1, shift, out)
    return st, W.u[:3].copy(), (kn, ks_ratio * kn, r, un0)


@pytest.mark.parametrize("ratio", [0.0, 0.5, 0.9])
def test_a_pressed_sphere_sits_at_the_springs_analytic_displacement(ratio):
    """Below the Coulomb limit (fx = ratio mu fz): Fn = kn un gives the overlap fz/kn; the
    stuck tangential spring Fs = ks alpha dx (alpha = (R1+R2)/(R1+R2-un), Yade's
    avoidGranularRatcheting) gives the tangential displacement."""
    mu, fz = 0.3, 1e-7
    st, u, (kn, ks, r, un0) = _sphere_on_sphere(mu, fz, ratio * mu * fz)
    assert st == I.CONVERGED
    un = fz / kn
    assert u[2] == pytest.approx(-(un - un0), rel=1e-6)
    alpha = 2 * r / (2 * r - un)
    assert u[0] == pytest.approx(ratio * mu * fz / (ks * alpha), rel=1e-6, abs=1e-22)
    assert abs(u[1]) < 1e-20


def test_a_sphere_pushed_beyond_coulomb_has_no_equilibrium():
    for shift in (0.0, 1e-2):  # nor does the pseudo-transient continuation invent one
        st, u, _ = _sphere_on_sphere(0.3, 1e-7, 1.01 * 0.3 * 1e-7, shift)
        assert st != I.CONVERGED  # it slides: no static state, the solver says so


@pytest.mark.parametrize("shift", [1e-2, 1.0])
def test_the_pseudo_transient_solve_finds_the_same_equilibrium(shift):
    """newton_solve with a diagonal term (the fallback of a failed Newton solve) only
    takes another path: the root is the springs' analytic displacement as without."""
    mu, fz, ratio = 0.3, 1e-7, 0.9
    st, u, (kn, ks, r, un0) = _sphere_on_sphere(mu, fz, ratio * mu * fz, shift)
    assert st == I.CONVERGED
    assert u[2] == pytest.approx(-(fz / kn - un0), rel=1e-6)
    alpha = 2 * r / (2 * r - fz / kn)
    assert u[0] == pytest.approx(ratio * mu * fz / (ks * alpha), rel=1e-6)


# ---------------------------------------------------------------- every scene kind
def _curve(name, solver, overrides):
    from catomenv.config import configs_dir, load_config
    from catomenv.measure import measure_curve

    cfg = load_config(configs_dir() / f"{name}.yaml").with_overrides(
        {**overrides, "program.solver": solver, "program.tolerance": 0.0})
    cols, _ = measure_curve(cfg)
    return cols


PRIMITIVE = {"program.n_points": 3, "program.dH_start_r": 0.3, "program.dH_end_r": 1.5}


@pytest.mark.slow
@pytest.mark.parametrize("name, overrides", [
    ("primitive_m1", {**PRIMITIVE, "module.mu": 0.0}),
    ("primitive_m1", {**PRIMITIVE, "module.mu": 0.2, "module.E": 3e8}),
    ("primitive_m2", {"program.n_points": 3}), ("primitive_m3", {"program.n_points": 3}),
    ("primitive_m4", {"program.n_points": 3}), ("primitive_m5", {"program.n_points": 3}),
])  # fmt: skip
def test_implicit_measurement_equals_the_relaxation_on_the_primitives(name, overrides):
    """M-I..M-V (their configs' strokes, 3 points), the fixed program: lifting (and yield)
    forces within 1 % of the relaxation program's, every implicit point with its solver
    evidence."""
    ov = overrides
    r = _curve(name, "relax", ov)
    i = _curve(name, "implicit", ov)
    for key in ("lifting_N", "yield_N"):
        a, b = np.asarray(r[key], float), np.asarray(i[key], float)
        ok = np.isfinite(a) & (np.abs(a) > 0)
        assert ok.any() or key == "yield_N"
        assert np.all(np.abs(b[ok] - a[ok]) <= 1e-2 * np.abs(a[ok])), (key, a, b)
    st = list(i["lifting_solver_status"])
    assert set(st) <= {"converged", "fallback"} and "converged" in st
    assert np.all(np.asarray(i["lifting_solver_evaluations"]) >= 0)
    assert "lifting_solver_status" not in r  # the relaxation's points carry no solver columns


@pytest.mark.slow
@pytest.mark.parametrize("scene, kw", [
    ("square", dict(Nz=4, Nx=1, mu=0.1)),  # single window
    ("square", dict(Nz=4, Nx=1, mu=0.2, window=2, E=3e8)),  # double window, stiffer
    ("pump", dict(Nz=4, mu=0.04)),
])  # fmt: skip
def test_implicit_env_steps_equal_the_relaxation(scene, kw):
    """Twelve quasi-static env steps of the paper's rule at rigid frames: within 1 % of the
    relaxation program, most of them solved."""
    relax = make_backend(scene, "rigid-frames", solver="relax", **kw)
    imp = make_backend(scene, "rigid-frames", solver="implicit", **kw)
    dH = relax.cycle / 32
    solved = 0
    for _ in range(12):
        f0, f1 = relax.quasi_static_step(dH), imp.quasi_static_step(dH)
        assert abs(f1 - f0) <= 1e-2 * max(abs(f0), 1e-3 * relax.tau / relax.r), (f0, f1)
        solved += imp.solver_stats["fallbacks"] == 0
    assert solved >= 8


def _pump_rule_forces(**kw):
    """Wall force per module (tau/r) of the paper's rule over one stroke (64 env steps,
    two cycles) of the pump Nz = 4 at mu = 0.3 (push)."""
    import gymnasium as gym

    import catomenv  # noqa: F401  (registers the ids)

    env = gym.make("catomenv/PumpActuator-v1", Nz=4, mu=0.3, task="push", w_energy=0.0, **kw)
    env.reset(seed=0)
    u = env.unwrapped
    unit = u.backend.tau / u.backend.r
    a = np.zeros(env.action_space.shape, np.float32)
    out = []
    for _ in range(64):
        _, _, term, trunc, info = env.step(a)
        out.append(info["force_per_module"] / unit)
        if term or trunc:
            break
    env.close()
    return np.array(out)


@pytest.mark.slow
def test_below_mu_bar_the_pump_passes_its_dead_centre_as_the_rigid_model():
    """Pump Nz = 4 at mu = 0.3 < mu-bar = 0.316: the rigid model cannot wedge at any h
    (Appendix, Remark on the pump), so the paper's rule keeps pushing through the straight
    column and the second cycle repeats the first. The implicit solver on a fine path
    (32 sub-increments per env step, 0.002 r) follows it: every step within 1 % of the
    rigid model's force, except the two that end exactly at the straight column (dH = 2r,
    4r: a contact set with a range of equilibria, indeterminate), and the second cycle
    equal to the first. (On the env's coarse default path, one sub-increment per step,
    the column locks there, as the relaxation program does at every speed measured.)"""
    rigid = _pump_rule_forces(fidelity="analytic")
    fine = _pump_rule_forces(fidelity="rigid-frames", solver="implicit", implicit_substeps=32)
    assert fine.size == rigid.size == 64
    dev = np.abs(fine / rigid - 1.0)
    straight = [31, 63]
    assert np.all(np.delete(dev, straight) < 1e-2), np.flatnonzero(dev >= 1e-2)
    assert np.all(fine > 0.25)  # no lock: the wall is pushed at every step
    first, second = fine[:31], fine[32:63]
    assert np.max(np.abs(second / first - 1.0)) < 1e-3
    assert abs(fine.sum() / rigid.sum() - 1.0) < 1e-2


def test_env_info_carries_the_solver_evidence_at_reset_and_step():
    import gymnasium as gym

    import catomenv  # noqa: F401  (registers the ids)

    env = gym.make("catomenv/PumpActuator-v1", fidelity="rigid-frames", Nz=4, mu=0.3,
                   solver="implicit")  # fmt: skip
    _, info0 = env.reset(seed=0)
    a = np.zeros(env.action_space.shape, np.float32)
    infos = [env.step(a)[4] for _ in range(3)]
    assert info0["solver"]["status"] == "none" and info0["solver"]["evaluations"] == 0
    for info in infos:
        assert set(info) - {"episode_end"} == set(info0)
        assert set(info["solver"]) == set(info0["solver"])
        assert all(type(info["solver"][k]) is type(v) for k, v in info0["solver"].items())
    assert infos[0]["solver"]["status"] == "converged"  # the first one from rest
    assert infos[2]["solver"]["status"] == "converged" and infos[2]["solver"]["evaluations"] > 0
    relax = gym.make("catomenv/PumpActuator-v1", fidelity="rigid-frames", Nz=4, mu=0.3)
    assert "solver" not in relax.reset(seed=0)[1]
    with pytest.raises(ConfigError, match="solver"):
        gym.make("catomenv/PumpActuator-v1", fidelity="rigid-frames", solver="newton")


# ---------------------------------------------------------------- frame invariance
def _pressed_pair(Rm, mu=0.3, fz=1e-7, fx=0.5 * 0.3 * 1e-7):
    """The sphere-on-sphere system of :func:`_sphere_on_sphere` turned by the rotation
    matrix ``Rm`` (positions and loads); its rotations blocked about all three axes (a
    frame-free constraint). Returns (status, the free sphere's displacement (3,) m)."""
    from catomenv.physics import BLOCK_RX, BLOCK_RY, BLOCK_RZ, Bodies, MaterialTable, Simulation

    r, e = 65e-6, 1e8
    p = np.array([[0, 0, 0], [0, 0, 2.0 * r - 1e-13]]) @ Rm.T + 1e-4  # off the origin
    b = Bodies.spheres(p, r, 0.69e-9, e, ks_ratio=0.3, friction=mu, dynamic=[False, True],
                       blocked=[0, BLOCK_RX | BLOCK_RY | BLOCK_RZ])  # fmt: skip
    b.force[1] = Rm @ np.array([fx, 0.0, -fz])
    sim = Simulation(b, MaterialTable.from_pairs(1, {}))
    C = sim._C
    W = I.make_work(sim.bodies.n, C.n, C.ids.shape[0], C.ids, sim.bodies.dynamic)
    I.save_start(sim._B, C, W)
    st_ = I.newton_solve(sim._B, C, sim._P, sim._S, W, 1e-8, 30, 1e-9, 1e-9, 0.1, 0.0, np.zeros(4))
    return st_, W.u[:3].copy()


def _rotation(a, b, c):
    """The rotation matrix of the Euler angles (a, b, c) (z-y-z), rad."""
    def rz(t):
        return np.array([[np.cos(t), -np.sin(t), 0], [np.sin(t), np.cos(t), 0], [0, 0, 1]])

    def ry(t):
        return np.array([[np.cos(t), 0, np.sin(t)], [0, 1, 0], [-np.sin(t), 0, np.cos(t)]])

    return rz(a) @ ry(b) @ rz(c)


@settings(max_examples=10, deadline=None)
@given(a=st.floats(0, 2 * np.pi), b=st.floats(0, np.pi), c=st.floats(0, 2 * np.pi))
def test_the_implicit_solution_does_not_depend_on_the_frame(a, b, c):
    """The pressed, sheared sphere solved in any orientation of the frame: its displacement
    is the rotated one, to the solve's tolerance."""
    st0, u0 = _pressed_pair(np.eye(3))
    Rm = _rotation(a, b, c)
    st1, u1 = _pressed_pair(Rm)
    assert st0 == st1 == I.CONVERGED
    assert np.linalg.norm(u1 - Rm @ u0) <= 1e-6 * np.linalg.norm(u0)


def _bonded_pair_pulled(f_pull, strength):
    """Two touching spheres of one material bonded WEAK (normal and shear strength
    ``strength`` Pa, adhesion strength r^2), the upper one pulled up by ``f_pull`` N
    (rotations blocked). Returns (status, its displacement (3,) m, kn N/m, adhesion N)."""
    from catomenv.physics import (
        BLOCK_RX,
        BLOCK_RY,
        BLOCK_RZ,
        WEAK,
        Bodies,
        MaterialTable,
        Simulation,
    )

    r, e = 65e-6, 1e8
    b = Bodies.spheres(np.array([[0, 0, 0], [0, 0, 2.0 * r]]), r, 0.69e-9, e, ks_ratio=0.3,
                       friction=0.3, dynamic=[False, True],
                       blocked=[0, BLOCK_RX | BLOCK_RY | BLOCK_RZ])  # fmt: skip
    b.force[1] = (0.0, 0.0, f_pull)
    sim = Simulation(b, MaterialTable.from_pairs(1, {(0, 0): WEAK}, strength, strength))
    assert sim.contacts()["kind"][0] == WEAK  # bonded at setCohesionNow
    C = sim._C
    W = I.make_work(sim.bodies.n, C.n, C.ids.shape[0], C.ids, sim.bodies.dynamic)
    I.save_start(sim._B, C, W)
    st_ = I.newton_solve(sim._B, C, sim._P, sim._S, W, 1e-8, 30, 1e-9, 1e-9, 0.1, 0.0, np.zeros(4))
    return st_, W.u[:3].copy(), e * r, strength * r * r


def test_a_bond_holds_below_its_tensile_strength_and_breaks_above():
    strength = 1e3  # Pa: an adhesion of strength r^2 = 4.2 nN
    adh = strength * 65e-6**2
    st0, u, kn, _ = _bonded_pair_pulled(0.5 * adh, strength)
    assert st0 == I.CONVERGED
    assert u[2] == pytest.approx(0.5 * adh / kn, rel=1e-6)  # the stretched normal spring
    st1, _, _, _ = _bonded_pair_pulled(1.5 * adh, strength)
    assert st1 != I.CONVERGED  # erased in tension: nothing holds the sphere any more
