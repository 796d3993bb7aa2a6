"""The policy as a Drake LeafSystem, and the observation it sees.

`PolicySystem` is the one place an observation is assembled and an action becomes the
controller's 45-entry ``feedback`` (SPEC eq. 4.17). It runs a periodic discrete update at the
policy rate (50 Hz): the update reads the inputs, builds the actor observation from them and
the previous action (its own state), gets the new action — from the torch actor it carries, or,
while training, from its ``action`` input port, which the environment fixes — and stores the
action and its feedback as discrete state. ``feedback`` and ``action`` are state outputs: no
direct feedthrough, so the deployed diagram and the training env apply an action at the same
instant (one policy period after the observation it answers).

`FeedbackPolicy` and `SpinePolicy` load a checkpoint written by `tqbot train` and run the actor
there with one torch thread and no autograd. `load_policy_system(path)` picks the right one.

Actor observation (what TQbot measures, in this order): the 16 motors' positions relative to the
standing pose and their velocities (``tqbot.measured_joint_state``), the IMU's roll and pitch
and its angular rate, cos and sin of the 4 hip oscillators' phases (the controller's own
state), the previous action, and the commanded forward speed (spine task).
"""

from pathlib import Path

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from tqbot_drake.actuators import MEASURED_JOINT_STATE_SIZE
from tqbot_drake.controller import roll_pitch_yaw
from tqbot_drake.cpg import FEEDBACK_SIZE, NUM_OSCILLATORS
from tqbot_drake.model import NUM_ACTUATORS
from tqbot_drake.rl.tasks import ConfigError

HIP_OSCILLATORS = np.arange(8, 12)  # SPEC §4.1: 8-11 are the hips, LF, LR, RF, RR


def actor_observation_size(task) -> int:
    return 2 * NUM_ACTUATORS + 2 + 3 + 2 * len(HIP_OSCILLATORS) + task.num_actions + \
        task.num_commands


def actor_observation(measured, attitude, angular_velocity, phases, previous_action, command,
                      q_reference) -> np.ndarray:
    """The actor's observation (module docstring) from the robot's measurements."""
    rpy = roll_pitch_yaw(attitude)
    hips = np.asarray(phases)[HIP_OSCILLATORS]
    return np.concatenate([
        measured[:NUM_ACTUATORS] - q_reference, measured[NUM_ACTUATORS:2 * NUM_ACTUATORS],
        rpy[:2], angular_velocity, np.cos(hips), np.sin(hips), previous_action, command])


def check_action(action, size: int) -> np.ndarray:
    """The action as a float array, or ValueError naming what is wrong (size, NaN, inf)."""
    action = np.asarray(action, dtype=float).reshape(-1)
    if action.size != size:
        raise ValueError(f"policy action has {action.size} entries, the task takes {size}")
    if not np.all(np.isfinite(action)):
        raise ValueError(f"policy action is not finite at entries "
                         f"{np.nonzero(~np.isfinite(action))[0].tolist()}")
    return action


class PolicySystem(LeafSystem):
    """Observation → action → feedback at the policy rate (module docstring).

    .. pydrake_system::

        name: PolicySystem
        input_ports:
        - measured_joint_state
        - imu.attitude
        - imu.angular_velocity
        - phases
        - command (spine task)
        - action (training only)
        output_ports:
        - feedback
        - action
        - observation

    Actions are clipped to the action space [-1, 1] (the documented bound of every task) before
    they are stored; a non-finite action raises.
    """

    def __init__(self, task, config, q_reference, actor=None):
        super().__init__()
        self.task = task
        self._map = task.feedback_map(config)
        self._q_reference = np.asarray(q_reference, dtype=float).copy()
        self._actor = actor
        n_a = task.num_actions
        self._measured = self.DeclareVectorInputPort("measured_joint_state",
                                                     MEASURED_JOINT_STATE_SIZE)
        self._attitude = self.DeclareVectorInputPort("imu.attitude", 4)
        self._rate = self.DeclareVectorInputPort("imu.angular_velocity", 3)
        self._phases = self.DeclareVectorInputPort("phases", NUM_OSCILLATORS)
        self._command = (self.DeclareVectorInputPort("command", task.num_commands)
                         if task.num_commands else None)
        self._action_in = self.DeclareVectorInputPort("action", n_a) if actor is None else None
        self._action_state = self.DeclareDiscreteState(n_a)
        self._feedback_state = self.DeclareDiscreteState(FEEDBACK_SIZE)
        self.DeclarePeriodicDiscreteUpdateEvent(1.0 / float(config["env"]["policy_rate_hz"]),
                                                0.0, self._update)
        self.DeclareStateOutputPort("feedback", self._feedback_state)
        self.DeclareStateOutputPort("action", self._action_state)
        self.DeclareVectorOutputPort("observation", actor_observation_size(task),
                                     self._calc_observation)
        self._no_command = np.zeros(0)

    def observation(self, context) -> np.ndarray:
        command = self._command.Eval(context) if self._command is not None else self._no_command
        return actor_observation(
            self._measured.Eval(context), self._attitude.Eval(context), self._rate.Eval(context),
            self._phases.Eval(context), context.get_discrete_state(self._action_state).value(),
            command, self._q_reference)

    def _calc_observation(self, context, output: BasicVector):
        output.SetFromVector(self.observation(context))

    def _update(self, context, discrete_state):
        if self._actor is None:
            action = self._action_in.Eval(context)
        else:
            action = self._actor(self.observation(context))
        action = np.clip(check_action(action, self.task.num_actions), -1.0, 1.0)
        discrete_state.get_mutable_vector(self._action_state).SetFromVector(action)
        discrete_state.get_mutable_vector(self._feedback_state).SetFromVector(self._map @ action)


