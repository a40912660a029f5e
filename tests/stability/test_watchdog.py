"""The kernel's watchdog and the other run-time hard cases: NaN/inf injected between steps,
runaway motion under extreme torques, many simultaneous reconnections, initial overlaps.

The watchdog (``DEMParams.watchdog``) stops a run with :class:`InstabilityError` carrying
``step`` (the DEM step, counted from 1, at which the bad value appeared), ``body`` and
``quantity`` ("velocity", "angular velocity" or "position"). "Runaway" means a body moving
more than ``watchdog_max_disp`` r (default 0.1 r) in one step, i.e. a kinetic energy far
above anything a stable explicit step can represent.
"""

import math

import numpy as np
import pytest

from catomenv.errors import ConfigError, InstabilityError
from catomenv.physics import (
    ACTIVE,
    FIXED,
    WEAK,
    Bodies,
    DEMParams,
    MaterialTable,
    Simulation,
)
from catomenv.scenes import build_m1

R = 65e-6  # m
M = 0.69e-9  # kg
E = 100e6  # Pa
TAU = 16e-12  # N m
FREE = MaterialTable.from_pairs(1, {})


def _three(dynamic=(True, True, True)):
    b = Bodies.spheres(
        np.array([[0, 0, 0], [2, 0, 0], [4, 0, 0]], dtype=float) * R,
        R,
        M,
        E,
        friction=0.3,
        dynamic=list(dynamic),
    )
    return Simulation(b, FREE, DEMParams())


@pytest.mark.parametrize(
    "field, value, quantity",
    [
        ("vel", math.nan, "velocity"),
        ("vel", math.inf, "velocity"),
        ("angvel", math.nan, "angular velocity"),
        ("angvel", -math.inf, "angular velocity"),
        ("pos", math.nan, "position"),
        ("pos", math.inf, "position"),
    ],
)
def test_non_finite_state_injected_between_steps_stops_the_run(field, value, quantity):
    sim = _three()
    sim.step(7)
    getattr(sim.bodies, field)[1, 2] = value
    with pytest.raises(InstabilityError) as e:
        sim.step(5)
    err = e.value
    assert (err.step, err.body, err.quantity) == (8, 1, quantity)
    msg = str(err)
    assert "step 8" in msg and "body 1" in msg and quantity in msg and "\n" not in msg


@pytest.mark.parametrize("field", ["vel", "pos"])
def test_non_finite_kinematic_body_is_caught_too(field):
    """A driver writing NaN into a kinematic (prescribed) body must not go unnoticed, even
    when that body touches nothing."""
    sim = _three(dynamic=(True, True, False))
    sim.bodies.pos[2, 0] += 10 * R  # isolated: nothing dynamic would ever see the NaN
    sim.step(3)
    getattr(sim.bodies, field)[2, 0] = math.nan
    with pytest.raises(InstabilityError) as e:
        sim.step(3)
    assert e.value.body == 2 and e.value.step == 4
    assert e.value.quantity in ("velocity", "position")


@pytest.mark.parametrize("external", ["force", "torque"])
def test_non_finite_external_load_written_directly_is_caught(external):
    sim = _three()
    getattr(sim.bodies, external)[0, 1] = math.nan
    with pytest.raises(InstabilityError) as e:
        sim.step(2)
    assert e.value.body == 0 and e.value.step == 1
    assert e.value.quantity == ("velocity" if external == "force" else "angular velocity")


@pytest.mark.parametrize("damping", [0.0, 0.3])
def test_extreme_torque_runaway_is_stopped_at_the_predicted_step(damping):
    """A free sphere under tau_x = 1e-3 N m (1e8 x the catom torque): Cundall damping scales
    the acceleration by (1 - d) while it speeds up, so w_n = n dt (1 - d) tau_x / I and the
    watchdog fires at the first n with w_n dt r > 0.1 r."""
    b = Bodies.spheres([[0.0, 0.0, 0.0]], R, M, E)
    b.torque[0] = [0.0, 0.0, 1e-3]
    sim = Simulation(b, FREE, DEMParams(damping=damping))
    with pytest.raises(InstabilityError) as e:
        sim.step(10**6)
    inertia = 0.4 * M * R * R
    acc = (1.0 - damping) * 1e-3 / inertia
    n_pred = math.ceil(0.1 / (acc * sim.dt**2))
    assert e.value.quantity == "angular velocity" and e.value.body == 0
    assert abs(e.value.step - n_pred) <= 1
    assert np.all(np.isfinite(sim.bodies.angvel))  # the state is not garbage either


