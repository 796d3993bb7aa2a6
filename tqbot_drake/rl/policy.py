"""The policy as a Drake LeafSystem, the observation it sees, and the exported policy file.

`PolicySystem` is the one place an observation is assembled and an action becomes the
controller's 45-entry ``feedback`` (SPEC eq. 4.17). It runs a periodic discrete update at the
policy rate (50 Hz): the update reads the inputs, builds the actor observation from them and
the previous action (its own state), gets the learned action — from the actor it carries, or,
while training, from its ``action`` input port, which the environment fixes — adds the task's
prior (a constant action, `Task.prior_action`; zero without one), clips the sum to the action
space and stores it and its feedback (plus the prior's held entries outside the task's actions,
`Task.held_feedback`) as discrete state. ``feedback`` and ``action`` are state
outputs: no direct feedthrough, so the deployed diagram and the training env apply an action
at the same instant (one policy period after the observation it answers).

Deployment needs torch and this module only — not rsl-rl, gymnasium or the trainers. Every
learner writes its policy as ``policy.pt``: the actor as TorchScript (observation normaliser
included), observation → learned action, with the run's task and configuration stored in the
same file (`save_policy_file`). `load_policy_system(path, scenario)` builds the `PolicySystem`
from it; `FeedbackPolicy` and `SpinePolicy` check the kind.

Actor observation (what TQbot measures, in this order): the 16 motors' positions relative to the
standing pose and their velocities (``tqbot.measured_joint_state``), the IMU's roll and pitch
and its angular rate, cos and sin of the 4 hip oscillators' phases (the controller's own
state), the previous action, and the commanded forward speed (spine task); then the
configuration's extras (``env.observation_extras``): each leg's stance weight λ (the internal
feedback's stance/swing switch) and each foot's contact (the station's ``tqbot.foot_contact``,
what the feet's force sensors measure).

The feedback is the task's feedback space (75, `tqbot_drake.rl.tasks.FEEDBACK_SPACE`): its
first 45 go to the controller's ``feedback`` port, the last 30 to ``swing_feedback``.
"""

import json
import os
from pathlib import Path

import numba
import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from tqbot_drake.actuators import MEASURED_JOINT_STATE_SIZE
from tqbot_drake.cpg import FEEDBACK_SIZE, NUM_OSCILLATORS
from tqbot_drake.leg_kinematics import standing_leg_angles
from tqbot_drake.model import NUM_ACTUATORS
from tqbot_drake.rl.tasks import ConfigError, check_config, make_task, upgrade_config
from tqbot_drake.spine_statics import neutral_winch_command

HIP_OSCILLATORS = np.arange(8, 12)  # SPEC §4.1: 8-11 are the hips, LF, LR, RF, RR
POLICY_FILE = "policy.pt"  # the exported actor in a run folder (TorchScript + metadata)
_METADATA = "tqbot_policy.json"  # the metadata's name inside the TorchScript archive
FORMAT = 1


def reference_positions(scenario) -> np.ndarray:
    """(16,) the motors' positions in the standing pose (legs by IK; winches at the cable
    spine's pretension, or 0 with the joint spine): the actor sees positions relative to it."""
    winch = (neutral_winch_command(scenario)[0] if scenario.robot.spine.model == "cables"
             else np.zeros(4))
    return np.concatenate([standing_leg_angles(scenario).reshape(12), winch])


EXTRA_SIZES = {"stance_weight": 4, "foot_contact": 4}


def actor_observation_size(task) -> int:
    return 2 * NUM_ACTUATORS + 2 + 3 + 2 * len(HIP_OSCILLATORS) + task.num_actions + \
        task.num_commands + sum(EXTRA_SIZES[e] for e in task.observation_extras)


