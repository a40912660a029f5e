"""Invariances of the contact law: frame rotation and relabelling i <-> j.

Every other test scene is axis-aligned; here a loaded strong bond and a sliding frictional
contact are rotated by random rotations (hypothesis): forces, torques, bond moments and
positions must rotate with the scene, scalars (Fn, twist moment, energies) must not change.
Relabelling the two bodies swaps i and j of the contact row: n, Fs and the bending moment
change sign (Yade's conventions: -(Fn n + Fs) and -M act on body 1), the physics does not.
The two runs of a pair round differently (other frame, other order) and the overlap
R1 + R2 - |d| loses ~8 digits to cancellation, so agreement is to 1e-5 of each
quantity's size: far below what a wrong sign, a missing rotation or a dropped term leaves.
"""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from physics_helpers import TAU, spheres

from catomenv.physics import STRONG, DEMParams, MaterialTable, Simulation

SETTINGS = settings(max_examples=12, deadline=None, derandomize=True)
STEPS = 3000
REL = 1e-5  # agreement relative to each quantity's largest component


def quat_to_matrix(q):
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def qmul(a, b):
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.array(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ]
    )


rotations = (
    st.tuples(*[st.floats(-1.0, 1.0)] * 4)
    .filter(lambda v: 0.1 < np.linalg.norm(v))
    .map(lambda v: np.array(v) / np.linalg.norm(v))
)


def bonded_pair():
    """A strong bond under a generic load: body 0 clamped, body 1 pushed, sheared, bent and
    twisted (force and torque with components along all axes), damped."""
    b = spheres([[0, 0, 0], [2, 0, 0]], dynamic=[False, True])
    b.force[1] = [-3e-8, 5e-8, -2e-8]
    b.torque[1] = [0.4 * TAU, -0.7 * TAU, 0.5 * TAU]
    mt = MaterialTable.from_pairs(1, {(0, 0): STRONG})
    return b, mt, DEMParams(damping=0.2)


def sliding_pair():
    """A frictional contact that slides every step: two kinematic spheres pressed together
    (overlap 1e-5 R along a generic direction) spinning about generic axes, so that the
    trial shear force exceeds mu Fn at once (the Coulomb branch, the fix-up path)."""
    d = np.array([0.3, 0.2, 1.9])
    d *= (2.0 - 1e-5) / np.linalg.norm(d)
    b = spheres([[0, 0, 0], d], friction=0.3, dynamic=[False, False])
    b.angvel[0] = [300.0, -200.0, 500.0]
    b.angvel[1] = [-100.0, 400.0, 50.0]
    return b, MaterialTable.from_pairs(1, {}), DEMParams(damping=0.2)


def rotated(b, q):
    """The scene ``b`` rotated about the origin by the unit quaternion q."""
    m = quat_to_matrix(q)
    r = b.copy()
    for name in ("pos", "vel", "angvel", "force", "torque"):
        setattr(r, name, getattr(b, name) @ m.T)
    r.quat = np.array([qmul(q, bq) for bq in b.quat])
    return r


def swapped(b):
    """The scene ``b`` with the two bodies' ids exchanged."""
    r = b.copy()
    for name in r.__dataclass_fields__:
        setattr(r, name, getattr(b, name)[::-1].copy())
    return r


def run(b, mt, prm):
    sim = Simulation(b, mt, prm)
    sim.step(STEPS)
    return sim


def close(a, b):
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    scale = max(np.abs(a).max(), np.abs(b).max())
    assert scale > 0.0
    np.testing.assert_allclose(a, b, rtol=0.0, atol=REL * scale)


def energies(sim):
    e = sim.energy()
    return [e[k] for k in ("kinetic", "elastic_normal", "elastic_shear", "elastic_bending",
                           "elastic_twist", "friction_dissipation", "torque_work",
                           "external_work", "kinematic_work")]  # fmt: skip


@pytest.mark.parametrize("scene", [bonded_pair, sliding_pair])
@SETTINGS
@given(q=rotations)
def test_contact_law_is_frame_invariant(scene, q):
    b, mt, prm = scene()
    ref = run(b, mt, prm)
    rot = run(rotated(b, q), mt, prm)
    m = quat_to_matrix(q)
    c0, c1 = ref.contacts(), rot.contacts()
    assert c0["kind"].tolist() == c1["kind"].tolist() == [STRONG if scene is bonded_pair else 0]
    close(c1["fn"], c0["fn"])
    close(c1["overlap"], c0["overlap"])
    close(c1["normal"], c0["normal"] @ m.T)
    close(c1["fs"], c0["fs"] @ m.T)
    close(rot.bodies.pos, ref.bodies.pos @ m.T)
    close(rot.body_forces, ref.body_forces @ m.T)
    close(rot.body_torques, ref.body_torques @ m.T)
    # orientation: q_rot = q q_ref (up to the sign of the quaternion)
    qq = np.array([qmul(q, x) for x in ref.bodies.quat])
    sign = np.sign(np.sum(qq * rot.bodies.quat, axis=1))[:, None]
    close(rot.bodies.quat * sign, qq)
    if scene is bonded_pair:
        close(c1["moment_bending"], c0["moment_bending"] @ m.T)
        close(c1["moment_twist"], c0["moment_twist"])
        assert np.abs(c0["moment_twist"]).max() > 0.1 * TAU  # the load is really 3-D
        assert np.linalg.norm(c0["moment_bending"]) > 0.1 * TAU
    else:
        fs = np.linalg.norm(c0["fs"])
        assert fs == pytest.approx(0.3 * c0["fn"][0], rel=1e-9)  # on the Coulomb cone
        assert ref.energy()["friction_dissipation"] > 0.0
    close(energies(rot), energies(ref))


@pytest.mark.parametrize("scene", [bonded_pair, sliding_pair])
def test_swapping_i_and_j_changes_the_signs_only(scene):
    b, mt, prm = scene()
    ref = run(b, mt, prm)
    swp = run(swapped(b), mt, prm)
    c0, c1 = ref.contacts(), swp.contacts()
    close(c1["fn"], c0["fn"])
    close(c1["overlap"], c0["overlap"])
    close(c1["normal"], -c0["normal"])  # n points from body 1 to body 2
    close(c1["fs"], -c0["fs"])  # -(Fn n + Fs) acts on body 1
    if scene is bonded_pair:
        close(c1["moment_bending"], -c0["moment_bending"])  # -M acts on body 1
        close(c1["moment_twist"], c0["moment_twist"])  # M_twist = mt n: n flips, mt not
    close(swp.bodies.pos[::-1], ref.bodies.pos)
    close(swp.body_forces[::-1], ref.body_forces)
    close(swp.body_torques[::-1], ref.body_torques)
    close(energies(swp), energies(ref))
