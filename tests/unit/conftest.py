"""Fixtures shared by the unit tests."""

from __future__ import annotations

import pytest


@pytest.fixture(scope="module")
def world():
    """One default `World` per test module (a module may define its own instead)."""
    from services.world.core import World, WorldConfig

    w = World(WorldConfig())
    yield w
    w.close()