def observation_layout(task) -> dict:
    """Feature group → slice of the actor observation (the ES learner's inputs)."""
    n = NUM_ACTUATORS
    start_action = 2 * n + 5 + 2 * len(HIP_OSCILLATORS)
    layout = dict(joint_positions=slice(0, n), joint_velocities=slice(n, 2 * n),
                  attitude=slice(2 * n, 2 * n + 2), angular_velocity=slice(2 * n + 2, 2 * n + 5),
                  hip_phase=np.r_[2 * n + 5:2 * n + 13],
                  gait_phase=np.array([2 * n + 5, 2 * n + 9]),  # cos, sin of the LF hip
                  previous_action=slice(start_action, start_action + task.num_actions),
                  command=slice(start_action + task.num_actions,
                                start_action + task.num_actions + task.num_commands))
    start = start_action + task.num_actions + task.num_commands
    for extra in task.observation_extras:
        layout[extra] = slice(start, start + EXTRA_SIZES[extra])
        start += EXTRA_SIZES[extra]
    for extra in EXTRA_SIZES:
        layout.setdefault(extra, slice(start, start))  # absent: an empty group
    return layout


def actor_observation(measured, attitude, angular_velocity, phases, previous_action, command,
                      q_reference, extras=()) -> np.ndarray:
    """The actor's observation (module docstring) from the robot's measurements; ``extras``
    the values of the task's observation extras, in order: joint positions about the
    reference, joint velocities, roll and pitch (`metrics.roll_pitch_yaw` of the attitude),
    the body rate, cos and sin of the hips' phases, the previous action, the command, the
    extras. One compiled call (`_actor_observation_kernel`: the envs build it every policy
    step; tests hold it to this formula)."""
    tail = np.concatenate([previous_action, command, *extras])
    out = np.empty(2 * NUM_ACTUATORS + 13 + tail.size)
    _actor_observation_kernel(np.asarray(measured, dtype=float),
                              np.asarray(attitude, dtype=float),
                              np.asarray(angular_velocity, dtype=float),
                              np.asarray(phases, dtype=float), tail.astype(float),
                              np.asarray(q_reference, dtype=float), out)
    return out


