"""The spine drive path: desired spine posture → statics → winch commands → the 16-motor command.

`make_spine_drive(scenario)` is a controller-side subdiagram: it takes the front segment's
desired (roll, pitch, yaw) and the 12 leg motors' command, rate-limits the posture to the
scenario's ``max_rotation_rate`` (1 rad/s, SPEC §1.1), solves the cable statics
(`SpineCableStatics`) and merges the four winch commands into the station's ``tqbot.command``.
The A1 winch actuators, the wires and the spine's motion are then the station's physics.
"""

import numpy as np
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import MatrixGain, Multiplexer

from tqbot_drake.actuators import COMMAND_FIELDS, COMMAND_SIZE, NUM_ACTUATORS, unpack_command
from tqbot_drake.spine_statics import SpineCableStatics

NUM_LEG_MOTORS = 12
NUM_WINCHES = NUM_ACTUATORS - NUM_LEG_MOTORS
LEG_COMMAND_SIZE = len(COMMAND_FIELDS) * NUM_LEG_MOTORS  # 60
WINCH_COMMAND_SIZE = len(COMMAND_FIELDS) * NUM_WINCHES  # 20


def command_merge_matrix() -> np.ndarray:
    """M (80 × 80): [leg command (60); winch command (20)] → the 16-actuator command.

    Both parts are field-major like the command itself ([q_des, dq_des, kp, kd, τ_ff], each
    over the leg motors in `ACTUATED_JOINTS` order, resp. winch_1 … winch_4).
    """
    M = np.zeros((COMMAND_SIZE, LEG_COMMAND_SIZE + WINCH_COMMAND_SIZE))
    for f in range(len(COMMAND_FIELDS)):
        rows = f * NUM_ACTUATORS
        M[rows:rows + NUM_LEG_MOTORS, f * NUM_LEG_MOTORS:(f + 1) * NUM_LEG_MOTORS] = np.eye(
            NUM_LEG_MOTORS)
        M[rows + NUM_LEG_MOTORS:rows + NUM_ACTUATORS,
          LEG_COMMAND_SIZE + f * NUM_WINCHES:LEG_COMMAND_SIZE + (f + 1) * NUM_WINCHES] = np.eye(
            NUM_WINCHES)
    return M


def leg_part(command) -> np.ndarray:
    """The 60-entry leg command inside a full 80-entry command."""
    return unpack_command(np.asarray(command, dtype=float))[:, :NUM_LEG_MOTORS].reshape(-1)


def make_spine_drive(scenario, front_load=None):
    """The spine drive subdiagram (named ``spine_drive``).

    Ports: inputs ``desired_posture`` (3) [rad] and ``leg_command`` (60); outputs ``command``
    (80, for the station's ``tqbot.command``), and from the statics ``posture`` (3, the
    rate-limited posture commanded), ``winch_angles`` (4), ``tensions`` (4) and ``status`` (1;
    see `SpineCableStatics`).

    Args:
        scenario: the `Scenario`.
        front_load: optional (mass, p_Com) for the statics' gravity term (bench only).
    """
    builder = DiagramBuilder()
    statics = builder.AddNamedSystem("spine_statics", SpineCableStatics(scenario, front_load))
    mux = builder.AddNamedSystem("command_parts", Multiplexer([LEG_COMMAND_SIZE,
                                                               WINCH_COMMAND_SIZE]))
    merge = builder.AddNamedSystem("command_merge", MatrixGain(command_merge_matrix()))
    builder.Connect(statics.GetOutputPort("winch_command"), mux.get_input_port(1))
    builder.Connect(mux.get_output_port(), merge.get_input_port())
    builder.ExportInput(statics.GetInputPort("desired_posture"), "desired_posture")
    builder.ExportInput(mux.get_input_port(0), "leg_command")
    builder.ExportOutput(merge.get_output_port(), "command")
    for name in ("posture", "winch_angles", "tensions", "status"):
        builder.ExportOutput(statics.GetOutputPort(name), name)
    diagram = builder.Build()
    diagram.set_name("spine_drive")
    return diagram


__all__ = ["make_spine_drive", "command_merge_matrix", "leg_part", "LEG_COMMAND_SIZE",
           "WINCH_COMMAND_SIZE"]
