"""The kernel's state groups: stepping copies of a scene from an njit function, pickling,
and drivers that replace the Bodies arrays the compiled step is bound to."""

import copy
import pickle

import numpy as np
from numba import njit

from catomenv.bench.dem import mi_scene, packing
from catomenv.physics import DEMParams, Simulation
from catomenv.physics.groups import BodyState, Contacts, Run, Scratch
from catomenv.physics.layout import RUN_OK
from catomenv.physics.step import run_steps


@njit
def step_batch(n, pos, vel, angvel, quat, radius, mass, inertia, inv_mass, inv_inertia, dynamic,
               blocked, force, torque, role, index, reconnect, fc, tc, nc, ids, meta, state,
               act, n_act, pos_build, P, maxidx, energy, acc, status, p):  # fmt: skip
    """The batched-driver pattern: copy c's groups are built from views of the batch's
    arrays and stepped by the very run_steps that Simulation calls."""
    out = np.empty(pos.shape[0], dtype=np.int64)
    for c in range(pos.shape[0]):
        B = BodyState(
            pos[c], vel[c], angvel[c], quat[c], radius[c], mass[c], inertia[c], inv_mass[c],
            inv_inertia[c], dynamic[c], blocked[c], force[c], torque[c], role[c], index[c],
            reconnect[c], fc[c], tc[c],
        )  # fmt: skip
        C = Contacts(nc[c], ids[c], meta[c], state[c], act[c], n_act[c], pos_build[c])
        S = Scratch(maxidx[c])
        R = Run(energy[c], acc[c], status[c])
        done, st = run_steps(n, B, C, P, S, R, p)
        out[c] = st
    return out


def _sims(scene, n_copies, **params):
    sims = []
    for c in range(n_copies):
        b, mt = scene()
        b.torque[b.dynamic] *= 1.0 + 0.5 * c  # copies differ by their actuation
        sims.append(Simulation(b, mt, DEMParams(**params)))
    return sims


def test_run_steps_on_views_of_a_batch_is_bit_identical_to_each_simulation():
    for scene in (lambda: packing(4, 3, 3), mi_scene):
        sims = _sims(scene, 3)
        ref = _sims(scene, 3)
        gs = [s.groups for s in sims]
        B = [np.stack([g[0][f] for g in gs]) for f in range(len(BodyState._fields))]
        C = [g[1] for g in gs]
        assert len({c.ids.shape for c in C}) == 1 and len({c.n for c in C}) == 1
        st = step_batch(
            400, *B, np.array([c.n for c in C]), np.stack([c.ids for c in C]),
            np.stack([c.meta for c in C]), np.stack([c.state for c in C]),
            np.stack([c.act for c in C]), np.array([c.n_act for c in C]),
            np.stack([c.pos_build for c in C]), gs[0][2],
            np.stack([g[3].maxidx for g in gs]), np.stack([g[4].energy for g in gs]),
            np.stack([g[4].acc for g in gs]), np.stack([g[4].status for g in gs]), gs[0][5],
        )  # fmt: skip
        assert np.all(st == RUN_OK)
        for c, r in enumerate(ref):
            r.step(400)
            assert np.array_equal(B[0][c], r.bodies.pos)  # pos: the batch's own array
            assert np.array_equal(B[3][c], r.bodies.quat)
            assert np.array_equal(B[16][c], r.body_forces)
        assert not np.array_equal(B[0][0], B[0][1])  # the copies really differ


def test_simulation_pickles_and_copies_and_goes_on_bit_identically():
    b, mt = mi_scene()
    sim = Simulation(b, mt, DEMParams())
    sim.step(500)
    twins = [pickle.loads(pickle.dumps(sim)), copy.deepcopy(sim)]
    sim.step(2000)
    for t in twins:
        t.step(2000)
        assert np.array_equal(t.bodies.pos, sim.bodies.pos)
        assert t.energy() == sim.energy()
        assert t.contacts()["kind"].tolist() == sim.contacts()["kind"].tolist()


def test_replaced_bodies_arrays_reach_the_bound_kernel():
    """Drivers may assign new arrays (any dtype, layout) to the Bodies fields the kernel
    uses: the next step uses them (converted), exactly as writing in place would."""
    b, mt = mi_scene()
    a = Simulation(b, mt, DEMParams())
    c = Simulation(b, mt, DEMParams())
    k = int(np.flatnonzero(b.dynamic)[0])
    tau = -(2.0**-36)  # 1.5e-11 N m, exact in float32
    a.bodies.torque[k] = [0.0, tau, 0.0]  # in place
    t = np.asfortranarray(np.zeros_like(c.bodies.torque, dtype=np.float32))
    t[k] = [0.0, tau, 0.0]
    c.bodies.torque = t  # replaced: float32, Fortran order
    a.bodies.torque[a.bodies.torque != 0.0] = 0.0
    a.bodies.torque[k] = [0.0, tau, 0.0]
    assert np.array_equal(c.bodies.torque, a.bodies.torque)
    a.step(3000)
    c.step(3000)
    assert c.bodies.torque.dtype == np.float64 and c.bodies.torque.flags.c_contiguous
    assert np.array_equal(a.bodies.pos, c.bodies.pos)
    ref = Simulation(b, mt, DEMParams())
    ref.step(3000)
    assert not np.array_equal(ref.bodies.pos, a.bodies.pos)  # the torque did change things