@numba.njit(cache=True)
def _actor_observation_kernel(measured, attitude, omega, phases, tail, q_reference, out):
    n = q_reference.size
    for i in range(n):
        out[i] = measured[i] - q_reference[i]
        out[n + i] = measured[n + i]
    w, x, y, z = attitude[0], attitude[1], attitude[2], attitude[3]
    norm = np.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / norm, x / norm, y / norm, z / norm
    out[2 * n] = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    out[2 * n + 1] = np.arcsin(min(1.0, max(-1.0, 2 * (w * y - z * x))))
    for i in range(3):
        out[2 * n + 2 + i] = omega[i]
    for leg in range(4):
        out[2 * n + 5 + leg] = np.cos(phases[8 + leg])  # oscillators 8..11: the hips
        out[2 * n + 9 + leg] = np.sin(phases[8 + leg])
    for i in range(tail.size):
        out[2 * n + 13 + i] = tail[i]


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
        - stance_weight (env.observation_extras)
        - foot_contact (env.observation_extras)
        - action (training only)
        output_ports:
        - feedback
        - swing_feedback
        - action
        - observation

    Args:
        task: the `Task`.
        config: the learning configuration (its policy rate, action scales and prior).
        q_reference: (16,) the standing pose the observation's positions are relative to.
        actor: a callable observation → learned action; None exports the ``action`` input
            (the learned part, fixed by a training env).

    The stored action is clip(prior + learned, -1, 1) (the documented action space of every
    task); the feedback is M · action plus the prior's entries outside the task's actions
    where the configuration holds them (``env.prior_outside: hold``, `Task.held_feedback`). A
    non-finite learned action raises.
    """

    def __init__(self, task, config, q_reference, actor=None):
        super().__init__()
        self.task = task
        self.config = config
        self._map = task.feedback_map(config)
        self.prior = task.prior_action(config)
        # The prior's entries outside the task's actions (env.prior_outside: hold), constant.
        self.held_feedback = task.held_feedback(config)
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
        self._extras = [self.DeclareVectorInputPort(name, EXTRA_SIZES[name])
                        for name in task.observation_extras]
        self._action_in = self.DeclareVectorInputPort("action", n_a) if actor is None else None
        # The policy starts with the prior applied (a zero learned part).
        self._action_state = self.DeclareDiscreteState(np.clip(self.prior, -1.0, 1.0))
        prior_feedback = self._feedback(self.prior)
        self._feedback_state = self.DeclareDiscreteState(prior_feedback[:FEEDBACK_SIZE])
        self._swing_state = self.DeclareDiscreteState(prior_feedback[FEEDBACK_SIZE:])
        self.DeclarePeriodicDiscreteUpdateEvent(1.0 / float(config["env"]["policy_rate_hz"]),
                                                0.0, self._update)
        self.DeclareStateOutputPort("feedback", self._feedback_state)
        self.DeclareStateOutputPort("swing_feedback", self._swing_state)
        self.DeclareStateOutputPort("action", self._action_state)
        self.DeclareVectorOutputPort("observation", actor_observation_size(task),
                                     self._calc_observation)
        self._no_command = np.zeros(0)

    def gait_schedule(self):
        """The gait schedule the policy was trained with (its task's)."""
        return self.task.gait_schedule()

    def observation(self, context) -> np.ndarray:
        command = self._command.Eval(context) if self._command is not None else self._no_command
        return actor_observation(
            self._measured.Eval(context), self._attitude.Eval(context), self._rate.Eval(context),
            self._phases.Eval(context), context.get_discrete_state(self._action_state).value(),
            command, self._q_reference, [port.Eval(context) for port in self._extras])

    def _calc_observation(self, context, output: BasicVector):
        output.SetFromVector(self.observation(context))

    def _update(self, context, discrete_state):
        if self._actor is None:
            learned = self._action_in.Eval(context)
        else:
            learned = self._actor(self.observation(context))
        action = np.clip(self.prior + check_action(learned, self.task.num_actions), -1.0, 1.0)
        discrete_state.get_mutable_vector(self._action_state).SetFromVector(action)
        feedback = self._feedback(action)
        discrete_state.get_mutable_vector(self._feedback_state).SetFromVector(
            feedback[:FEEDBACK_SIZE])
        discrete_state.get_mutable_vector(self._swing_state).SetFromVector(
            feedback[FEEDBACK_SIZE:])

    def _feedback(self, action) -> np.ndarray:
        return self._map @ np.clip(action, -1.0, 1.0) + self.held_feedback


# -- the policy file ------------------------------------------------------------------------------

def save_policy_file(module, path, metadata: dict) -> None:
    """Writes ``module`` (a torch module, observation (1, n) → learned action (1, n_a)) as
    TorchScript with ``metadata`` (task, config, learner, ...) inside, atomically."""

    # Deferred: torch (the optional [rl] extras).
    import torch
    path = Path(path)
    scripted = module if isinstance(module, torch.jit.ScriptModule) else torch.jit.script(module)
    tmp = path.with_name(f".{path.name}.tmp")
    scripted.save(str(tmp), _extra_files={_METADATA: json.dumps(dict(metadata, format=FORMAT))})
    os.replace(tmp, path)


def policy_file(path) -> Path:
    """The policy file of a run folder (``policy.pt``), or the file given."""
    path = Path(path)
    if path.is_dir():
        candidate = path / POLICY_FILE
        if not candidate.is_file():
            raise FileNotFoundError(
                f"no {POLICY_FILE} in {path}: an exported policy is what runs as a LeafSystem "
                f"(a run folder written by an older tqbot holds only its training checkpoint: "
                f"`tqbot export-policy {path}` writes it)")
        return candidate
    if not path.exists():
        raise FileNotFoundError(f"no policy at {path}")
    return path


def load_policy_file(path):
    """(TorchScript module, metadata) of a policy file or run folder."""
    # Deferred: torch (the optional [rl] extras).
    import torch
    path = policy_file(path)
    extra = {_METADATA: ""}
    try:
        module = torch.jit.load(str(path), map_location="cpu", _extra_files=extra)
    except Exception as e:  # noqa: BLE001 — torch raises many types for a bad file
        raise ConfigError(
            f"{path} is not an exported tqbot policy (TorchScript){_hint(path)}: "
            f"{str(e).splitlines()[0] if str(e) else type(e).__name__}") from e
    try:
        metadata = json.loads(extra[_METADATA])
    except ValueError:
        metadata = None
    if not isinstance(metadata, dict) or "task" not in metadata or "config" not in metadata:
        raise ConfigError(f"{path} is TorchScript but carries no tqbot policy metadata")
    metadata["config"] = upgrade_config(metadata["config"])
    check_config(metadata["config"])
    module.eval()
    return module, metadata


def _hint(path: Path) -> str:
    if path.name.startswith("model_"):
        return (f"; {path.name} is a training checkpoint: give the run folder (its "
                f"{POLICY_FILE}), or `tqbot export-policy {path}`")
    return ""


class TorchActor:
    """An exported policy's actor as a callable observation → learned action (the
    deterministic mean), one torch thread, no autograd."""

    def __init__(self, path):
        # Deferred: torch (the optional [rl] extras).
        import torch
        torch.set_num_threads(1)
        self._module, self.metadata = load_policy_file(path)
        self._torch = torch
        self._buffer = torch.zeros(1, int(self.metadata["observation_size"]))

    def __call__(self, observation) -> np.ndarray:
        with self._torch.inference_mode():
            self._buffer[0] = self._torch.from_numpy(np.asarray(observation, dtype=np.float32))
            return self._module(self._buffer)[0].numpy().astype(float)


def load_policy_system(path, scenario, expect: str | None = None) -> PolicySystem:
    """The `PolicySystem` of an exported policy (``policy.pt`` or its run folder), with the
    standing pose of ``scenario``; ``expect`` ("feedback" or "spine") checks the kind."""
    actor = TorchActor(path)
    info = actor.metadata
    task = make_task(info["task"], info["config"])
    if expect is not None and task.kind != expect:
        raise ConfigError(f"{path} holds a {task.kind} policy ({task.name}), not a {expect} one")
    system = PolicySystem(task, info["config"], reference_positions(scenario), actor)
    system.set_name(f"policy_{task.name}")
    system.metadata = info
    return system


#: The actor observation's groups that come from the IMU (`observation_layout`), and the
#: `PolicySystem`'s input ports they are read from.
IMU_FEATURES = ("attitude", "angular_velocity")
IMU_PORTS = ("imu.attitude", "imu.angular_velocity")


def policy_reads_imu(info: dict) -> bool:
    """Whether an exported policy's action depends on the IMU's attitude or body rate, from
    its metadata (`load_policy_file`'s info): a linear (ES) policy reads only its ``features``
    (``attitude[0]``, ...); a network (PPO) reads its whole observation, the IMU's included."""
    if info.get("learner") == "es" and "features" in info:
        return any(name.split("[")[0] in IMU_FEATURES for name in info["features"])
    return True


def FeedbackPolicy(path, scenario) -> PolicySystem:  # noqa: N802 — a system "class" by role
    """The `PolicySystem` of a feedback-task policy (file or folder)."""
    return load_policy_system(path, scenario, "feedback")


def SpinePolicy(path, scenario) -> PolicySystem:  # noqa: N802
    """The `PolicySystem` of a spine-task policy (file or folder)."""
    return load_policy_system(path, scenario, "spine")


def policy_command(task, command: float | None, allow_outside: bool = False) -> float | None:
    """The speed command a policy runs with: the middle of its trained range when None. A
    command outside the trained range is refused unless ``allow_outside``; a feedback policy
    takes none."""
    if task.command_range is None:
        if command is not None:
            raise ConfigError(f"--command: the {task.name} policy takes no speed command")
        return None
    low, high = task.command_range
    if command is None:
        return float(0.5 * (low + high))
    if not np.isfinite(command):
        raise ConfigError(f"--command {command!r} m/s is not finite")
    if not low <= command <= high and not allow_outside:
        raise ConfigError(f"--command {command:g} m/s is outside the {task.name} policy's "
                          f"trained range [{low:g}, {high:g}] m/s (--allow-untrained-command "
                          f"runs it anyway)")
    return float(command)


def load_policy_metadata_task(path):
    """The `Task` of an exported policy (reads its file)."""
    _, info = load_policy_file(path)
    return make_task(info["task"], info["config"])


__all__ = ["PolicySystem", "FeedbackPolicy", "SpinePolicy", "load_policy_system",
           "TorchActor", "actor_observation", "actor_observation_size", "observation_layout",
           "check_action", "reference_positions", "save_policy_file", "load_policy_file",
           "policy_file", "policy_command", "load_policy_metadata_task",
           "POLICY_FILE"]
