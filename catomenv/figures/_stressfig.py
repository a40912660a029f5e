"""Shared code of the sigma_zz maps (Figs. 13, 15, 20)."""

from __future__ import annotations

import numpy as np

from ..measure import write_csv
from ..measure.stress import plot_map, pump_section, square_section, stress_maps
from ._dem import base_config, plt


def run_stress(out_dir, fig: str, title: str, cfg_name: str, dH_r, quick: bool, overrides=None):
    cfg = base_config(cfg_name)
    if overrides:
        cfg = cfg.with_overrides(overrides)
    if quick and cfg.scene.kind == "square":
        cfg = cfg.with_overrides({"scene.Nx": 2})
    r = cfg.scene.r
    maps, scene = stress_maps(cfg, [d * r for d in dH_r])
    sec = pump_section(scene) if scene.kind == "pump" else square_section(scene, 1)
    act = np.zeros(scene.bodies.n, dtype=bool)
    act[scene.active_ids] = True
    dyn = scene.bodies.dynamic
    sec = sec[dyn[sec]]
    cols = {"body": np.concatenate([sec for _ in maps]),
            "dH_m": np.concatenate([np.full(sec.size, d) for d, _, _ in maps]),
            "x_m": np.concatenate([p[sec, 0] for _, _, p in maps]),
            "z_m": np.concatenate([p[sec, 2] for _, _, p in maps]),
            "active": np.concatenate([act[sec].astype(int) for _ in maps]),
            "sigma_zz_Pa": np.concatenate([s[sec] for _, s, _ in maps])}  # fmt: skip
    write_csv(out_dir / f"{fig}.csv", cols)
    vmax = max(float(np.nanmax(np.abs(s[sec]))) for _, s, _ in maps) / 1e3
    p = plt()
    fig_, axes = p.subplots(1, len(maps), figsize=(5 * len(maps), 6))
    axes = np.atleast_1d(axes)
    for ax, (d, s, pos) in zip(axes, maps):
        sc = plot_map(ax, pos[sec], s[sec], act[sec], r, vmax, f"dH = {d / r:.2f} r")
    fig_.colorbar(sc, ax=list(axes), label="sigma_zz (kPa, compression < 0)")
    fig_.suptitle(title, fontsize=9)
    fig_.savefig(out_dir / f"{fig}.png", dpi=110)
    p.close(fig_)
    rows = []
    for d, s, _ in maps:
        sa = s[scene.active_ids]
        fixed = sec[~act[sec]]
        fx = float(np.mean(s[fixed])) / 1e3 if fixed.size else float("nan")
        zs = maps[0][2][scene.active_ids, 2]
        lo_, hi_ = np.argmin(zs), np.argmax(zs)
        rows.append({"dH_r": d / r,
                     "active_mean_sigma_zz_kPa": float(np.mean(sa)) / 1e3,
                     "active_min_sigma_zz_kPa": float(np.min(sa)) / 1e3,
                     "fixed_section_mean_sigma_zz_kPa": fx,
                     "lowest_active_sigma_zz_kPa": float(sa[lo_]) / 1e3,
                     "highest_active_sigma_zz_kPa": float(sa[hi_]) / 1e3})  # fmt: skip
    return rows
