"""catomenv.defaults is the one home of every default and range: the configs, the
measurement programs, the scene builders, the backends and the envs read it."""

import dataclasses
import inspect
import re

import numpy as np
import pytest
import yaml

from catomenv import config as C
from catomenv import defaults as D
from catomenv.errors import ConfigError
from catomenv.fidelity import make_backend
from catomenv.fidelity.analytic_backend import AnalyticBackend, scene_params, scene_scales
from catomenv.measure.quasistatic import Approach, QuasiStaticDriver
from catomenv.scenes import build_m1, build_pump, build_square

SECTIONS = {
    "scene": (C.SceneConfig, D.SCENE),
    "module": (C.ModuleConfig, D.MODULE),
    "actuation": (C.ActuationConfig, D.ACTUATION),
    "dem": (C.DEMConfig, D.DEM),
    "program": (C.ProgramConfig, D.PROGRAM),
}


@pytest.mark.parametrize("section", list(SECTIONS))
def test_config_sections_take_their_defaults_from_the_table(section):
    cls, table = SECTIONS[section]
    obj = cls()
    for f in dataclasses.fields(cls):
        if f.name in table:
            assert getattr(obj, f.name) == table[f.name].default, f.name


def test_the_config_docstring_shows_the_table_defaults():
    block = C.__doc__.split(".. code-block:: yaml", 1)[1].split("\nSee ", 1)[0]
    block = block.split("\nThe values shown", 1)[0]
    doc = yaml.safe_load(re.sub(r"#.*", "", block))
    for section, (cls, table) in SECTIONS.items():
        for key, value in doc[section].items():
            if key in table:
                want = table[key].default
                got = float(value) if isinstance(want, float) else value  # YAML: 1.0e6 is str
                assert got == pytest.approx(want) if isinstance(want, float) else got == want, (
                    f"{section}.{key}"
                )
            else:  # a documented example value of a key without a default row
                assert key in {f.name for f in dataclasses.fields(cls)}


def test_approach_and_program_share_defaults_and_ranges():
    a = Approach()
    for k in D.APPROACH_KEYS:
        assert getattr(a, k) == D.PROGRAM[k].default
    assert Approach.from_program(C.ProgramConfig()) == a
    p = C.ProgramConfig(creep_profile="smooth", max_relax_steps=123, deactivation="remove")
    b = Approach.from_program(p)
    assert (b.creep_profile, b.max_relax_steps, b.deactivation) == ("smooth", 123, "remove")
    for k, bad in (("speed", 0.0), ("max_relax_steps", 0), ("creep_profile", "cubic")):
        with pytest.raises(ConfigError, match=f"Approach.{k}"):
            Approach(**{k: bad})
        with pytest.raises(ConfigError, match=f"program.{k}"):
            C.ProgramConfig(**{k: bad})


def test_driver_and_builders_take_their_defaults_from_the_table():
    sig = inspect.signature(QuasiStaticDriver.__init__).parameters
    assert sig["damping"].default == D.DEM["damping"].default
    assert sig["dt_safety"].default == D.DEM["dt_safety"].default
    for build in (build_m1, build_pump, build_square):
        p = inspect.signature(build).parameters
        for k in ("E", "mu", "ks_ratio", "mass", "r"):
            assert p[k].default == D.MODULE[k].default, (build.__name__, k)
        assert p["tau"].default == D.ACTUATION["tau"].default


# the values the elastic env numbers (README, docs, test tolerances) were measured with
ENV_DEM_EFFECTIVE = {
    "square": {"speed": 0.05, "creep_s0": 10.0, "unbalanced_tol": 1e-3, "force_rtol": 1e-3},
    "pump": {"speed": 0.5, "creep_s0": 30.0, "unbalanced_tol": 1e-4, "force_rtol": 1e-4},
    "primitive": {"speed": 0.05, "creep_s0": 2.5, "unbalanced_tol": 1e-4, "force_rtol": 1e-4},
}


