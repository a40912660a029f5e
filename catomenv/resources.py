"""Where the shipped data files are: the paper scenes (``configs/``) and the fidelity table.

One copy of each file lives at the repository root (``configs/*.yaml``,
``docs/speed-vs-error.json``); a wheel ships them inside the package as
``catomenv/configs/`` and ``catomenv/docs/speed-vs-error.json`` (a package-dir mapping in
``setup.py``). The functions here find them in both layouts: inside the installed package
first, then next to the package in a source checkout (also what an editable install sees).
"""

from __future__ import annotations

from pathlib import Path

from .errors import ConfigError

_PACKAGE = Path(__file__).resolve().parent


def data_dir(name: str) -> Path:
    """Directory ``name`` (``"configs"`` or ``"docs"``) of the installed package or checkout."""
    for where in (_PACKAGE / name, _PACKAGE.parent / name):
        if where.is_dir():
            return where
    raise ConfigError(
        f"catomenv's {name!r} data directory is missing (looked in {str(_PACKAGE / name)!r} "
        f"and {str(_PACKAGE.parent / name)!r}); reinstall the package (pip install catomenv)"
    )


def configs_dir() -> Path:
    """The shipped ``configs/`` directory (one YAML per paper scene, plus the RL configs)."""
    return data_dir("configs")


def fidelity_table_path() -> Path:
    """The shipped speed-vs-error table (``docs/speed-vs-error.json``, ``catomenv bench
    accuracy``) that ``catomenv measure --tolerance`` reads."""
    return data_dir("docs") / "speed-vs-error.json"


def shipped_configs() -> list[str]:
    """Names (file stems) of the shipped scene and experiment configs, sorted."""
    return sorted(p.stem for p in configs_dir().glob("*.yaml"))


def resolve_config(path: str | Path) -> Path:
    """A config file path as given, or else the shipped config it names.

    ``configs/pump_nz10.yaml``, ``pump_nz10.yaml`` and ``pump_nz10`` all find the shipped
    file when no such file exists relative to the working directory (a wheel install has
    no ``configs/`` there). Anything else that does not exist is refused with the list of
    shipped names.
    """
    p = Path(path)
    if p.is_file():
        return p
    name = p.name if p.suffix in (".yaml", ".yml") else p.name + ".yaml"
    if p.parent.parts in ((), ("configs",)):
        shipped = configs_dir() / name
        if shipped.is_file():
            return shipped
    raise ConfigError(
        f"config file {str(p)!r} does not exist; the shipped configs are {shipped_configs()} "
        "(give one by name, e.g. configs/primitive_m1.yaml)"
    )


__all__ = ["configs_dir", "data_dir", "fidelity_table_path", "resolve_config", "shipped_configs"]
