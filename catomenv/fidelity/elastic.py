"""``fidelity="elastic"``: the full DEM of :mod:`catomenv.physics` behind ActuatorBackend.

One backend is one scene (:mod:`catomenv.scenes`) in a
:class:`catomenv.measure.quasistatic.QuasiStaticDriver`; :meth:`quasi_static_step` is the
driver's increment (the loading program of Sec. 4.1, Fig. 7, with the slow final approach
that mobilises friction), :meth:`dynamic_steps` moves the wall at a prescribed speed.

Scene keyword arguments are those of the analytic backend (so environments can switch
fidelity): square ``Nz``, ``Nx``, ``window`` (1 single, 2 double); primitive
``n_reattach``; pump ``Nz``, ``n_cycles``; all ``mu``, ``E`` (Pa), ``r`` (m), ``tau``
(N m), ``force_cap`` (accepted, unused: the DEM has no singularity). DEM-only keywords:
``ks_ratio``, ``damping``, ``dt_safety``, ``mass`` (kg), ``creep_s0``, ``creep_steps``,
``unbalanced_tol``, ``force_rtol``, ``speed`` (m/s). Unknown keywords are refused by name.

Modules that have rolled past the end of their line (deactivated, Sec. 3.1.1) are released
by the driver; for them the controls are ignored (torque 0, RELEASE).
"""

from __future__ import annotations

import numpy as np

from ..errors import ConfigError
from ..physics import NO_BOND
from ..validation import check_choice, check_int, check_keys, check_real
from .base import ActuatorBackend

SCENE_KWARGS = {
    "square": ("Nz", "Nx", "window", "mu", "E", "r", "tau", "force_cap"),
    "primitive": ("n_reattach", "mu", "E", "r", "tau", "force_cap"),
    "pump": ("Nz", "n_cycles", "mu", "E", "r", "tau", "force_cap"),
}
DEM_KWARGS = ("ks_ratio", "damping", "dt_safety", "mass", "creep_s0", "creep_steps",
              "unbalanced_tol", "force_rtol", "speed")  # fmt: skip


