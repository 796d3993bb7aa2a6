"""The learning tasks (SPEC §5) and their configuration.

Two tasks, seven names:

* ``feedback-offset``, ``feedback-amplitude``, ``feedback-all`` (SPEC §5 b): the trot on rough
  ground; the policy outputs F^x (15), F^r (15) or all of F^x, F^r, F^v (45) of SPEC eq. 4.17
  for the 15 output oscillators, into the controller's ``feedback`` port;
* ``feedback-swing``, ``feedback-full``: the same trot, acting in swing: the swing offsets and
  amplitudes F^x_sw, F^r_sw of the 12 leg oscillators (24; added in swing only, weighted by
  1 − λ, into the controller's ``swing_feedback`` port), alone or beside all 45 of
  ``feedback-all`` (69). The stall on the blocks is a swing-phase problem (the swing foot
  rises too little to clear the next block's face: `tqbot stall-analysis`), which an offset
  acting on stance and swing alike can only trade against the stance;
* ``spine-walk``, ``spine-trot``, ``spine-pace``, ``spine-bound`` (SPEC §5 a): the gait's legs
  as in the library with the spine's own motion removed, on flat ground, with a commanded
  forward speed; the policy outputs F^x, F^r, F^v of the spine oscillators (roll, pitch, yaw:
  9), i.e. the spine's offsets, amplitudes and phases on top of the rhythmic legs.

The configuration (`load_config`) is ``default.yaml`` beside this file, optionally layered
with a user's YAML file; unknown keys are refused with their dotted name.
"""

import copy
import dataclasses
import json
from pathlib import Path

import numpy as np
import yaml

from tqbot_drake.cpg import FEEDBACK_SIZE, NUM_OUTPUTS, SWING_FEEDBACK_SIZE, Gait, load_gait
from tqbot_drake.errors import UserError
from tqbot_drake.rl import rewards

DEFAULT_CONFIG = Path(__file__).with_name("default.yaml")
FEEDBACK_VARIANTS = ("offset", "amplitude", "all", "swing", "full")
SPINE_GAITS = ("walk", "trot", "pace", "bound")
TASK_NAMES = tuple(f"feedback-{v}" for v in FEEDBACK_VARIANTS) + tuple(
    f"spine-{g}" for g in SPINE_GAITS)
FAMILIES = ("offset", "amplitude", "phase")  # F^x, F^r, F^v: blocks of 15 in the feedback
SWING_FAMILIES = ("swing_offset", "swing_amplitude")  # F^x_sw, F^r_sw: the swing feedback
ALL_FAMILIES = FAMILIES + SWING_FAMILIES
#: A task's feedback space: the 45 of the ``feedback`` port, then the 30 of ``swing_feedback``.
FEEDBACK_SPACE = FEEDBACK_SIZE + SWING_FEEDBACK_SIZE
LEG_OUTPUTS = tuple(range(3, NUM_OUTPUTS))  # output oscillators 3..14: shoulders, hips, knees
#: Extra observations a configuration may give the actor (``env.observation_extras``).
OBSERVATION_EXTRAS = ("stance_weight", "foot_contact")


