"""Every YAML file shipped in configs/ loads as what it is, so a typo in one is found here and
not an hour into a training run: scenario layers through `load_scenario`, learning
configurations through `load_config` (the defaults layered with the file, checked, the prior
resolved), the feedback probe's candidate sets through `load_candidates`."""

from pathlib import Path

import pytest
import yaml

from tqbot_drake.experiments.feedback_probe import load_candidates
from tqbot_drake.rl.tasks import default_config, load_config
from tqbot_drake.scenario import load_scenario

CONFIGS = sorted((Path(__file__).resolve().parents[1] / "configs").glob("*.yaml"))
CANDIDATES = {"flat_top_candidates.yaml", "swing_lift_candidates.yaml",
              "swing_lift_candidates_2.yaml"}


def _kind(path: Path) -> str:
    if path.name in CANDIDATES:
        return "candidates"
    keys = set(yaml.safe_load(path.read_text()) or {})
    return "learning" if keys and keys <= set(default_config()) else "scenario"


def test_the_configs_folder_is_found():
    assert len(CONFIGS) >= 20


@pytest.mark.parametrize("path", CONFIGS, ids=[p.name for p in CONFIGS])
def test_every_shipped_config_loads(path):
    kind = _kind(path)
    if kind == "candidates":
        assert load_candidates(path)
    elif kind == "learning":
        config = load_config(path)
        if "prior" in (yaml.safe_load(path.read_text()).get("env") or {}):
            assert config["env"]["prior_feedback"] is not None  # the prior was resolved
    else:
        load_scenario(path)


def test_the_mujoco_swing_reflex_config_is_what_its_comments_say():
    """configs/feedback_swing_es_mujoco.yaml: 4 foot contacts x 24 swing actions + 24 = 120
    parameters, on the trot_rough_all prior (held), on the full blocks (no curriculum)."""
    config = load_config(CONFIGS[0].parent / "feedback_swing_es_mujoco.yaml")
    assert config["env"]["prior"] == "trot_rough_all"
    assert config["env"]["prior_outside"] == "hold"
    assert not config["env"]["curriculum"]["enabled"]
    assert config["es"]["inputs"]["feedback"] == ["foot_contact"]
    assert config["es"]["population"] == 16 and config["es"]["episodes_per_candidate"] == 16
