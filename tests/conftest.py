import os

import pytest

os.environ.setdefault("LCM_DEFAULT_URL", "memq://")
os.environ.setdefault("TQBOT_FAST", "1")  # notebooks shorten themselves under test


@pytest.fixture(scope="session")
def scenario():
    from tqbot_drake.scenario import default_scenario
    return default_scenario()