@pytest.mark.parametrize("scene", ["square", "pump", "primitive"])
def test_env_dem_defaults_are_the_measured_ones(scene):
    d = D.env_dem_defaults(scene)
    want = {"creep_profile": "smooth", "dt_safety": 0.8, "max_relax_steps": 30000,
            "creep_steps": 3000, "damping": 0.3, "ks_ratio": 0.3, "mass": D.MASS_MODULE,
            "weak_strength": D.WEAK_BOND_STRENGTH, "solver": "relax",
            "implicit_tol": D.PROGRAM["implicit_tol"].default,
            "implicit_substeps": D.PROGRAM["implicit_substeps"].default,
            "implicit_max_depth": D.PROGRAM["implicit_max_depth"].default,
            **ENV_DEM_EFFECTIVE[scene]}  # fmt: skip
    assert d == want
    # where they differ from the measurement defaults, ENV_DEM names the difference
    measure = {k: D._dem_param(k).default for k in D.DEM_KWARGS}
    named = {**D.ENV_DEM["all"], **D.ENV_DEM[scene]}
    assert {k for k in d if d[k] != measure[k]} <= set(named)


def test_the_elastic_backend_uses_the_env_dem_defaults():
    be = make_backend("primitive", "elastic")
    d = D.env_dem_defaults("primitive")
    a = be._approach
    for k in D.APPROACH_KEYS:
        assert getattr(a, k) == d.get(k, D.PROGRAM[k].default), k
    assert (be._damping, be._dt_safety) == (d["damping"], d["dt_safety"])
    assert be.driver.sim.params.dt_safety == d["dt_safety"]


SHARED = {"square": {"Nz": 5, "Nx": 1, "window": 2, "mu": 0.3, "E": 50e6, "tau": 8e-12},
          "pump": {"Nz": 3, "n_cycles": 3, "mu": 0.2, "r": 50e-6, "force_cap": 5.0},
          "primitive": {"n_reattach": 2, "mu": 0.5}}  # fmt: skip


@pytest.mark.parametrize("scene", list(SHARED))
def test_every_fidelity_validates_the_scene_kwargs_alike(scene):
    a = scene_params(scene, SHARED[scene])
    d = scene_params(scene, SHARED[scene], dem=True)
    for k in D.BACKEND_SCENE[scene]:
        assert a[k] == d[k], k
    np.testing.assert_array_equal(a.get("amax", 0), d.get("amax", 0))
    assert scene_scales(scene, a) == scene_scales(scene, d)
    for k, p in D.BACKEND_SCENE[scene].items():
        if p.kind not in ("real", "int") or p.hi is None:
            continue
        bad = p.hi + 1 if k not in D.DEM_SCENE_LIMITS else D.DEM_SCENE_LIMITS[k][1] + 1
        msgs = []
        for dem in (False, True):
            if not dem and k in D.DEM_SCENE_LIMITS and bad <= p.hi:
                continue
            with pytest.raises(ConfigError, match=rf"^{k} = ") as e:
                scene_params(scene, {**SHARED[scene], k: bad}, dem=dem)
            msgs.append(str(e.value))
        assert len(set(msgs)) == 1, msgs  # the same message, the same range


def test_dem_scene_limits_are_the_only_narrower_ranges():
    # n_reattach = 0 (no reattachment) exists only in the rigid model
    assert scene_params("primitive", {"n_reattach": 0})["n_reattach"] == 0
    with pytest.raises(ConfigError, match=r"n_reattach = 0 is out of range; allowed \[1, 512\]"):
        scene_params("primitive", {"n_reattach": 0}, dem=True)
    with pytest.raises(ConfigError, match=r"n_cycles = 600 .*\[1, 512\]"):
        scene_params("pump", {"n_cycles": 600}, dem=True)
    assert scene_params("pump", {"n_cycles": 600})["n_cycles"] == 600


@pytest.mark.parametrize("scene,kw", [("primitive", {}), ("pump", {"Nz": 2})])
def test_elastic_and_analytic_backends_share_the_scales(scene, kw):
    a = AnalyticBackend(scene, **kw)
    e = make_backend(scene, "elastic", **kw)
    for k in scene_scales(scene, scene_params(scene, kw))._fields:
        assert getattr(a, k) == getattr(e, k), k
