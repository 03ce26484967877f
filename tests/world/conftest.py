"""Shared fixtures: a few generated houses, built once per test session."""

import pytest

from acejax.world.house import generate_house

SEEDS = tuple(range(50))


@pytest.fixture(scope="session")
def houses():
    return {s: generate_house(s) for s in SEEDS}


@pytest.fixture(scope="session")
def house(houses):
    return houses[3]
