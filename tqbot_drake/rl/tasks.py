"""The learning tasks (SPEC §5) and their configuration.

Two tasks, seven names:

* ``feedback-offset``, ``feedback-amplitude``, ``feedback-all`` (SPEC §5 b): the trot on rough
  ground; the policy outputs F^x (15), F^r (15) or all of F^x, F^r, F^v (45) of SPEC eq. 4.17
  for the 15 output oscillators, into the controller's ``feedback`` port;
* ``spine-walk``, ``spine-trot``, ``spine-pace``, ``spine-bound`` (SPEC §5 a): the gait's legs
  as in the library with the spine's own motion removed, on flat ground, with a commanded
  forward speed; the policy outputs F^x, F^r, F^v of the spine oscillators (roll, pitch, yaw:
  9), i.e. the spine's offsets, amplitudes and phases on top of the rhythmic legs.

The configuration (`load_config`) is ``default.yaml`` beside this file, optionally layered
with a user's YAML file; unknown keys are refused with their dotted name.
"""

import copy
import dataclasses
from pathlib import Path

import numpy as np
import yaml

from tqbot_drake.cpg import FEEDBACK_SIZE, NUM_OUTPUTS, Gait, load_gait
from tqbot_drake.errors import UserError

DEFAULT_CONFIG = Path(__file__).with_name("default.yaml")
FEEDBACK_VARIANTS = ("offset", "amplitude", "all")
SPINE_GAITS = ("walk", "trot", "pace", "bound")
TASK_NAMES = tuple(f"feedback-{v}" for v in FEEDBACK_VARIANTS) + tuple(
    f"spine-{g}" for g in SPINE_GAITS)
FAMILIES = ("offset", "amplitude", "phase")  # F^x, F^r, F^v: blocks of 15 in the feedback


class ConfigError(UserError):
    """A learning configuration, task name, policy file or command-line value that cannot be
    used (`tqbot` prints it as one ``tqbot: error:`` line and exits 2)."""


@dataclasses.dataclass(frozen=True)
class Task:
    """What one task name means for the environment."""

    name: str
    kind: str  # "feedback" or "spine"
    gait: str
    terrain: str  # "rough" or "flat"
    # (family, oscillator index 0..14) per action entry, in action order.
    action_targets: tuple
    command_range: tuple | None  # (low, high) [m/s] forward speed, spine task only

    @property
    def num_actions(self) -> int:
        return len(self.action_targets)

    @property
    def num_commands(self) -> int:
        return 0 if self.command_range is None else 1

    def feedback_map(self, config) -> np.ndarray:
        """M (45 × n_a): feedback = M · a, with the configuration's scale per family."""
        scales = config["env"]["spine_action_scale" if self.kind == "spine" else "action_scale"]
        M = np.zeros((FEEDBACK_SIZE, self.num_actions))
        for column, (family, oscillator) in enumerate(self.action_targets):
            M[NUM_OUTPUTS * FAMILIES.index(family) + oscillator, column] = scales[family]
        return M

    def gait_schedule(self):
        """[(0, Gait)]: the library gait, for the spine task without its spine motion."""
        gait = load_gait(self.gait)
        if self.kind == "spine":
            gait = without_spine_motion(gait)
        return [(0.0, gait)]


def without_spine_motion(gait: Gait) -> Gait:
    """The gait with zero spine (roll, pitch, yaw) amplitudes and offsets; legs unchanged."""
    still = copy.deepcopy(gait)
    still.name = f"{gait.name}_spine_still"
    for array in (still.amplitude_stance, still.amplitude_swing, still.offset):
        array[1:4] = 0.0
    return still


