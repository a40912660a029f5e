"""``fidelity="elastic"``: the full DEM of :mod:`catomenv.physics` behind ActuatorBackend.

One backend is one scene (:mod:`catomenv.scenes`) in a
:class:`catomenv.measure.quasistatic.QuasiStaticDriver`. Time advances only through the
driver's own stepping (nothing here re-implements its loop):

* :meth:`ElasticBackend.quasi_static_step` is :meth:`QuasiStaticDriver.increment` (the
  loading program of Sec. 4.1, Fig. 7, A-B-C-D, with the slow final approach that
  mobilises friction); ``dH = 0`` is :meth:`QuasiStaticDriver.relax` at the fine
  tolerances plus :meth:`QuasiStaticDriver.average` (apply the controls, measure, the wall
  does not move);
* :meth:`ElasticBackend.lift_step` (task ``lift``, payload ``P`` N on the upper wall):
  measure at the current wall position with the new controls (as ``dH = 0``); only if the
  measured force carries the payload (``F >= P``) the wall advances by one increment,
  otherwise it stays (stall). These are the analytic backend's lift semantics with the
  forces measured by the DEM. A true payload (the upper wall a dynamic body under a
  constant force ``-P``) is not used: the wall then rises only as fast as the modules roll
  against it, some 1e5 DEM steps per increment (measured by the rigid-frames engineer),
  far too slow for an env step;
* :meth:`ElasticBackend.dynamic_steps` is :meth:`QuasiStaticDriver.move` of
  ``v n dt`` in exactly ``n`` steps (wall at ``v``), chunked by ``approach.check_every``
  to average the wall force.

Controls reach the kernel: the torque of module ``i`` is ``tau_i * torque_axis_i`` in
``Bodies.torque`` (N m, along its rolling axis; ``+tau`` is the paper's fixed schedule)
and its reconnect mode goes to ``Bodies.reconnect`` (Sec. 3.3 rule, HOLD, RELEASE), which
the cohesion kernel applies every step (:mod:`catomenv.physics.cohesion`). The actuation
torque is reacted through the weak connection: a module being released (RELEASE) or
holding no connection (no weak partner and HOLD) is driven with zero torque, so that it
cannot spin up freely. Deactivated modules (rolled past the end of their line, Sec. 3.1.1,
released by the driver) ignore the controls (torque 0, RELEASE).

Observation (:meth:`ElasticBackend.module_state`), from the DEM state:

* ``phase``: rolling angle alpha of Eq. (17) of the module about its weak partner(s)
  (:meth:`QuasiStaticDriver.rolling_angles`), 0 without a partner;
* ``attachment``: ``Bodies.index`` of the weak partner (the highest one, as
  :meth:`catomenv.physics.Simulation.weak_partners` lists them) minus that of the partner
  at the start; the lattices' indexes ascend by one per fixed module along each rolling
  line, so this is the number of reattachments; -1 without a partner;
* ``contact_force``: normal force (N, compression > 0) on what the module pushes: for
  mechanism M-I (square, primitive) the fixed modules it cannot bond to (the other frame),
  for M-III (pump) the next module up the column, the device for the top one;
* ``status``: DEACTIVATED (released by the driver at the end of its line), RELEASED (no
  weak partner), STUCK (a weak partner, and touching a fixed module the index rule would
  reconnect to -- it holds its old connection past the reattachment point), else ENGAGED.

Torque work (:meth:`ElasticBackend.torque_work`): ``sum_i |tau_i| |dphi_i|`` over the
modules engaged at the start of a step, ``dphi_i`` the rotation of the module about its
torque axis over the step (from ``Bodies.quat``), counted from the reset.

Scales (``stroke``, ``cycle``, ``phase_scale``, ``attachment_scale``, ``force_scale``,
``dphi_cycle``) are those of the analytic backend of the same scene, so that observations
are normalised identically across fidelities.

Scene keyword arguments are those of the analytic backend (so environments can switch
fidelity): square ``Nz``, ``Nx``, ``window`` (1 single, 2 double); primitive
``n_reattach`` (1-512: the DEM primitive has at least one module above the start); pump
``Nz``, ``n_cycles``; all ``mu``, ``E`` (Pa), ``r`` (m), ``tau`` (N m), ``force_cap``
(accepted, unused: the DEM has no singularity). DEM-only keywords: ``ks_ratio``,
``damping``, ``dt_safety``, ``mass`` (kg), ``creep_s0``, ``creep_steps``,
``creep_profile`` (``smooth``, the default, as the scene configs: the final approach with
v ~ sin^2; ``linear``: constant speed, 0.1-0.2 % off Eq. (16) on the M-I env and 1-1.7 %
off Eq. (25) on a 3-module pump against 2e-5 and 1e-4 smooth, at the same cost),
``unbalanced_tol``, ``force_rtol``, ``speed`` (m/s), ``max_relax_steps`` (relaxation budget
per phase, default 30000 steps: a structure without load -- every torque zero or every
module released -- has no meaningful unbalanced-force ratio and runs into the budget;
loaded scenes converge within it, e.g. the 10-module pump in < 15000 steps per
increment). Unknown keywords are refused by name.

Dynamic time mode: the wall speed matters. With Cundall's local damping a module follows
the wall only up to some speed: on the M-I primitive (defaults) it keeps contact at
1e-4 m/s (mean force ~ the quasi-static one, oscillating) but loses it at 1e-3 m/s (the
envs' default ``wall_velocity``): zero force.

Reset: the relaxed initial structure is built once and restored by copy (deterministic;
the seed is not used: the DEM has no randomness). ``elongation > 0`` is reached by one
increment of the loading program under the fixed schedule and the index rule. After a
reset the controls are the ones the structure was relaxed under: the fixed schedule
(``+tau``) and the index rule.
"""