def full_feedback(values) -> np.ndarray:
    """A 45- or 75-entry feedback vector as the 75 of a task's feedback space (no swing part:
    zeros)."""
    values = np.asarray(values, dtype=float)
    if values.size == FEEDBACK_SPACE:
        return values.copy()
    out = np.zeros(FEEDBACK_SPACE)
    out[:FEEDBACK_SIZE] = values
    return out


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
    # What the actor observes beyond the base observation (env.observation_extras).
    observation_extras: tuple = ()
    # The gait's flat-top sharpness (env.flat_top) as sorted (joint type, k or ((leg, k), ...)).
    flat_top: tuple = ()

    @property
    def num_actions(self) -> int:
        return len(self.action_targets)

    @property
    def num_commands(self) -> int:
        return 0 if self.command_range is None else 1

    def prior_action(self, config) -> np.ndarray:
        """(n_a,) the prior in action units: its entries for this task's targets over their
        scales (zeros without a prior). A prior beyond the action space [-1, 1] is refused, and
        so is one with entries outside the task's actions unless ``env.prior_outside`` is
        ``hold`` (then they are `held_feedback`, applied as they are)."""
        prior = config["env"].get("prior_feedback")
        if prior is None:
            return np.zeros(self.num_actions)
        action, held = self._split_prior(config, full_feedback(prior))
        lost = np.flatnonzero(held)
        if lost.size and config["env"].get("prior_outside", "refuse") != "hold":
            names = [f"{ALL_FAMILIES[k // NUM_OUTPUTS]}[{k % NUM_OUTPUTS}]" for k in lost]
            raise ConfigError(f"env.prior {config['env'].get('prior')!r} sets feedback the "
                              f"{self.name} task does not act on ({', '.join(names)}): use a "
                              f"task whose actions include them (feedback-all), or hold them "
                              f"constant under the learned part (env.prior_outside: hold)")
        if np.any(np.abs(action) > 1.0 + 1e-9):
            raise ConfigError(f"env.prior {config['env'].get('prior')!r} needs actions "
                              f"{action.round(3).tolist()} beyond the action space [-1, 1] at "
                              f"the configured scales")
        return action

    def held_feedback(self, config) -> np.ndarray:
        """(75,) [rad] the prior's entries outside the task's actions, held constant (only with
        ``env.prior_outside: hold``; zeros otherwise and without a prior). The feedback is
        ``feedback_map · action + held_feedback``, in the task's feedback space (`FEEDBACK_SPACE`:
        the 45 of the controller's ``feedback``, then the 30 of its ``swing_feedback``)."""
        prior = config["env"].get("prior_feedback")
        if prior is None or config["env"].get("prior_outside", "refuse") != "hold":
            return np.zeros(FEEDBACK_SPACE)
        return self._split_prior(config, full_feedback(prior))[1]

    def _split_prior(self, config, prior):
        M = self.feedback_map(config)
        action = np.linalg.pinv(M) @ prior
        held = prior - M @ action
        held[np.abs(held) <= 1e-9] = 0.0
        return action, held

    def feedback_map(self, config) -> np.ndarray:
        """M (75 × n_a): feedback = M · a in the task's feedback space (`FEEDBACK_SPACE`), with
        the configuration's scale per family."""
        scales = config["env"]["spine_action_scale" if self.kind == "spine" else "action_scale"]
        M = np.zeros((FEEDBACK_SPACE, self.num_actions))
        for column, (family, oscillator) in enumerate(self.action_targets):
            M[NUM_OUTPUTS * ALL_FAMILIES.index(family) + oscillator, column] = scales[family]
        return M

    @property
    def acts_in_swing(self) -> bool:
        return any(family in SWING_FAMILIES for family, _ in self.action_targets)

    def gait_schedule(self):
        """[(0, Gait)]: the library gait, for the spine task without its spine motion, with
        the configuration's flat-topped waveforms (``env.flat_top``) if any."""
        gait = load_gait(self.gait)
        if self.flat_top:
            gait = gait.with_flat_top(flat_top_mapping(self.flat_top))
        if self.kind == "spine":
            gait = without_spine_motion(gait)
        return [(0.0, gait)]


def flat_top_key(mapping) -> tuple:
    """``env.flat_top`` ({joint: k or {leg: k}}) as a hashable, sorted tuple (`Task.flat_top`)."""
    return tuple(sorted((joint, tuple(sorted(value.items())) if isinstance(value, dict)
                         else value) for joint, value in (mapping or {}).items()))


