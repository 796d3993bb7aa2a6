"""Learning: gymnasium environments, the policy as a LeafSystem, PPO training (rsl-rl-lib).

Importing this package registers one gymnasium id per task, ``tqbot/<task>-v0`` (e.g.
``gymnasium.make("tqbot/feedback-offset-v0")``); keyword arguments go to `TqbotEnv`.
"""

import gymnasium as gym

from tqbot_drake.rl.tasks import TASK_NAMES


def env_id(task: str) -> str:
    """The gymnasium id of a task name."""
    return f"tqbot/{task}-v0"


for _task in TASK_NAMES:
    if env_id(_task) not in gym.registry:
        gym.register(id=env_id(_task), entry_point="tqbot_drake.rl.env:TqbotEnv",
                     kwargs={"task": _task})

__all__ = ["env_id", "TASK_NAMES"]
