"""The Unitree A1 actuators (SPEC §1.1): one command, two drivers.

The command of all 16 actuators (actuator order of `tqbot_drake.model`: 12 leg joints leg-major,
then 4 winches) is one 80-vector, five blocks of 16::

    [q_des | dq_des | k_p | k_d | tau_ff]     rad, rad/s, N·m/rad, N·m·s/rad, N·m (output side)

This is the A1's "hybrid control" law τ = τ_ff + k_p (q_des − q) + k_d (dq_des − dq), expressed
on the output (joint) side; the vendor SDK's rotor-side fields follow through the gear ratio.

Drivers (``scenario.actuators.driver``):

* ``builtin_pd`` (default): MultibodyPlant's own PD actuators, solved implicitly by SAP with the
  effort limit inside the solve — unconditionally stable and cheap. Drake holds PD gains on the
  model, so the gains are the scenario's; a command whose k_p/k_d differ is refused with an
  error naming the actuator (never silently ignored). No torque–speed envelope.
* ``a1``: the `A1Actuator` LeafSystem, an explicit model with saturation and the torque–speed
  envelope. Any gains in the command are used.

Both drivers see the command through a `CommandValidator` and a C++ ZeroOrderHold (or
DiscreteTimeDelay, with latency) at the control rate (300 Hz): it is sampled and held in between.
Latency (``actuators.latency_ticks`` control periods) applies to both drivers.
"""

import numba
import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from tqbot_drake.model import ACTUATED_JOINTS, NUM_ACTUATORS

COMMAND_FIELDS = ("q_des", "dq_des", "kp", "kd", "tau_ff")
COMMAND_SIZE = len(COMMAND_FIELDS) * NUM_ACTUATORS
# What the motors report, [q (16) | dq (16) | τ (16)] output side, in actuator order: the
# stations' ``tqbot.measured_joint_state`` port (simulated and hardware alike).
MEASURED_JOINT_STATE_SIZE = 3 * NUM_ACTUATORS


class ActuatorCommandError(ValueError):
    """A command that must not reach the motors (NaN, infinite, negative or mismatched gains)."""


def default_gains(scenario):
    """(kp, kd) per actuator from the scenario's ``actuators`` section, in actuator order (the
    controller's gains: the simulated and the hardware station take them from here)."""
    a = scenario.actuators
    is_winch = np.array([name.startswith("winch") for name in ACTUATED_JOINTS])
    return (np.where(is_winch, a.winch_kp, a.leg_kp), np.where(is_winch, a.winch_kd, a.leg_kd))


def pack_command(q_des, dq_des, kp, kd, tau_ff) -> np.ndarray:
    """The 80-vector command from five per-actuator arrays (scalars broadcast)."""
    return np.concatenate([np.broadcast_to(np.asarray(x, dtype=float), (NUM_ACTUATORS,))
                           for x in (q_des, dq_des, kp, kd, tau_ff)])


def unpack_command(command: np.ndarray) -> np.ndarray:
    """The command as a (5, 16) array: rows q_des, dq_des, kp, kd, tau_ff."""
    return np.asarray(command).reshape(len(COMMAND_FIELDS), NUM_ACTUATORS)


def check_command(command: np.ndarray) -> None:
    """Raises ActuatorCommandError naming the field and actuator of the first bad entry."""
    command = np.asarray(command)
    gains = command[2 * NUM_ACTUATORS:4 * NUM_ACTUATORS]
    if np.isfinite(command).all() and gains.min() >= 0:  # fast path, runs at 300 Hz
        return
    blocks = unpack_command(command)
    bad = ~np.isfinite(blocks)
    bad[2:4] |= blocks[2:4] < 0  # negative gains destabilise, never meaningful
    if bad.any():
        row, column = np.argwhere(bad)[0]
        raise ActuatorCommandError(
            f"actuator command {COMMAND_FIELDS[row]} for {ACTUATED_JOINTS[column]} is "
            f"{float(blocks[row, column])!r}")


def torque_speed_limit(speed, torque, effort_limit, corner_speed, speed_limit):
    """The A1's available torque magnitude at an output speed (assumed envelope).

    Full ``effort_limit`` up to ``corner_speed``; above it the torque that drives the motor in
    its direction of motion falls linearly to zero at ``speed_limit``. Braking torque (opposing
    the motion) keeps the full limit.
    """
    speed = np.asarray(speed)
    fraction = np.clip((speed_limit - np.abs(speed)) / (speed_limit - corner_speed), 0.0, 1.0)
    motoring = np.asarray(torque) * speed > 0
    return np.where(motoring, effort_limit * fraction, effort_limit)


def hybrid_torque(command_blocks, q, v, effort_limit, corner_speed, speed_limit):
    """τ = τ_ff + k_p (q_des − q) + k_d (dq_des − dq), saturated by the envelope."""
    q_des, dq_des, kp, kd, tau_ff = command_blocks
    tau = tau_ff + kp * (q_des - q) + kd * (dq_des - v)
    limit = torque_speed_limit(v, tau, effort_limit, corner_speed, speed_limit)
    return np.clip(tau, -limit, limit)