def flat_top_mapping(key: tuple) -> dict:
    """The inverse of `flat_top_key`."""
    return {joint: dict(value) if isinstance(value, tuple) else value for joint, value in key}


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
    extras = tuple(config["env"].get("observation_extras") or ())
    flat_top = flat_top_key(config["env"].get("flat_top"))
    if kind == "feedback" and variant in FEEDBACK_VARIANTS:
        families = (FAMILIES if variant in ("all", "full") else
                    () if variant == "swing" else (variant,))
        targets = tuple((family, k) for family in families for k in range(NUM_OUTPUTS))
        if variant in ("swing", "full"):
            targets += tuple((family, k) for family in SWING_FAMILIES for k in LEG_OUTPUTS)
        return Task(name, "feedback", "trot", "rough", targets, None, extras, flat_top)
    if kind == "spine" and variant in SPINE_GAITS:
        targets = tuple((family, k) for family in FAMILIES for k in range(3))
        low, high = (float(v) for v in config["env"]["commands"][variant])
        if not 0 <= low <= high:
            raise ConfigError(f"env.commands.{variant} = [{low}, {high}] must be 0 ≤ low ≤ high")
        return Task(name, "spine", variant, "flat", targets, (low, high), extras, flat_top)
    raise ConfigError(f"unknown task {name!r}; the tasks are {list(TASK_NAMES)}")


def _merge(base: dict, update: dict, path: str) -> dict:
    out = copy.deepcopy(base)
    for key, value in update.items():
        name = f"{path}.{key}" if path else str(key)
        if key not in base:
            raise ConfigError(f"{name} is not a learning configuration key "
                              f"(known here: {', '.join(map(str, base))})")
        if _is_reward_set(name):
            if not isinstance(value, dict):
                raise ConfigError(f"{name} must map reward terms to weights, got {value!r}")
            out[key] = {**base[key], **copy.deepcopy(value)}  # term by term (check_config)
        elif isinstance(base[key], dict) and not _is_open(name):
            if not isinstance(value, dict):
                raise ConfigError(f"{name} must be a mapping, got {value!r}")
            out[key] = _merge(base[key], value, name)
        else:
            out[key] = copy.deepcopy(value)
    return out


def _is_open(name: str) -> bool:
    """Mappings whose keys the user may replace whole (network blocks, flat tops)."""
    return name in ("ppo.obs_groups", "env.flat_top")


def _is_reward_set(name: str) -> bool:
    """``env.rewards.KIND``: a task kind's reward weights, layered term by term over the
    default's (a term is dropped with weight 0). Until 2026-12-24 a set given in a file replaced
    the default's whole: a configuration raising the fall cost alone (``termination: -150``)
    trained on the fall cost alone, without the forward reward (the three fine-tunes of
    ``feedback_full``, policies/README.md)."""
    return name.startswith("env.rewards.") and name.count(".") == 2


def upgrade_config(config: dict) -> dict:
    """A configuration saved by an earlier version (a shipped policy's), completed with the
    keys added since at their defaults (prior none, no curriculum, the ES block)."""
    default = default_config()
    config = copy.deepcopy(config)
    for key in ("prior", "prior_feedback", "prior_outside", "curriculum",
                "observation_extras", "flat_top"):
        config["env"].setdefault(key, default["env"][key])
    for family in SWING_FAMILIES:  # scales of the families added since
        config["env"]["action_scale"].setdefault(family, default["env"]["action_scale"][family])
    config.setdefault("es", default["es"])
    return config


def load_config(path: str | Path | None = None, data: str | None = None) -> dict:
    """The default configuration layered with a YAML file (or text); checked, with its prior
    resolved (``env.prior_feedback``)."""
    config = default_config()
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
    resolve_prior(config)
    check_config(config)
    return config


def default_config() -> dict:
    """``default.yaml`` as a dict (a fresh copy)."""
    return yaml.safe_load(DEFAULT_CONFIG.read_text())


# -- priors -----------------------------------------------------------------------------------

PRIORS_DIR = Path(__file__).with_name("priors")


def prior_path(name: str) -> Path:
    """The file of a stored prior: a name in ``tqbot_drake/rl/priors`` or a path."""
    path = Path(name)
    if path.suffix == ".json" or path.exists():
        return path
    return PRIORS_DIR / f"{name}.json"


def load_prior(name: str) -> dict:
    """A stored prior: ``{"feedback_rad": [45], "source": {...}, ...}``, checked."""
    path = prior_path(name)
    if not path.is_file():
        known = sorted(p.stem for p in PRIORS_DIR.glob("*.json"))
        raise ConfigError(f"env.prior = {name!r}: no prior file {path} (stored priors: "
                          f"{', '.join(known) or 'none'})")
    try:
        prior = json.loads(path.read_text())
    except ValueError as e:
        raise ConfigError(f"env.prior = {name!r}: {path} is not valid JSON: {e}") from e
    _check_feedback_vector(prior.get("feedback_rad") if isinstance(prior, dict) else None,
                           f"env.prior = {name!r} ({path}): feedback_rad")
    return prior


