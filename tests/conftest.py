"""Fixtures shared across test folders."""

import pytest


@pytest.fixture(scope="module")
def ray_local():
    """One local Ray session (2 CPUs) per test module; ray.init costs 4-11 s here."""
    ray = pytest.importorskip(
        "ray", reason="Ray is not installed (pip install 'catomenv[ray]' or '[rllib]')"
    )
    if ray.is_initialized():
        ray.shutdown()
    # address="local": a new Ray of our own even if a cluster runs on this machine
    ray.init(address="local", num_cpus=2, include_dashboard=False, logging_level="warning",
             log_to_driver=False)  # fmt: skip
    yield ray
    ray.shutdown()