_NO_GAINS = np.zeros(0)


@numba.njit(cache=True)
def _command_ok(command, fixed_gains) -> bool:
    """All entries finite, gains (entries 32..63) non-negative and, if fixed_gains is not
    empty, equal to them."""
    for i in range(command.shape[0]):
        if not np.isfinite(command[i]):
            return False
    for i in range(2 * NUM_ACTUATORS, 4 * NUM_ACTUATORS):
        if command[i] < 0.0:
            return False
        if fixed_gains.shape[0] and command[i] != fixed_gains[i - 2 * NUM_ACTUATORS]:
            return False
    return True


class CommandValidator(LeafSystem):
    """Passes the actuator command through, refusing one that must not reach the motors.

    .. pydrake_system::

        name: CommandValidator
        input_ports:
        - command
        output_ports:
        - command

    Raises ActuatorCommandError (which stops the simulation) on NaN, infinite or negative-gain
    entries, and — when ``fixed_gains`` (k_p then k_d, 32 values) is given — on gains that
    differ from them. In the station it sits in front of the C++ ZeroOrderHold, so it runs
    only when the hold samples, at the control rate.
    """

    def __init__(self, fixed_gains=None):
        super().__init__()
        self._gains = None if fixed_gains is None else np.asarray(fixed_gains, dtype=float)
        self._input = self.DeclareVectorInputPort("command", COMMAND_SIZE)
        # The output depends on the command alone: a command that does not change (a held
        # pose) is checked once, not at every sample of the hold.
        self.DeclareVectorOutputPort("command", COMMAND_SIZE, self.CalcCommand,
                                     prerequisites_of_calc={self._input.ticket()})

    def CalcCommand(self, context, output: BasicVector):
        command = self._input.Eval(context)
        # One compiled pass decides; only a bad command goes on to the detailed messages.
        if not _command_ok(command, self._gains if self._gains is not None else _NO_GAINS):
            check_command(command)  # raises on a non-finite or negative entry
            if self._gains is not None:
                self._refuse_gains(command)  # raises on a gain the model does not have
        output.SetFromVector(command)

    def _refuse_gains(self, command):
        blocks = unpack_command(command)
        model = self._gains.reshape(2, NUM_ACTUATORS)
        for row in (2, 3):
            mismatch = np.abs(blocks[row] - model[row - 2]) > 1e-9 * (1 + np.abs(model[row - 2]))
            if mismatch.any():
                column = int(np.argmax(mismatch))
                raise ActuatorCommandError(
                    f"{COMMAND_FIELDS[row]} = {float(blocks[row, column])} for "
                    f"{ACTUATED_JOINTS[column]} differs from the model's "
                    f"{float(model[row - 2, column])}: the builtin_pd driver's gains are fixed "
                    "by the scenario (actuators.leg_kp/leg_kd/winch_kp/winch_kd); use driver "
                    "'a1' for commanded gains")


def builtin_pd_selectors() -> tuple[np.ndarray, np.ndarray]:
    """Matrices taking the command to the plant's desired state (32) and feed-forward (16)."""
    eye = np.eye(COMMAND_SIZE)
    return eye[:2 * NUM_ACTUATORS], eye[4 * NUM_ACTUATORS:]


class A1Actuator(LeafSystem):
    """Explicit Unitree A1 model for all 16 actuators: hybrid PD law, saturation, envelope.

    .. pydrake_system::

        name: A1Actuator
        input_ports:
        - held_command
        - state
        output_ports:
        - torque

    ``held_command`` (80) is the command as the motors hold it (the station samples it at the
    control rate, with the scenario's latency, in C++). ``state`` is the plant's state of the
    robot instance; ``position_indices`` and ``velocity_indices`` pick the actuated joints from
    it. ``torque`` (16, N·m, actuator order) is recomputed every plant step from the held
    command and the current joint state, saturated by :func:`torque_speed_limit`.

    Explicit PD is stable at A1 gains (k_p up to ~1000 N·m/rad at a 1 ms step, DRAKE_NOTES).
    """

    def __init__(self, actuators, state_size: int, position_indices, velocity_indices):
        super().__init__()
        self._command = self.DeclareVectorInputPort("held_command", COMMAND_SIZE)
        self._state = self.DeclareVectorInputPort("state", state_size)
        self._q_index = np.asarray(position_indices)
        self._v_index = np.asarray(velocity_indices)
        self._limits = (actuators.effort_limit, actuators.envelope_corner_speed,
                        actuators.speed_limit)
        self.DeclareVectorOutputPort("torque", NUM_ACTUATORS, self.CalcTorque)

    def CalcTorque(self, context, output: BasicVector):
        x = self._state.Eval(context)
        blocks = unpack_command(self._command.Eval(context))
        output.SetFromVector(hybrid_torque(blocks, x[self._q_index], x[self._v_index],
                                           *self._limits))