def _check_feedback_vector(values, name: str) -> None:
    if (not isinstance(values, list) or len(values) not in (FEEDBACK_SIZE, FEEDBACK_SPACE)
            or not all(_is_number(v) and np.isfinite(v) for v in values)):
        raise ConfigError(f"{name} must list {FEEDBACK_SIZE} finite numbers (F^x, F^r, F^v "
                          f"of the 15 output oscillators) [rad], or {FEEDBACK_SPACE} (then "
                          f"F^x_sw, F^r_sw too), got {values!r}")


def resolve_prior(config: dict) -> dict:
    """Fills ``env.prior_feedback`` from ``env.prior`` (in place; returns the config). A
    configuration that already carries the numbers (a run's config.yaml) keeps them."""
    env = config["env"]
    name = env.get("prior", "none")
    if not isinstance(name, str):
        raise ConfigError(f"env.prior must be `none`, a stored prior's name or a path, got "
                          f"{name!r}")
    if name == "none":
        if env.get("prior_feedback") is not None:
            raise ConfigError("env.prior_feedback is set but env.prior is none: give the prior "
                              "by name (env.prior), not as numbers")
        return config
    if env.get("prior_feedback") is None:
        env["prior_feedback"] = [float(v) for v in load_prior(name)["feedback_rad"]]
    return config


# -- validation -------------------------------------------------------------------------------

def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _check_types(default, value, name: str) -> None:
    """``value`` has the type of the default configuration's entry (numbers for numbers,
    lists for lists, ...); mappings recursively."""
    if isinstance(default, dict):
        if not isinstance(value, dict):
            raise ConfigError(f"{name} must be a mapping, got {value!r}")
        for key, sub in value.items():
            if key in default:
                _check_types(default[key], sub, f"{name}.{key}")
    elif isinstance(default, bool):
        if not isinstance(value, bool):
            raise ConfigError(f"{name} must be true or false, got {value!r}")
    elif isinstance(default, int):
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{name} must be an integer, got {value!r}")
    elif isinstance(default, float):
        if not _is_number(value) or not np.isfinite(value):
            raise ConfigError(f"{name} must be a finite number, got {value!r}")
    elif isinstance(default, str):
        if not isinstance(value, str):
            raise ConfigError(f"{name} must be a string, got {value!r}")
    elif isinstance(default, list):
        if not isinstance(value, list):
            raise ConfigError(f"{name} must be a list, got {value!r}")
        if default and _is_number(default[0]):
            if not all(_is_number(v) and np.isfinite(v) for v in value):
                raise ConfigError(f"{name} must list finite numbers, got {value!r}")
        elif default and isinstance(default[0], str):
            if not all(isinstance(v, str) for v in value):
                raise ConfigError(f"{name} must list names, got {value!r}")


# (dotted name, rule): "positive" > 0, "nonnegative" >= 0, "count" integer >= 1, "unit" in
# [0, 1]; a tuple is the allowed values.
_RANGES = {
    "env.policy_rate_hz": "positive", "env.episode_s": "positive",
    "env.start_range": "nonnegative", "env.heading_range": "nonnegative",
    "env.terrain_redraw_episodes": "count", "env.tracking_sigma_sq": "positive",
    "env.feet_air_time_target": "nonnegative",
    "env.curriculum.levels": "count", "env.curriculum.start_level": "nonnegative",
    "env.curriculum.promote_forward_m": "nonnegative",
    "es.population": "count", "es.sigma0": "positive", "es.episodes_per_candidate": "count",
    "es.episode_s": "positive", "es.fall_penalty_m": "nonnegative",
    "ppo.num_steps_per_env": "count", "ppo.save_interval": "count",
    "ppo.actor.activation": ("elu", "relu", "tanh", "selu", "lrelu", "sigmoid"),
    "ppo.critic.activation": ("elu", "relu", "tanh", "selu", "lrelu", "sigmoid"),
    "ppo.actor.distribution_cfg.init_std": "positive",
    "ppo.algorithm.num_learning_epochs": "count", "ppo.algorithm.num_mini_batches": "count",
    "ppo.algorithm.clip_param": "positive", "ppo.algorithm.gamma": "unit",
    "ppo.algorithm.lam": "unit", "ppo.algorithm.value_loss_coef": "nonnegative",
    "ppo.algorithm.entropy_coef": "nonnegative", "ppo.algorithm.learning_rate": "positive",
    "ppo.algorithm.max_grad_norm": "positive", "ppo.algorithm.desired_kl": "positive",
    "ppo.algorithm.schedule": ("fixed", "adaptive"),
}
FEATURE_GROUPS = ("joint_positions", "joint_velocities", "attitude", "angular_velocity",
                  "hip_phase", "gait_phase", "command", "stance_weight", "foot_contact")
