"""Learning: gymnasium environments, the policy as a LeafSystem, PPO training (rsl-rl-lib).

Needs the learning extras (``pip install "tqbot-drake[rl]"``) for everything but the task names
and the configuration (`tqbot_drake.rl.tasks`), which the command line reads without them.
With gymnasium installed, importing this package registers one gymnasium id per task,
``tqbot/<task>-v0`` (e.g. ``gymnasium.make("tqbot/feedback-offset-v0")``); keyword arguments go
to `TqbotEnv`.
"""

from tqbot_drake.rl.tasks import TASK_NAMES

INSTALL_HINT = 'the learning extras are not installed: pip install "tqbot-drake[rl]"'


def env_id(task: str) -> str:
    """The gymnasium id of a task name."""
    return f"tqbot/{task}-v0"


try:
    import gymnasium as gym
except ImportError:  # a base install: `tqbot walk` and friends work without the extras
    gym = None
else:
    for _task in TASK_NAMES:
        if env_id(_task) not in gym.registry:
            gym.register(id=env_id(_task), entry_point="tqbot_drake.rl.env:TqbotEnv",
                         kwargs={"task": _task})

__all__ = ["env_id", "TASK_NAMES", "INSTALL_HINT"]