@pytest.mark.parametrize("scale", [1e3, 1e6, 1e9])
def test_extreme_torque_on_the_mi_primitive_never_gives_silent_garbage(scale):
    """Torques 1e3-1e9 x tau on the M-I module: either the run stays finite with elastic
    forces that balance the torque, or the watchdog stops it. Never NaN."""
    sc = build_m1(0.0, mu=0.2, E=E)
    sc.apply_torques(scale)
    sim = Simulation(sc.bodies, sc.materials, DEMParams())
    try:
        sim.step(20000)
    except InstabilityError as err:
        assert err.quantity in ("velocity", "angular velocity", "position")
        assert err.body == int(sc.active_ids[0])
        return
    assert scale < 1e9, "a 1.6e-2 N m torque on a 65 um sphere cannot stay bounded"
    b = sim.bodies
    assert np.all(np.isfinite(b.pos)) and np.all(np.isfinite(b.vel))
    f = sim.reaction_force(sc.upper_group)
    assert np.all(np.isfinite(f)) and f[2] > 0.0


def _rollers(copies):
    """`copies` identical rows of 4 fixed modules with a rolling active module on each,
    spaced 6r apart in y (no contact between copies)."""
    parts = []
    for c in range(copies):
        pos = np.array([[2 * k, 6 * c, 0] for k in range(4)] + [[0, 6 * c, 2]], dtype=float) * R
        b = Bodies.spheres(
            pos,
            R,
            M,
            E,
            friction=0.3,
            role=[FIXED] * 4 + [ACTIVE],
            material=[1] * 4 + [0],
            index=[0, 1, 2, 3, 0],
            dynamic=[False] * 4 + [True],
        )
        b.torque[4] = [0.0, TAU, 0.0]
        parts.append(b)
    return Bodies.concatenate(parts)


def test_many_simultaneous_reconnections_stay_consistent_and_deterministic():
    copies = 16
    b = _rollers(copies)
    sim = Simulation(b, MaterialTable.from_pairs(2, {(0, 1): WEAK}), DEMParams())
    rollers = np.arange(copies) * 5 + 4
    switches = 0
    prev = np.zeros(copies, dtype=int)
    for _ in range(200):
        sim.step(500)
        part = []
        for c, a in enumerate(rollers):
            wp = sim.weak_partners(int(a))
            assert wp.size == 1
            part.append(int(wp[0]) - 5 * c)
        part = np.array(part)
        assert np.all(part == part[0])  # every copy reattaches at the same step
        switches += int(np.sum(part != prev))
        prev = part
        pos = sim.bodies.pos
        # identical copies: bit-identical motion in the x-z plane
        assert np.array_equal(pos[rollers, 0], np.full(copies, pos[rollers[0], 0]))
        assert np.array_equal(pos[rollers, 2], np.full(copies, pos[rollers[0], 2]))
    assert switches >= 2 * copies  # at least two rounds of `copies` simultaneous switches
    e = sim.energy()
    assert np.isfinite(list(e.values())).all()
    assert abs(e["balance_error"]) < 1e-3 * e["torque_work"]


# ----------------------------------------------------------------- initial overlaps
def test_initial_overlap_involving_a_dynamic_body_is_refused_with_the_pair():
    b = Bodies.spheres(np.array([[0, 0, 0], [1.9, 0, 0], [4, 0, 0]]) * R, R, M, E)
    with pytest.raises(ConfigError) as e:
        Simulation(b, FREE, DEMParams())
    msg = str(e.value)
    assert "overlap" in msg and "bodies 0 and 1" in msg and "DEMParams.max_initial_overlap" in msg
    # the user can accept it explicitly (e.g. a pre-compressed packing)
    sim = Simulation(b, FREE, DEMParams(max_initial_overlap=0.2))
    ov = sim.initial_overlap
    assert (ov["i"], ov["j"]) == (0, 1)
    assert ov["overlap"] == pytest.approx(0.1 * R, rel=1e-9)  # m
    assert ov["relative"] == pytest.approx(0.1, rel=1e-9)  # over the smaller radius


def test_small_initial_overlaps_are_reported_not_refused():
    d = 2.0 - 2e-5
    b = Bodies.spheres(np.array([[0, 0, 0], [d, 0, 0], [2 * d, 0, 0]]) * R, R, M, E)
    sim = Simulation(b, FREE, DEMParams())
    ov = sim.initial_overlap
    assert ov["overlap"] == pytest.approx(2e-5 * R, rel=1e-6)
    assert ov["relative"] == pytest.approx(2e-5, rel=1e-6)
    assert (ov["i"], ov["j"]) in ((0, 1), (1, 2))


def test_overlapping_kinematic_bodies_are_not_an_error():
    """Two kinematic bodies may interpenetrate (the pump's measuring device and its walls):
    they exert no force on anything dynamic."""
    b = Bodies.spheres(
        np.array([[0, 0, 0], [1.0, 0, 0], [10, 0, 0]]) * R, R, M, E, dynamic=[False, False, True]
    )
    sim = Simulation(b, FREE, DEMParams())
    assert sim.initial_overlap["overlap"] == 0.0 and sim.initial_overlap["i"] == -1


@pytest.mark.parametrize("bad", [-1e-3, 1.5, math.nan])
def test_max_initial_overlap_is_range_checked(bad):
    with pytest.raises(ConfigError, match=r"DEMParams\.max_initial_overlap"):
        DEMParams(max_initial_overlap=bad)