FITNESS = ("forward", "tracking", "reward")


def _lookup(config: dict, dotted: str):
    value = config
    for key in dotted.split("."):
        if not isinstance(value, dict) or key not in value:
            return None
        value = value[key]
    return value


def _check_range(name: str, value, rule) -> None:
    if isinstance(rule, tuple):
        if value not in rule:
            raise ConfigError(f"{name} = {value!r} must be one of {', '.join(rule)}")
        return
    ok = dict(positive=lambda v: v > 0, nonnegative=lambda v: v >= 0,
              count=lambda v: v >= 1, unit=lambda v: 0 <= v <= 1)[rule](value)
    if not ok:
        words = dict(positive="be positive", nonnegative="not be negative",
                     count="be at least 1", unit="be between 0 and 1")[rule]
        raise ConfigError(f"{name} = {value!r} must {words}")


def check_config(config: dict) -> None:
    """Refuses what the learners cannot use, naming the dotted key: unknown keys, wrong types
    (against ``default.yaml``), values out of range, unknown reward terms, feature groups or
    fitness names, a command range that is not 0 ≤ low ≤ high."""
    default = default_config()
    if not isinstance(config, dict):
        raise ConfigError(f"a learning configuration is a mapping, got {config!r}")
    for key in config:
        if key not in default:
            raise ConfigError(f"{key} is not a learning configuration key "
                              f"(known here: {', '.join(default)})")
    for key in default:
        if key not in config and key != "es":  # configurations saved before the ES learner
            raise ConfigError(f"the learning configuration has no {key} block")
    for key, block in config.items():
        _check_types(default[key], block, key)
    for name, rule in _RANGES.items():
        value = _lookup(config, name)
        if value is not None:
            _check_range(name, value, rule)
    env = config["env"]
    for block, families in (("action_scale", ALL_FAMILIES), ("spine_action_scale", FAMILIES)):
        for family in families:
            if family not in env[block]:
                raise ConfigError(f"env.{block} has no {family} scale")
            _check_range(f"env.{block}.{family}", env[block][family], "positive")
    if env.get("flat_top"):
        try:
            load_gait("trot").with_flat_top(env["flat_top"], "env.flat_top")
        except UserError as e:
            raise ConfigError(f"env.flat_top = {env['flat_top']!r}: {e}") from e
    for extra in env.get("observation_extras", []):
        if extra not in OBSERVATION_EXTRAS:
            raise ConfigError(f"env.observation_extras: {extra!r} is not an observation "
                              f"(known: {', '.join(OBSERVATION_EXTRAS)})")
    std_range = config["ppo"]["actor"].get("distribution_cfg", {}).get("std_range")
    if std_range is not None and (not isinstance(std_range, list) or len(std_range) != 2
                                  or not all(_is_number(v) for v in std_range)
                                  or not 0 < std_range[0] <= std_range[1]):
        raise ConfigError(f"ppo.actor.distribution_cfg.std_range = {std_range!r} must be "
                          "[low, high] with 0 < low ≤ high")
    for gait, value in env["commands"].items():
        if (not isinstance(value, list) or len(value) != 2
                or not all(_is_number(v) for v in value) or not 0 <= value[0] <= value[1]):
            raise ConfigError(f"env.commands.{gait} = {value!r} must be [low, high] [m/s] "
                              "with 0 ≤ low ≤ high")
    for kind, terms in env["rewards"].items():
        if not isinstance(terms, dict):
            raise ConfigError(f"env.rewards.{kind} must map reward terms to weights")
        for term, weight in terms.items():
            if term not in rewards.TERMS:
                raise ConfigError(f"env.rewards.{kind}.{term} is not a reward term "
                                  f"(known: {', '.join(rewards.TERMS)})")
            if not _is_number(weight) or not np.isfinite(weight):
                raise ConfigError(f"env.rewards.{kind}.{term} = {weight!r} must be a number")
    if env.get("prior_feedback") is not None:
        _check_feedback_vector(env["prior_feedback"], "env.prior_feedback")
    if env.get("prior_outside", "refuse") not in ("refuse", "hold"):
        raise ConfigError(f"env.prior_outside must be refuse or hold, got "
                          f"{env['prior_outside']!r}")
    curriculum = env.get("curriculum")
    if curriculum and curriculum["start_level"] > curriculum["levels"]:
        raise ConfigError(f"env.curriculum.start_level = {curriculum['start_level']} must not "
                          f"exceed env.curriculum.levels = {curriculum['levels']}")
    es = config.get("es")
    if es is not None:
        for kind in ("feedback", "spine"):
            for group in es["inputs"].get(kind, []):
                if group not in FEATURE_GROUPS:
                    raise ConfigError(f"es.inputs.{kind}: {group!r} is not a feature group "
                                      f"(known: {', '.join(FEATURE_GROUPS)})")
            if es["fitness"].get(kind) not in FITNESS:
                raise ConfigError(f"es.fitness.{kind} = {es['fitness'].get(kind)!r} must be "
                                  f"one of {', '.join(FITNESS)}")
        if es["population"] < 2:
            raise ConfigError(f"es.population = {es['population']} must be at least 2")


