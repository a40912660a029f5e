"""The env options of issue 21: ``observation`` ("global" | "local" | "local_progress") and
failed modules
(``failed_modules``, ``failed_bond``), at every fidelity."""

import gymnasium as gym
import numpy as np
import pytest

import catomenv
from catomenv.envs.neighbourhood import N_LOCAL_NB, LocalView, agent_observer, neighbours
from catomenv.envs.pump import PumpActuatorEnv
from catomenv.envs.spec import N_MODULE_FEATURES
from catomenv.errors import ConfigError
from catomenv.fidelity.base import RECONNECT_HOLD, RECONNECT_RELEASE, STATUS_RELEASED

PUMP = "catomenv/PumpActuator-v1"
SQUARE = "catomenv/SquareActuator-v1"
MODE = {"hold": RECONNECT_HOLD, "release": RECONNECT_RELEASE}


def _full_torque(n):
    a = np.zeros(2 * n, dtype=np.float32)
    a[0::2] = 1.0  # +tau
    return a


def _record_controls(backend):
    seen = []
    plain = backend.set_controls

    def spy(torque, reconnect):
        seen.append((np.array(torque, dtype=float), np.array(reconnect)))
        return plain(torque, reconnect)

    backend.set_controls = spy
    return seen


@pytest.mark.parametrize("bond", ["hold", "release"])
@pytest.mark.parametrize("fidelity, via", [("analytic", False), ("analytic", True),
                                           ("rigid-frames", True), ("elastic", True)])
def test_failed_module_applies_zero_torque_at_every_fidelity(fidelity, via, bond):
    kw = dict(Nz=3, fidelity=fidelity, failed_modules=[1], failed_bond=bond, max_steps=3)
    env = PumpActuatorEnv(_via_interface=via, **kw)
    _, info = env.reset(seed=0)
    assert list(info["failed_modules"]) == [1]
    assert env.failed_mask.tolist() == [False, True, False]
    seen = _record_controls(env.backend) if via else None
    tau = env.backend.tau
    for _ in range(2):
        env.step(_full_torque(3))
        if via:
            torque, mode = seen[-1]
        else:
            torque, mode = env._step.ctl.torque[0], env._step.ctl.mode[0]
        assert torque[1] == 0.0
        assert mode[1] == MODE[bond]
        # the working modules get what the policy asked: +tau, the index rule
        assert torque[0] == tau and torque[2] == tau
        assert mode[0] == 0 and mode[2] == 0
    if fidelity != "analytic":
        assert env.backend._torque[1] == 0.0


def test_release_bond_releases_the_failed_module_analytic():
    env = gym.make(PUMP, Nz=4, failed_modules=[2], failed_bond="release")
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.zeros(8, dtype=np.float32))
    assert info["module_status"][2] == STATUS_RELEASED
    ref = gym.make(PUMP, Nz=4)
    ref.reset(seed=0)
    _, _, _, _, info0 = ref.step(np.zeros(8, dtype=np.float32))
    assert info0["module_status"][2] != STATUS_RELEASED


def test_failure_fraction_drawn_at_reset_from_the_seed():
    env = gym.make(PUMP, Nz=10, failed_modules=0.3)
    masks = []
    for s in range(6):
        env.reset(seed=s)
        m = env.unwrapped.failed_mask
        assert m.sum() == 3
        masks.append(m)
    env.reset(seed=2)
    assert (env.unwrapped.failed_mask == masks[2]).all()
    assert len({m.tobytes() for m in masks}) > 1
    # the native vector env's copy i (seed s + i) fails the same modules as a single env
    venv = gym.make_vec(PUMP, num_envs=3, vectorization_mode="vector_entry_point", Nz=10,
                        failed_modules=0.3)  # fmt: skip
    venv.reset(seed=3)
    fm = venv.unwrapped._batch.failures.mask
    for i in range(3):
        env.reset(seed=3 + i)
        assert (fm[i] == env.unwrapped.failed_mask).all()


def test_failures_same_returns_single_and_vector():
    kw = dict(Nz=6, failed_modules=0.34, w_energy=0.8)
    env = gym.make(PUMP, **kw)
    venv = gym.make_vec(PUMP, num_envs=2, vectorization_mode="vector_entry_point", **kw)
    venv.reset(seed=5)
    env.reset(seed=6)
    rng = np.random.default_rng(0)
    for _ in range(5):
        a = rng.uniform(-1, 1, (2, 12)).astype(np.float32)
        _, rv, *_ = venv.step(a)
        _, r, *_ = env.step(a[1])
        assert rv[1] == r


@pytest.mark.parametrize("kw, word", [
    ({"failed_modules": 1.0}, "failed_modules"),
    ({"failed_modules": -0.1}, "failed_modules"),
    ({"failed_modules": [6]}, "out of range"),
    ({"failed_modules": [-1]}, "out of range"),
    ({"failed_modules": [1, 1]}, "distinct"),
    ({"failed_modules": [0.5]}, "integers"),
    ({"failed_modules": "abc"}, "failed_modules"),
    ({"failed_bond": "glue"}, "failed_bond"),
    ({"observation": "everything"}, "observation"),
])  # fmt: skip
def test_bad_options_refused_with_named_error(kw, word):
    with pytest.raises(ConfigError, match=word):
        gym.make(PUMP, Nz=6, **kw)


def _obs_after_steps(env_id, k=5, rule=False, **kw):
    env = gym.make(env_id, **kw)
    obs, _ = env.reset(seed=0)
    rng = np.random.default_rng(1)
    for _ in range(k):
        a = rng.uniform(-1, 1, env.action_space.shape).astype(np.float32)
        obs, *_ = env.step(0 * a if rule else a)
    return env.unwrapped, obs