class TorchActor:
    """A checkpoint's actor as a callable observation → action (deterministic mean), one torch
    thread, no autograd."""

    def __init__(self, checkpoint: dict):
        import torch

        from tqbot_drake.rl.training import build_model, make_models_cfg
        torch.set_num_threads(1)
        info = checkpoint["infos"]
        model = build_model(make_models_cfg(info["config"]), "actor", info["observation_sizes"],
                            info["num_actions"])
        model.load_state_dict(checkpoint["actor_state_dict"])
        model.eval()
        self._module = model.as_jit().eval()
        self._torch = torch
        self._buffer = torch.zeros(1, info["observation_sizes"]["policy"])

    def __call__(self, observation) -> np.ndarray:
        with self._torch.inference_mode():
            self._buffer[0] = self._torch.from_numpy(np.asarray(observation, dtype=np.float32))
            return self._module(self._buffer)[0].numpy().astype(float)


def checkpoint_path(path) -> Path:
    """A checkpoint file, or the newest checkpoint in a folder (``model_latest.pt`` first)."""
    path = Path(path)
    if path.is_dir():
        latest = path / "model_latest.pt"
        if latest.exists():
            return latest
        candidates = sorted(path.glob("model_*.pt"), key=lambda p: p.stat().st_mtime)
        if not candidates:
            raise FileNotFoundError(f"no checkpoint (model_*.pt) in {path}")
        return candidates[-1]
    if not path.exists():
        raise FileNotFoundError(f"no policy checkpoint at {path}")
    return path


def load_checkpoint(path) -> dict:
    """The checkpoint dict (see `checkpoint_path`), checked for what a policy system needs."""
    import torch
    path = checkpoint_path(path)
    try:
        checkpoint = torch.load(path, weights_only=False, map_location="cpu")
    except Exception as e:  # noqa: BLE001 — torch raises many types for a bad file
        raise ConfigError(f"{path} is not a readable torch checkpoint: {e}") from e
    info = checkpoint.get("infos") if isinstance(checkpoint, dict) else None
    if not isinstance(info, dict) or "task" not in info or "actor_state_dict" not in checkpoint:
        raise ConfigError(f"{path} is not a tqbot policy checkpoint (written by `tqbot train`)")
    return checkpoint


def _policy_from_checkpoint(path, scenario, expect: str | None):
    from tqbot_drake.rl.env import reference_positions
    from tqbot_drake.rl.tasks import make_task
    checkpoint = load_checkpoint(path)
    info = checkpoint["infos"]
    task = make_task(info["task"], info["config"])
    if expect is not None and task.kind != expect:
        raise ConfigError(f"{path} holds a {task.kind} policy ({task.name}), not a {expect} one")
    system = PolicySystem(task, info["config"], reference_positions(scenario),
                          TorchActor(checkpoint))
    system.set_name(f"policy_{task.name}")
    return system


def FeedbackPolicy(path, scenario) -> PolicySystem:  # noqa: N802 — a system "class" by role
    """The `PolicySystem` of a feedback-task checkpoint (file or folder)."""
    return _policy_from_checkpoint(path, scenario, "feedback")


def SpinePolicy(path, scenario) -> PolicySystem:  # noqa: N802
    """The `PolicySystem` of a spine-task checkpoint (file or folder)."""
    return _policy_from_checkpoint(path, scenario, "spine")


def load_policy_system(path, scenario) -> PolicySystem:
    """The `PolicySystem` of any tqbot checkpoint (file or folder)."""
    return _policy_from_checkpoint(path, scenario, None)


__all__ = ["PolicySystem", "FeedbackPolicy", "SpinePolicy", "load_policy_system",
           "TorchActor", "actor_observation", "actor_observation_size", "load_checkpoint",
           "checkpoint_path", "check_action"]
