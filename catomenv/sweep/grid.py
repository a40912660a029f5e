"""Parameter grids over a validated config, and the hash that names each run.

``--grid module.mu=0.1,0.2,0.3 --grid module.E=50e6,100e6`` is a mapping from a dotted
config key (the keys of ``Config.with_overrides``, plus ``fidelity``) to its values; the
runs are the Cartesian product in the order the keys are given (the last key varies
fastest). Every run's config is built and validated by the driver before anything runs,
so a bad value is refused with its name and the grid point before any compute is spent.
"""

from __future__ import annotations

import hashlib
import itertools
import json
from dataclasses import dataclass
from typing import Any

from ..errors import ConfigError


def parse_grid(items: list[str]) -> dict[str, list]:
    """``["module.mu=0.1,0.2", "scene.window=single,double"]`` -> ``{key: [values]}``.

    Values are read as YAML scalars (``0.1``, ``double``, ``true``; ``1e8`` as a number,
    which YAML 1.1 would leave a string); keys must be
    distinct and each needs at least one value.
    """
    import yaml

    grid: dict[str, list] = {}
    for it in items:
        if "=" not in it:
            raise ConfigError(f"--grid expects SECTION.KEY=V1,V2,..., got {it!r}")
        key, vals = (s.strip() for s in it.split("=", 1))
        if not key:
            raise ConfigError(f"--grid {it!r} has no key")
        if key in grid:
            raise ConfigError(f"--grid key {key!r} is given twice; give all its values once")
        values = [v.strip() for v in vals.split(",")]
        if not vals.strip() or any(v == "" for v in values):
            raise ConfigError(f"--grid {key} needs a comma-separated list of values, got {vals!r}")
        grid[key] = [_scalar(yaml.safe_load(v)) for v in values]
    return grid


def _scalar(v):
    """YAML 1.1 reads ``1e8`` as a string; a grid value that reads as a number is one."""
    if isinstance(v, str):
        try:
            return float(v)
        except ValueError:
            return v
    return v


def config_hash(cfg) -> str:
    """SHA-256 (first 16 hex digits) of the config's canonical JSON: the name of a run.

    Two configs with the same hash are the same measurement (``--resume`` relies on it).
    """
    text = json.dumps(cfg.to_dict(), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def config_value(cfg, key: str) -> Any:
    """The validated value of a dotted key in ``cfg`` (e.g. ``scene.window`` -> "double")."""
    if key == "fidelity":
        return cfg.fidelity
    section, name = key.split(".", 1)
    return getattr(getattr(cfg, section), name)


@dataclass(frozen=True)
class Run:
    """One grid point: its index in grid order, the grid values, the config and its hash."""

    index: int
    values: dict
    cfg: Any
    hash: str


def expand(base, grid: dict[str, list]) -> list[Run]:
    """Every grid point of ``base`` as a validated :class:`Run` (refuses duplicates)."""
    keys = list(grid)
    runs: list[Run] = []
    seen: dict[str, int] = {}
    for i, combo in enumerate(itertools.product(*(grid[k] for k in keys))):
        over = dict(zip(keys, combo))
        try:
            cfg = base.with_overrides(over)
        except ConfigError as exc:
            raise ConfigError(f"grid point {over}: {exc}") from None
        h = config_hash(cfg)
        if h in seen:
            raise ConfigError(
                f"grid points {seen[h]} and {i} ({over}) are the same config; "
                "remove the repeated value"
            )
        seen[h] = i
        runs.append(Run(i, {k: config_value(cfg, k) for k in keys}, cfg, h))
    return runs


__all__ = ["Run", "config_hash", "config_value", "expand", "parse_grid"]
