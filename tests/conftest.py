"""Shared fixtures: small generated maps, so tests are fast and need no shipped files."""

import pytest

from terrain.generator import GeneratorParams, generate_map
from terrain.maps import TerrainMap

SMALL = GeneratorParams(rows=30, cols=30)


@pytest.fixture
def small_map() -> TerrainMap:
    """A 30 x 30 paper-style map (100 m cells, 0..200 m), seed 7."""
    return generate_map(7, SMALL, name="small")