def make_task(name: str, config=None) -> Task:
    """The `Task` of a task name (see the module docstring)."""
    config = config or load_config()
    kind, _, variant = name.partition("-")
    if kind == "feedback" and variant in FEEDBACK_VARIANTS:
        families = FAMILIES if variant == "all" else (variant,)
        targets = tuple((family, k) for family in families for k in range(NUM_OUTPUTS))
        return Task(name, "feedback", "trot", "rough", targets, None)
    if kind == "spine" and variant in SPINE_GAITS:
        targets = tuple((family, k) for family in FAMILIES for k in range(3))
        low, high = (float(v) for v in config["env"]["commands"][variant])
        if not 0 <= low <= high:
            raise ConfigError(f"env.commands.{variant} = [{low}, {high}] must be 0 ≤ low ≤ high")
        return Task(name, "spine", variant, "flat", targets, (low, high))
    raise ConfigError(f"unknown task {name!r}; the tasks are {list(TASK_NAMES)}")


def _merge(base: dict, update: dict, path: str) -> dict:
    out = copy.deepcopy(base)
    for key, value in update.items():
        name = f"{path}.{key}" if path else str(key)
        if key not in base:
            raise ConfigError(f"{name} is not a learning configuration key "
                              f"(known here: {', '.join(map(str, base))})")
        if isinstance(base[key], dict) and not _is_open(name):
            if not isinstance(value, dict):
                raise ConfigError(f"{name} must be a mapping, got {value!r}")
            out[key] = _merge(base[key], value, name)
        else:
            out[key] = copy.deepcopy(value)
    return out


def _is_open(name: str) -> bool:
    """Mappings whose keys the user may replace whole (reward sets, network blocks)."""
    return name.startswith("env.rewards.") or name in ("ppo.obs_groups",)


def load_config(path: str | Path | None = None, data: str | None = None) -> dict:
    """The default configuration layered with a YAML file (or text); checked."""
    config = yaml.safe_load(DEFAULT_CONFIG.read_text())
    if path is not None or data is not None:
        try:
            text = Path(path).read_text() if path is not None else data
        except OSError as e:
            raise ConfigError(f"cannot read learning configuration {path}: {e}") from e
        try:
            update = yaml.safe_load(text) or {}
        except yaml.YAMLError as e:
            raise ConfigError(f"{path or 'configuration text'} is not valid YAML: {e}") from e
        if not isinstance(update, dict):
            raise ConfigError(f"{path or 'configuration text'} must hold a mapping")
        config = _merge(config, update, "")
    check_config(config)
    return config


def check_config(config: dict) -> None:
    """Refuses values the environment cannot use, naming the key."""
    from tqbot_drake.rl import rewards
    env = config["env"]
    for key in ("policy_rate_hz", "episode_s"):
        if not float(env[key]) > 0:
            raise ConfigError(f"env.{key} = {env[key]!r} must be positive")
    redraw = env["terrain_redraw_episodes"]
    if isinstance(redraw, bool) or not isinstance(redraw, int) or redraw < 1:
        raise ConfigError(f"env.terrain_redraw_episodes = {redraw!r} must be an integer ≥ 1")
    for key in ("start_range", "heading_range"):
        if not float(env[key]) >= 0:
            raise ConfigError(f"env.{key} = {env[key]!r} must not be negative")
    for block in ("action_scale", "spine_action_scale"):
        for family in FAMILIES:
            if not float(env[block][family]) > 0:
                raise ConfigError(f"env.{block}.{family} must be positive")
    for kind, terms in env["rewards"].items():
        for term, weight in terms.items():
            if term not in rewards.TERMS:
                raise ConfigError(f"env.rewards.{kind}.{term} is not a reward term "
                                  f"(known: {', '.join(rewards.TERMS)})")
            if isinstance(weight, bool) or not isinstance(weight, (int, float)):
                raise ConfigError(f"env.rewards.{kind}.{term} = {weight!r} must be a number")


__all__ = ["Task", "make_task", "load_config", "check_config", "without_spine_motion",
           "ConfigError", "TASK_NAMES", "FEEDBACK_VARIANTS", "SPINE_GAITS", "FAMILIES"]
