import os

import pytest

os.environ.setdefault("LCM_DEFAULT_URL", "memq://")
os.environ.setdefault("TQBOT_FAST", "1")  # notebooks shorten themselves under test


@pytest.fixture(scope="session")
def scenario():
    from tqbot_drake.scenario import default_scenario
    return default_scenario()


# A small rough tile (12 × 12 blocks of 0.25 m, ±5 cm) keeps the tests' builds fast; the code
# is the same for the 48 × 48 tile.
SMALL_TILE = "terrain: {blocks_per_side: 12, tile_size: 3.0}"


@pytest.fixture(scope="module")
def small_scenario():
    from tqbot_drake.scenario import load_scenario
    return load_scenario(data=SMALL_TILE)