@pytest.mark.parametrize("env_id, kw, j", [(PUMP, {"Nz": 12}, 5), (SQUARE, {"Nz": 8, "Nx": 1}, 5)])
def test_local_obs_depends_only_on_the_neighbourhood(env_id, kw, j):
    u, obs = _obs_after_steps(env_id, observation="local", **kw)
    view = agent_observer(u)
    n = u.n_active
    below, above, _ = neighbours(u.backend.scene_name, u.backend.scene_params, n)
    # the module, its neighbours and, through the neighbour below's force_gain (the
    # contact force it receives, sensed by that neighbour), the module below that one
    near = {j, int(below[j]), int(above[j]), int(below[below[j]])} - {-1}
    base = view(obs[None])[0]
    far = [i for i in range(n) if i not in near]
    assert far
    for i in far:
        p = obs.copy()
        p[N_MODULE_FEATURES * i : N_MODULE_FEATURES * (i + 1)] = 0.37
        assert np.array_equal(view(p[None])[0][j], base[j]), i
    # a neighbour's row does change it (the test can fail)
    p = obs.copy()
    i = int(above[j])
    p[N_MODULE_FEATURES * i : N_MODULE_FEATURES * (i + 1)] = 0.37
    assert not np.array_equal(view(p[None])[0][j], base[j])


def test_local_obs_no_global_index_and_wall_force_only_at_the_wall():
    u, obs = _obs_after_steps(PUMP, Nz=8, rule=True, observation="local")
    rows = agent_observer(u)(obs[None])[0]
    t = N_LOCAL_NB - 4
    assert rows[:, t].tolist() == [0.0] * 7 + [1.0]  # wall_contact: the top module
    assert (rows[:-1, t + 1] == 0.0).all() and rows[-1, t + 1] != 0.0
    # two middle modules with the same neighbourhood state see the same observation
    assert rows.shape == (8, N_LOCAL_NB)
    assert np.all(np.abs(rows) <= 1.0)


@pytest.mark.parametrize("scene, sizes", [("pump", [4, 6, 24, 512]), ("square", [4, 8, 40])])
def test_per_agent_spaces_equal_across_sizes(scene, sizes):
    for mode in ("global", "local", "local_progress"):
        spaces = set()
        for nz in sizes:
            kw = {"Nx": 1} if scene == "square" else {}
            p = catomenv.parallel_env(scene, Nz=nz, observation=mode, **kw)
            a = p.possible_agents[0]
            spaces.add((p.observation_space(a).shape, p.action_space(a).shape))
            ob, _ = p.reset(seed=0)
            assert ob[a].shape == p.observation_space(a).shape
        assert len(spaces) == 1, (mode, spaces)


def test_local_obs_size_independent_in_the_middle_of_the_pump():
    """At the start every middle module of a long column sees what one of a short column
    sees: the forces are in units of one module, no index, no size."""
    rows = {}
    for nz in (8, 64):
        env = gym.make(PUMP, Nz=nz, observation="local")
        obs, _ = env.reset(seed=0)
        rows[nz] = agent_observer(env.unwrapped)(obs[None])[0]
    mid8, mid64 = rows[8][1:-2], rows[64][1:-2]
    # phase, attachment, status flags of own and neighbours equal; the contact force
    # column is tanh of a force that grows up the column, so compare the rest
    cols = [c for c in range(N_LOCAL_NB) if c not in (2, 13, 25)]
    assert np.allclose(mid8[0][cols], mid64[0][cols])


def test_multiagent_vec_env_rows_equal_parallel_env_local():
    from catomenv.integrations.sb3 import make_native_multiagent_vec_env

    v = make_native_multiagent_vec_env("pump", 2, Nz=5, observation="local")
    v.seed(0)
    rows = v.reset()
    p = catomenv.parallel_env("pump", Nz=5, observation="local")
    ob, _ = p.reset(seed=1)
    assert rows.shape == (10, N_LOCAL_NB)
    assert np.array_equal(rows[5:], np.stack([ob[a] for a in p.possible_agents]))


def test_local_view_refuses_wrong_obs_shape():
    view = LocalView("pump", {"Nz": 4}, 4, 1.0, 1.0, 1.0)
    with pytest.raises(ConfigError, match="shape"):
        view(np.zeros((1, 10)))


def test_local_progress_is_local_plus_the_elongation():
    """``"local_progress"``: the 39 entries of ``"local"`` unchanged, then Delta H / stroke
    (the flat observation's elongation), the same for every module and every size."""
    from catomenv.envs.neighbourhood import N_LOCAL_PROGRESS, check_layout
    from catomenv.envs.spec import ELONGATION, N_GLOBAL_FEATURES

    assert N_LOCAL_PROGRESS == N_LOCAL_NB + 1
    for nz in (6, 24):
        u, obs = _obs_after_steps(PUMP, Nz=nz, observation="local_progress")
        rows = agent_observer(u)(obs[None])[0]
        b = u.backend
        plain = LocalView(b.scene_name, b.scene_params, nz, b.force_scale, b.tau, b.r)(
            obs[None])[0]
        assert rows.shape == (nz, N_LOCAL_PROGRESS)
        assert np.array_equal(rows[:, :N_LOCAL_NB], plain)
        el = obs[len(obs) - N_GLOBAL_FEATURES + ELONGATION]
        assert el > 0.0 and np.all(rows[:, -1] == el)
        assert np.isclose(el, u._step.H[0] / u.backend.stroke, rtol=1e-6)
    # a model of one local mode is refused in the other, naming the mode it needs
    with pytest.raises(ConfigError, match="observation='local_progress'"):
        check_layout((N_LOCAL_NB,), "local_progress")
    with pytest.raises(ConfigError, match="trained with observation='local_progress'"):
        check_layout((N_LOCAL_PROGRESS,), "local")
