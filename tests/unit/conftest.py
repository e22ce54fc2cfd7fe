"""Fixtures shared by the unit tests."""

import pytest

from fsw.cobot.params import ALL
from fsw.core.params import ParamStore
from sim_bridge.params import ALL as SIM_ALL


@pytest.fixture
def params():
    """A Cobot's flight-software parameters at their defaults."""
    return ParamStore(ALL)


@pytest.fixture
def sim_params():
    """The simulator's SIM_* parameters at their defaults."""
    return ParamStore(SIM_ALL)