RUN_CHECKPOINTS = ("model_latest.pt", "es_state.pkl")  # what makes a folder a training run


def run_configuration(task: str, out: Path, config: dict | None, config_path, resume: bool,
                      checkpoint: str) -> tuple[dict, dict | None]:
    """(configuration, the saved run or None) of a training run in ``out``.

    With ``resume`` the run's saved ``config.yaml`` (its configuration, seed, scenario, env
    count) is returned and a ``--config`` is refused, as is another task's run or a folder
    without ``checkpoint``. Without it a folder already holding a run is refused, and the
    configuration is ``config`` (a dict, e.g. a run's, completed and checked) or
    ``config_path`` layered over the defaults."""
    out = Path(out)
    if resume:
        if not (out / checkpoint).exists():
            raise FileNotFoundError(f"--resume: no {checkpoint} in {out}")
        if config is not None or config_path is not None:
            raise ConfigError("--resume continues with the run's saved config.yaml; "
                              "do not pass --config")
        run = yaml.safe_load((out / "config.yaml").read_text())
        if run["task"] != task:
            raise ConfigError(f"--resume: {out} trains {run['task']}, not {task}")
        config = upgrade_config(run["config"])
        check_config(config)
        return config, run
    if any((out / name).exists() for name in RUN_CHECKPOINTS):
        raise FileExistsError(f"{out} already holds a training run; use --resume or another "
                              "--out")
    if config is not None:
        config = resolve_prior(upgrade_config(config))
        check_config(config)
        return config, None
    return load_config(config_path), None


__all__ = ["Task", "make_task", "run_configuration", "RUN_CHECKPOINTS", "load_config",
           "check_config", "without_spine_motion",
           "default_config", "resolve_prior", "load_prior", "prior_path", "upgrade_config",
           "PRIORS_DIR", "FEATURE_GROUPS", "FITNESS",
           "ConfigError", "TASK_NAMES", "FEEDBACK_VARIANTS", "SPINE_GAITS", "FAMILIES",
           "SWING_FAMILIES", "ALL_FAMILIES", "FEEDBACK_SPACE", "LEG_OUTPUTS", "full_feedback",
           "OBSERVATION_EXTRAS"]
