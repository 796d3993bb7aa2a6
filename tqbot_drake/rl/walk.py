"""A trained policy walking in the simulated walking diagram: the composition of
`tqbot_drake.walking` (which takes any feedback system) and `tqbot_drake.rl.policy` (which
builds one from a policy file). Kept apart from `rl.policy`, which the robot's controller
process loads without the simulated station."""

from tqbot_drake.rl.policy import load_policy_metadata_task, load_policy_system, policy_command
from tqbot_drake.walking import run_walk


def walk_policy(scenario, path, duration: float = 20.0, command: float | None = None,
                allow_outside: bool = False, **kwargs):
    """`run_walk` with an exported policy in the loop (its task's gait; ``command``: see
    `policy_command`). ``kwargs`` go to `run_walk` (meshcat, spine_model, start_xy, ...)."""
    task = load_policy_metadata_task(path)
    command = policy_command(task, command, allow_outside)

    def feedback(s):
        return load_policy_system(path, s)
    return run_walk(scenario, duration=duration, schedule=task.gait_schedule(),
                    feedback=feedback, command=command, **kwargs)


__all__ = ["walk_policy"]