from __future__ import annotations

import copy

import numpy as np

from ..config import CREEP_PROFILES
from ..errors import ConfigError
from ..physics import FIXED, NO_BOND, WEAK
from ..validation import check_choice, check_int, check_keys, check_real
from .base import (
    RECONNECT_HOLD,
    RECONNECT_INDEX_RULE,
    RECONNECT_RELEASE,
    STATUS_DEACTIVATED,
    STATUS_ENGAGED,
    STATUS_RELEASED,
    STATUS_STUCK,
    ActuatorBackend,
)

SCENE_KWARGS = {
    "square": ("Nz", "Nx", "window", "mu", "E", "r", "tau", "force_cap"),
    "primitive": ("n_reattach", "mu", "E", "r", "tau", "force_cap"),
    "pump": ("Nz", "n_cycles", "mu", "E", "r", "tau", "force_cap"),
}
DEM_KWARGS = ("ks_ratio", "damping", "dt_safety", "mass", "creep_s0", "creep_steps",
              "creep_profile", "unbalanced_tol", "force_rtol", "speed",
              "max_relax_steps")  # fmt: skip


def twist_angles(q0: np.ndarray, q1: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """Rotation angle (rad) about ``axis`` (k,3 unit) taking quaternions q0 to q1 (k,4 w,x,y,z).

    Swing-twist decomposition of ``q1 q0^*``: the twist angle ``2 atan2(v . axis, w)``,
    wrapped to (-pi, pi].
    """
    w0, v0 = q0[:, 0], -q0[:, 1:]
    w1, v1 = q1[:, 0], q1[:, 1:]
    w = w1 * w0 - np.einsum("ij,ij->i", v1, v0)
    v = w1[:, None] * v0 + w0[:, None] * v1 + np.cross(v1, v0)
    a = 2.0 * np.arctan2(np.einsum("ij,ij->i", v, axis), w)
    return (a + np.pi) % (2.0 * np.pi) - np.pi


class ElasticBackend(ActuatorBackend):
    """DEM backend of ``scene`` in {"square", "pump", "primitive"} (see the module docstring).

    Attributes kept stable for subclasses (rigid-frames): ``scene_name`` (str), ``scene``
    (the :class:`catomenv.scenes.Scene` being simulated), ``driver`` (its
    :class:`QuasiStaticDriver`), ``n_active``, ``_builder``, ``_build_kw``,
    ``_approach``, ``_damping``, ``_dt_safety``, ``_index0``; hooks ``_scene()`` and
    ``_make_driver(scene)``.
    """

    fidelity = "elastic"

    def __init__(self, scene: str, **kwargs):
        from .. import MASS_MODULE, R_MODULE, TAU_MODULE

        check_choice("scene", scene, SCENE_KWARGS)
        check_keys(f"{scene} scene kwargs (elastic)", kwargs, SCENE_KWARGS[scene] + DEM_KWARGS)
        self.scene_name = scene
        kw = kwargs
        self.r = check_real("r", kw.get("r", R_MODULE), 1e-9, 1.0, lo_open=True, unit="m")
        self.tau = check_real("tau", kw.get("tau", TAU_MODULE), 0.0, 1.0, lo_open=True,
                              unit="N m")  # fmt: skip
        mu_default, mu_max = (0.04, 0.3) if scene == "pump" else (0.1, 1.0)
        self.mu = check_real("mu", kw.get("mu", mu_default), 0.0, mu_max)
        self.E = check_real("E", kw.get("E", 100e6), 1e5, 1e12, unit="Pa")
        check_real("force_cap", kw.get("force_cap", 20.0), 1.0, 1e6)
        self._build_kw = {
            "r": self.r,
            "tau": self.tau,
            "E": self.E,
            "mu": self.mu,
            "ks_ratio": check_real("ks_ratio", kw.get("ks_ratio", 0.3), 0.0, 1.0, lo_open=True),
            "mass": check_real(
                "mass", kw.get("mass", MASS_MODULE), 0.0, None, lo_open=True, unit="kg"
            ),  # fmt: skip
        }
        if scene == "square":
            self._builder = ("square", check_int("Nz", kw.get("Nz", 8), 2, 512),
                             check_int("Nx", kw.get("Nx", 2), 1, 64),
                             "single" if check_int("window", kw.get("window", 1), 1, 2) == 1
                             else "double")  # fmt: skip
        elif scene == "primitive":
            self._builder = ("primitive", check_int("n_reattach", kw.get("n_reattach", 1), 1, 512))
        else:
            self._builder = ("pump", check_int("Nz", kw.get("Nz", 10), 1, 512),
                             check_int("n_cycles", kw.get("n_cycles", 2), 1, 512))  # fmt: skip
        self._set_scales(kw)
        square = scene == "square"
        from ..measure.quasistatic import Approach

        self._approach = Approach(
            speed=check_real(
                "speed",
                kw.get("speed", 0.5 if scene == "pump" else 0.05),
                0.0,
                100.0,
                lo_open=True,
                unit="m/s",
            ),  # fmt: skip
            creep_s0=check_real(
                "creep_s0",
                kw.get("creep_s0", 10.0 if square else 30.0 if scene == "pump" else 2.5),
                0.0,
                1e6,
            ),
            creep_steps=check_int("creep_steps", kw.get("creep_steps", 3000), 1, 10**8),
            creep_profile=check_choice(
                "creep_profile", kw.get("creep_profile", "smooth"), CREEP_PROFILES
            ),
            unbalanced_tol=check_real(
                "unbalanced_tol",
                kw.get("unbalanced_tol", 1e-3 if square else 1e-4),
                0.0,
                1.0,
                lo_open=True,
            ),
            force_rtol=check_real(
                "force_rtol", kw.get("force_rtol", 1e-3 if square else 1e-4), 0.0, 1.0, lo_open=True
            ),  # fmt: skip
            max_relax_steps=check_int(
                "max_relax_steps", kw.get("max_relax_steps", 30000), 100, 10**9
            ),
        )
        self._damping = check_real("damping", kw.get("damping", 0.3), 0.0, 0.95)
        self._dt_safety = check_real("dt_safety", kw.get("dt_safety", 0.8), 0.0, 1.0,
                                     lo_open=True)  # fmt: skip
        self._snapshot = None
        self._state_of = None
        self.reset()

    def _set_scales(self, kw: dict) -> None:
        """Normalisation scales of the analytic backend of the same scene (m, rad, N)."""
        from . import analytic_backend as ab

        r = self.r
        p = ab.scene_params(self.scene_name, {k: kw[k] for k in SCENE_KWARGS[self.scene_name]
                                              if k in kw})  # fmt: skip
        self.cycle = 2.0 * r
        if self.scene_name == "pump":
            n = p["Nz"]
            self.stroke = 2.0 * r * p["n_cycles"]
            self.phase_scale = ab.M3_ALPHA_MAX
            self.attachment_scale = float(p["n_cycles"] + 1)
            self.force_scale = 4.0 * self.tau / r * max(1.0, 0.5 * n)
            self.dphi_cycle = ab.M3_DPHI_CYCLE
        else:
            amax = int(p["amax"].max())
            self.stroke = 2.0 * r * amax + ab.M1_H_ALIGN_UNIT * r
            self.phase_scale = ab.M1_ALPHA_ALIGN
            self.attachment_scale = float(max(amax, 1))
            self.force_scale = 8.0 * self.tau / r
            self.dphi_cycle = ab.M1_DPHI_ATTACH

    # ------------------------------------------------------------------ setup
    def _scene(self):
        """Build the scene (a fresh :class:`catomenv.scenes.Scene`) at elongation 0."""
        from ..scenes import build_m1, build_pump, build_square

        b = self._builder
        if b[0] == "square":
            return build_square(b[1], b[2], b[3], **self._build_kw)
        if b[0] == "primitive":
            # the module makes one reattachment per fixed module above its start
            return build_m1(0.0, column_above=b[1], **self._build_kw)
        return build_pump(b[1], column_above=b[2] + 1, **self._build_kw)

    def _make_driver(self, scene):
        """The quasi-static driver of ``scene`` (subclasses return another driver class)."""
        from ..measure.quasistatic import QuasiStaticDriver

        return QuasiStaticDriver(
            scene,
            damping=self._damping,
            dt_safety=self._dt_safety,
            approach=self._approach,
            track_energy=True,
        )

    def reset(self, seed: int | None = None, elongation: float = 0.0) -> None:
        """Restore the relaxed initial structure, then load it to ``elongation`` (m).

        The first call builds the scene and relaxes it (coarse tolerances); later calls
        restore a copy of that state (same numbers every time; ``seed`` is not used). For
        ``elongation > 0`` one increment of the loading program (Sec. 4.1) under the
        fixed schedule and the index rule brings the wall there.
        """
        elongation = check_real("elongation", elongation, 0.0, self.stroke, hi_open=True,
                                unit="m")  # fmt: skip
        if self._snapshot is None:
            scene = self._scene()
            drv = self._make_driver(scene)
            a = drv.approach
            drv.relax(10 * a.unbalanced_tol, 10 * a.force_rtol)
            drv.steps = 0
            self._snapshot = drv
        self.driver = copy.deepcopy(self._snapshot)
        self.scene = self.driver.scene
        self.n_active = self.scene.n_active
        self._index0 = self.driver.sim.bodies.index[self.scene.attached_ids[:, 0]].copy()
        self._new_episode()
        if elongation > 0.0:
            self.driver.reset_controls()
            self.driver.sim.bodies.reconnect[self.scene.active_ids] = RECONNECT_INDEX_RULE
            self.driver.increment(elongation)
            self._cache = None
        self._work = 0.0

    def _new_episode(self) -> None:
        """Per-episode bookkeeping of the current ``driver`` (also after a subclass reset)."""
        n = self.n_active
        self._state_of = self.driver
        self._work = 0.0
        self._torque = self.tau * np.ones(n)
        self._mode = np.full(n, RECONNECT_INDEX_RULE, dtype=np.int8)
        self._cache = None
        b = self.driver.sim.bodies
        sc = self.scene
        # materials that cohere weakly with each module (for the stuck test)
        weak = self.driver.sim.materials.bond == WEAK
        self._weak_mat = weak[b.material[sc.active_ids]]  # (n, n_materials)
        # M-III: module k pushes module k + 1, the top one the device (upper wall)
        self._pump = sc.kind == "pump"
        self._next_up = np.append(sc.active_ids[1:], -1).astype(np.int64)
        self._upper_mask = np.zeros(b.n, dtype=bool)
        self._upper_mask[sc.upper_ids] = True

    def _episode(self) -> None:
        if self._state_of is not self.driver:
            self._index0 = self.driver.sim.bodies.index[self.scene.attached_ids[:, 0]].copy()
            self._new_episode()

    # ------------------------------------------------------------------ controls
    def set_controls(self, torque: np.ndarray, reconnect: np.ndarray) -> None:
        """Per-module torque (N m, + = the scene's rolling sense) and reconnect mode.

        Written to ``Bodies.torque`` (``torque_i * torque_axis_i``) and
        ``Bodies.reconnect`` of the active modules; see the module docstring for the
        modules that get zero torque.
        """
        self._episode()
        n = self.n_active
        t = np.asarray(torque, dtype=float).reshape(-1)
        m = np.asarray(reconnect).reshape(-1)
        if t.shape != (n,) or m.shape != (n,):
            raise ConfigError(f"torque and reconnect must have shape ({n},)")
        if not np.all(np.isfinite(t)):
            raise ConfigError("torque must be finite (N m)")
        if not np.all(np.isin(m, (0, 1, 2))):
            raise ConfigError("reconnect must be RECONNECT_INDEX_RULE/HOLD/RELEASE (0, 1, 2)")
        self._torque = t.copy()
        self._mode = m.astype(np.int8)
        self._apply_controls()

    def _apply_controls(self) -> None:
        d, sc = self.driver, self.scene
        st = self.module_state()["status"]
        m = np.where(d.released, RECONNECT_RELEASE, self._mode).astype(np.int8)
        free = (m == RECONNECT_RELEASE) | ((st == STATUS_RELEASED) & (m == RECONNECT_HOLD))
        t = np.where(free, 0.0, self._torque)
        d.sim.set_torque(sc.active_ids, t[:, None] * sc.torque_axis)
        d.sim.bodies.reconnect[sc.active_ids] = m
        self._cache = None

    # ------------------------------------------------------------------ time
    def _advance(self, fn):
        """Run ``fn()`` (driver stepping), charge the torque work, return its result."""
        self._episode()
        st = self.module_state()["status"]
        b = self.driver.sim.bodies
        ids = self.scene.active_ids
        q0 = b.quat[ids].copy()
        tq = np.linalg.norm(b.torque[ids], axis=1)
        out = fn()
        dphi = twist_angles(q0, b.quat[ids], self.scene.torque_axis)
        self._work += float(np.sum(np.where(st == STATUS_ENGAGED, tq * np.abs(dphi), 0.0)))
        self._cache = None
        return out

    def _measure(self) -> float:
        """Relax at the fine tolerances without moving the wall, average the force (N)."""
        d = self.driver
        a = d.approach
        d.relax(a.unbalanced_tol, a.force_rtol)
        return float(d.average())

    def quasi_static_step(self, dH: float) -> float:
        """Move the upper wall by dH (m), relax to equilibrium, return the wall force (N).

        One :meth:`QuasiStaticDriver.increment` (Sec. 4.1, Fig. 7); ``dH = 0``: relax and
        measure without moving.
        """
        dH = check_real("dH", dH, -self.r, 10 * self.r, unit="m")
        if dH == 0.0:
            return self._advance(self._measure)
        return self._advance(lambda: float(self.driver.increment(dH).force))

    def lift_step(self, dH: float, payload: float) -> tuple[float, bool]:
        """Increment under a payload (N) on the upper wall: move only if the force carries it.

        Measure at the current position with the current controls (relax, average); if
        the force is at least ``payload`` the wall advances by ``dH`` (one increment) and
        the force after it is returned, else the wall stays (stall). Returns
        ``(force N, moved)``.
        """
        dH = check_real("dH", dH, 0.0, 10 * self.r, unit="m")
        payload = check_real("payload", payload, 0.0, None, unit="N")
        f0 = self.quasi_static_step(0.0)
        if f0 >= payload and dH > 0.0:
            return self.quasi_static_step(dH), True
        return f0, False

    def dynamic_steps(self, n_steps: int, wall_velocity: float) -> float:
        """Advance n_steps DEM steps with the wall at wall_velocity (m/s); mean wall force (N).

        :meth:`QuasiStaticDriver.move` of ``v k dt`` in exactly ``k`` steps per chunk of
        ``approach.check_every`` steps; the force is sampled after every chunk.
        """
        n = check_int("n_steps", n_steps, 1, 10**8)
        v = check_real("wall_velocity", wall_velocity, -10.0, 10.0, unit="m/s")
        d = self.driver

        def run():
            every = max(1, min(n, d.approach.check_every))
            total, k, done = 0.0, 0, 0
            while done < n:
                s = min(every, n - done)
                if v != 0.0:
                    d.move(v * s * d.sim.dt, n_steps=s)
                else:
                    d.sim.step(s)
                    d.steps += s
                    d.check_deactivation()
                done += s
                total += d.wall_force()
                k += 1
            return total / k

        return self._advance(run)

    @property
    def elongation(self) -> float:
        """Current elongation dH of the actuator (m)."""
        return float(self.driver.dH)

    # ------------------------------------------------------------------ observations
    def module_state(self) -> dict[str, np.ndarray]:
        """phase (rad), attachment (-), contact_force (N), status, working (module docstring)."""
        self._episode()
        sim = self.driver.sim
        key = sim.n_steps
        if self._cache is not None and self._cache[0] == key:
            return {k: v.copy() for k, v in self._cache[1].items()}
        d, b = self.driver, sim.bodies
        n = self.n_active
        c = sim.contacts()
        alpha, _ = d.rolling_angles(c)
        ka, kb = d._act_of[c["i"]], d._act_of[c["j"]]
        wk = c["kind"] == WEAK
        partner_idx = np.full(n, np.iinfo(np.int64).min)
        for k_, o_ in ((ka, c["j"]), (kb, c["i"])):
            s = wk & (k_ >= 0)
            np.maximum.at(partner_idx, k_[s], b.index[o_[s]])
        has = partner_idx > np.iinfo(np.int64).min
        att = np.where(has, partner_idx - self._index0, -1)
        fn = np.maximum(c["fn"], 0.0)
        force = np.zeros(n)
        stuck = np.zeros(n, dtype=bool)
        nb = c["kind"] == NO_BOND
        for k_, o_ in ((ka, c["j"]), (kb, c["i"])):
            s = nb & (k_ >= 0)
            k, o = k_[s], o_[s]
            fixed = b.role[o] == FIXED
            cohere = self._weak_mat[k, b.material[o]]
            if self._pump:
                pushed = np.where(k == n - 1, self._upper_mask[o], o == self._next_up[k])
            else:
                pushed = fixed & ~cohere
            np.add.at(force, k[pushed], fn[s][pushed])
            # the index rule would reconnect to it: a cohering fixed module, higher index
            blocked = fixed & cohere & (b.index[o] > partner_idx[k]) & (fn[s] > 0.0)
            stuck[k[blocked & has[k]]] = True
        status = np.full(n, STATUS_ENGAGED, dtype=np.int8)
        status[stuck] = STATUS_STUCK
        status[~has] = STATUS_RELEASED
        status[d.released] = STATUS_DEACTIVATED
        phase = np.where(has, np.nan_to_num(alpha, nan=0.0), 0.0)
        out = {
            "phase": phase,
            "attachment": att.astype(np.int64),
            "contact_force": force,
            "status": status,
            "working": status == STATUS_ENGAGED,
        }
        self._cache = (key, out)
        return {k: v.copy() for k, v in out.items()}

    def torque_work(self) -> float:
        """Energy drawn by the torques since reset (J): sum |tau_i| |dphi_i| over engaged steps."""
        self._episode()
        return float(self._work)

    def __repr__(self) -> str:
        return (f"ElasticBackend({self.scene_name!r}, n_active={self.n_active}, "
                f"E={self.E:g}, mu={self.mu:g})")  # fmt: skip


__all__ = ["ElasticBackend", "SCENE_KWARGS", "DEM_KWARGS", "twist_angles"]
