"""Package layout for setuptools (the metadata is in pyproject.toml).

The repository keeps ``configs/`` and ``docs/`` at its root; the wheel ships them inside the
package (``catomenv/configs/*.yaml``, ``catomenv/docs/speed-vs-error.json``) through a
package-dir mapping, so there is one copy of every file and ``pip install .`` runs the
README's quick start. See :mod:`catomenv.resources`.
"""

from setuptools import find_namespace_packages, setup

DATA_PACKAGES = {
    "catomenv.configs": "configs",
    "catomenv.configs.schedules": "configs/schedules",
    "catomenv.docs": "docs",
}

setup(
    packages=find_namespace_packages(
        include=["catomenv", "catomenv.*"], exclude=["*.__pycache__", "catomenv.configs*"]
    )
    + list(DATA_PACKAGES),
    package_dir=DATA_PACKAGES,
)
