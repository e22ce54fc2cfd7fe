"""Fixtures shared by the unit tests."""

import pytest

from fsw.cobot.params import ALL
from fsw.core.params import ParamStore


@pytest.fixture
def params():
    """A Cobot's flight-software parameters at their defaults."""
    return ParamStore(ALL)
