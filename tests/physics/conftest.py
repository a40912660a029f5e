import pytest

from catomenv.physics import MaterialTable


@pytest.fixture
def no_cohesion():
    return MaterialTable.from_pairs(1, {})