class ElasticBackend(ActuatorBackend):
    """DEM backend of ``scene`` in {"square", "pump", "primitive"} (see the module docstring)."""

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
            self._builder = ("primitive", check_int("n_reattach", kw.get("n_reattach", 1), 0, 512))
        else:
            self._builder = ("pump", check_int("Nz", kw.get("Nz", 10), 1, 512),
                             check_int("n_cycles", kw.get("n_cycles", 2), 1, 512))  # fmt: skip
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
        )
        self._damping = check_real("damping", kw.get("damping", 0.3), 0.0, 0.95)
        self._dt_safety = check_real("dt_safety", kw.get("dt_safety", 0.8), 0.0, 1.0,
                                     lo_open=True)  # fmt: skip
        self.reset()

    # ------------------------------------------------------------------ setup
    def _scene(self):
        from ..scenes import build_m1, build_pump, build_square

        b = self._builder
        if b[0] == "square":
            return build_square(b[1], b[2], b[3], **self._build_kw)
        if b[0] == "primitive":
            return build_m1(0.0, column_above=b[1] + 1, **self._build_kw)
        return build_pump(b[1], column_above=b[2] + 1, **self._build_kw)

    def reset(self, seed: int | None = None) -> None:
        """Rebuild the scene at elongation 0 (deterministic: the seed is not used)."""
        from ..measure.quasistatic import QuasiStaticDriver

        self.scene = self._scene()
        self.n_active = self.scene.n_active
        self.driver = QuasiStaticDriver(
            self.scene,
            damping=self._damping,
            dt_safety=self._dt_safety,
            approach=self._approach,
            track_energy=True,
        )
        a = self.driver.approach
        self.driver.relax(10 * a.unbalanced_tol, 10 * a.force_rtol)
        self._index0 = self.driver.sim.bodies.index[self.scene.attached_ids[:, 0]].copy()

    # ------------------------------------------------------------------ controls
    def set_controls(self, torque: np.ndarray, reconnect: np.ndarray) -> None:
        """Per-module torque (N m, + = the scene's rolling sense) and reconnect mode."""
        n = self.n_active
        t = np.asarray(torque, dtype=float).reshape(-1)
        m = np.asarray(reconnect).reshape(-1)
        if t.shape != (n,) or m.shape != (n,):
            raise ConfigError(f"torque and reconnect must have shape ({n},)")
        if not np.all(np.isfinite(t)):
            raise ConfigError("torque must be finite (N m)")
        if not np.all(np.isin(m, (0, 1, 2))):
            raise ConfigError("reconnect must be RECONNECT_INDEX_RULE/HOLD/RELEASE (0, 1, 2)")
        rel = self.driver.released
        t = np.where(rel, 0.0, t)
        m = np.where(rel, 2, m).astype(np.int8)
        sc = self.scene
        self.driver.sim.set_torque(sc.active_ids, t[:, None] * sc.torque_axis)
        self.driver.sim.bodies.reconnect[sc.active_ids] = m

    # ------------------------------------------------------------------ time
    def quasi_static_step(self, dH: float) -> float:
        """Move the upper wall by dH (m), relax to equilibrium, return the wall force (N)."""
        dH = check_real("dH", dH, -self.r, 10 * self.r, unit="m")
        return float(self.driver.increment(dH).force)

    def dynamic_steps(self, n_steps: int, wall_velocity: float) -> float:
        """Advance n_steps DEM steps with the wall at wall_velocity (m/s); mean wall force (N)."""
        n = check_int("n_steps", n_steps, 1, 10**8)
        v = check_real("wall_velocity", wall_velocity, -10.0, 10.0, unit="m/s")
        d = self.driver
        d._set_wall_velocity(v)
        every = max(1, min(n, d.approach.check_every))
        total, k, done = 0.0, 0, 0
        while done < n:
            s = min(every, n - done)
            d.sim.step(s)
            done += s
            total += d.wall_force()
            k += 1
            d.check_deactivation()
        d._set_wall_velocity(0.0)
        d.dH += v * n * d.sim.dt
        d.steps += n
        return total / k

    @property
    def elongation(self) -> float:
        """Current elongation dH of the actuator (m)."""
        return float(self.driver.dH)

    # ------------------------------------------------------------------ observations
    def module_state(self) -> dict[str, np.ndarray]:
        """phase (rad), attachment (reattachments so far, -1 none), contact_force (N), working."""
        d = self.driver
        sim = d.sim
        c = sim.contacts()
        alpha, partner = d.rolling_angles(c)
        att = np.where(partner >= 0, sim.bodies.index[np.maximum(partner, 0)] - self._index0, -1)
        fmax = np.zeros(self.n_active)
        nb = c["kind"] == NO_BOND
        for a_, o_ in ((c["i"], c["j"]), (c["j"], c["i"])):
            k = d._act_of[a_]
            sel = nb & (k >= 0) & (sim.bodies.role[o_] == 0)
            np.maximum.at(fmax, k[sel], np.maximum(c["fn"][sel], 0.0))
        working = (~d.released) & (fmax > 1e-3 * self.tau / self.r)
        return {
            "phase": np.nan_to_num(alpha, nan=0.0),
            "attachment": att.astype(np.int64),
            "contact_force": fmax,
            "working": working,
        }

    def torque_work(self) -> float:
        """Cumulative work of the actuation torques since reset (J), from the energy ledger."""
        return float(self.driver.sim.energy()["torque_work"])

    def __repr__(self) -> str:
        return (f"ElasticBackend({self.scene_name!r}, n_active={self.n_active}, "
                f"E={self.E:g}, mu={self.mu:g})")  # fmt: skip


__all__ = ["ElasticBackend", "SCENE_KWARGS", "DEM_KWARGS"]
