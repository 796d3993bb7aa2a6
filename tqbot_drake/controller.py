"""The closed-loop leg–spine controller: CPG → joint commands and spine commands, one subdiagram.

`make_controller(scenario, schedule)` returns the Diagram that runs on the robot's computer: it
takes the IMU and the optional learned feedback and produces the station's (or the real
robot's) 16-motor command. Inside:

* `GaitScheduler` → `CpgNetwork` ⇄ `InternalFeedback` (SPEC §4), at the control rate;
* the 12 leg set-points θ (controller convention) → model joint targets q = q_stand + s·θ
  (`ControllerJointMap`, an affine C++ map folded into the leg command with the scenario's gains);
* the 3 spine set-points (roll, pitch, yaw of the front segment) → with the ``cables`` spine,
  the spine drive (rate limit, statics, winch commands; `make_spine_drive`); with the
  ``joints`` spine, six spine joint targets (front joint (pitch, roll, yaw), rear joint by the
  configuration's mirror or twist, linearised: exact for one axis at a time);
* `ImuAttitudeEstimate`: roll, pitch, yaw of the middle segment from the IMU (for observers and
  policies; evaluated only when read).

Ports: inputs ``imu.attitude`` (4), ``imu.angular_velocity`` (3), ``feedback`` (45, F^x, F^r,
F^v of SPEC §4.6; zero when unconnected), ``swing_feedback`` (30, F^x_sw, F^r_sw: offsets and
amplitudes added in swing only, `tqbot_drake.cpg.setpoints`; zero when unconnected); outputs
``tqbot.command`` (80), with the ``joints`` spine also ``spine.joint_command`` (12), and
``setpoints`` (15), ``phases`` (16),
``order_parameter`` (2), ``stance_weight`` (4), ``estimated_roll_pitch_yaw`` (3),
``estimated_angular_velocity`` (3), with cables ``spine.status`` (1).
"""

import numpy as np
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import AffineSystem, ConstantVectorSource, MatrixGain

from tqbot_drake.actuators import default_gains
from tqbot_drake.cpg import FEEDBACK_SIZE, NUM_OUTPUTS, add_cpg, load_gait
from tqbot_drake.errors import UserError
from tqbot_drake.leg_kinematics import CONTROLLER_SIGN, ControllerJointMap
from tqbot_drake.metrics import roll_pitch_yaw  # noqa: F401 (re-exported)
from tqbot_drake.spine_drive import LEG_COMMAND_SIZE, command_merge_matrix, make_spine_drive

# The thesis's roll set-point has the opposite sign to our roll (R_x, positive lifts the left
# side): with its trot lags as printed, our robot walks backward (measured, 4 s of trot with
# the 0.4 rad knee lift: −1.0 m; roll negated: +0.41 m; negating yaw instead: −0.18 m). One
# sign here, rather than every gait file's roll lag shifted by π.
SPINE_ROLL_SIGN = -1.0


def leg_command_map(scenario):
    """(A (60 × 15), b (60)): leg command = A·setpoints + b.

    q_des = q_stand + s·θ per leg joint (θ from set-points 3..14, which are joint-major:
    4 shoulders, 4 hips, 4 knees), dq_des = 0, the scenario's leg gains, no feed-forward.
    """
    joint_map = ControllerJointMap.from_scenario(scenario)
    A = np.zeros((LEG_COMMAND_SIZE, NUM_OUTPUTS))
    sign = CONTROLLER_SIGN.reshape(12)
    for leg in range(4):
        for joint in range(3):
            row = 3 * leg + joint  # leg-major model order
            column = 3 + 4 * joint + leg  # joint-major set-point order
            A[row, column] = sign[row]
    kp, kd = default_gains(scenario)
    b = np.concatenate([joint_map.standing_q.reshape(12), np.zeros(12), kp[:12], kd[:12],
                        np.zeros(12)])
    return A, b


def spine_joint_map(configuration: int) -> np.ndarray:
    """S (12 × 15): set-points → [front (pitch, roll, yaw), rear (pitch, roll, yaw)] targets
    and zero rates, for the ``joints`` spine (roll through `SPINE_ROLL_SIGN`). Rear =
    (−pitch, ±roll, −yaw): + for configuration 1 (mirror), − for 2 (twist); exact for one
    axis at a time."""
    S = np.zeros((12, NUM_OUTPUTS))
    roll, pitch, yaw = 0, 1, 2
    S[0, pitch], S[1, roll], S[2, yaw] = 1.0, SPINE_ROLL_SIGN, 1.0
    S[3, pitch], S[4, roll], S[5, yaw] = -1.0, SPINE_ROLL_SIGN * (
        1.0 if configuration == 1 else -1.0), -1.0
    return S


class ImuAttitudeEstimate(LeafSystem):
    """The middle segment's roll, pitch, yaw (Z-Y-X, about World axes) from the IMU quaternion.

    .. pydrake_system::

        name: ImuAttitudeEstimate
        input_ports:
        - attitude
        - angular_velocity
        output_ports:
        - roll_pitch_yaw
        - angular_velocity

    ``attitude`` (4) q_WB (w, x, y, z); ``angular_velocity`` (3) ω in the body frame [rad/s],
    passed through. Feedthrough, evaluated only when something reads it.
    """

    def __init__(self):
        super().__init__()
        self._attitude = self.DeclareVectorInputPort("attitude", 4)
        self._rate = self.DeclareVectorInputPort("angular_velocity", 3)
        self.DeclareVectorOutputPort("roll_pitch_yaw", 3, self.CalcRollPitchYaw)
        self.DeclareVectorOutputPort("angular_velocity", 3, lambda context, output:
                                     output.SetFromVector(self._rate.Eval(context)))

    def CalcRollPitchYaw(self, context, output: BasicVector):
        output.SetFromVector(roll_pitch_yaw(self._attitude.Eval(context)))


def make_controller(scenario, schedule, topology: str = "divergent_2", initial_phases=None):
    """The controller subdiagram (named ``tqbot_controller``); ports in the module docstring.

    Args:
        scenario: the `Scenario` (rates, gains, spine model and configuration).
        schedule: [(start_time, Gait), ...] for the `GaitScheduler`, first at t = 0.
        topology: the CPG's coupling topology.
        initial_phases: (16,) CPG start phases (default: the first gait's lags).
    """
    builder = DiagramBuilder()
    rate = scenario.rates.control_rate_hz
    cpg, internal, _ = add_cpg(builder, schedule, topology, rate, initial_phases)
    A, b = leg_command_map(scenario)
    legs = builder.AddNamedSystem("leg_command", affine_map(A, b))
    builder.Connect(cpg.GetOutputPort("setpoints"), legs.get_input_port())
    spine_select = np.zeros((3, NUM_OUTPUTS))
    spine_select[:, :3] = np.diag([SPINE_ROLL_SIGN, 1.0, 1.0])
    if scenario.robot.spine.model == "cables":
        drive = builder.AddNamedSystem("spine_drive", make_spine_drive(scenario))
        posture = builder.AddNamedSystem("spine_setpoints", MatrixGain(spine_select))
        builder.Connect(cpg.GetOutputPort("setpoints"), posture.get_input_port())
        builder.Connect(posture.get_output_port(), drive.GetInputPort("desired_posture"))
        builder.Connect(legs.get_output_port(), drive.GetInputPort("leg_command"))
        builder.ExportOutput(drive.GetOutputPort("command"), "tqbot.command")
        builder.ExportOutput(drive.GetOutputPort("status"), "spine.status")
    else:
        # No wires: the winch drums just hold ψ = 0 with the scenario's winch gains.
        merge = command_merge_matrix()
        kp, kd = default_gains(scenario)
        winch = np.concatenate([np.zeros(8), kp[12:], kd[12:], np.zeros(4)])
        command = builder.AddNamedSystem("command_merge", affine_map(
            merge[:, :LEG_COMMAND_SIZE], merge[:, LEG_COMMAND_SIZE:] @ winch))
        builder.Connect(legs.get_output_port(), command.get_input_port())
        builder.ExportOutput(command.get_output_port(), "tqbot.command")
        joints = builder.AddNamedSystem("spine_joint_targets", MatrixGain(
            spine_joint_map(scenario.robot.spine.configuration)))
        builder.Connect(cpg.GetOutputPort("setpoints"), joints.get_input_port())
        builder.ExportOutput(joints.get_output_port(), "spine.joint_command")
    estimate = builder.AddNamedSystem("imu_attitude_estimate", ImuAttitudeEstimate())
    builder.ExportInput(estimate.GetInputPort("attitude"), "imu.attitude")
    builder.ExportInput(estimate.GetInputPort("angular_velocity"), "imu.angular_velocity")
    builder.ExportInput(cpg.GetInputPort("feedback"), "feedback")
    builder.ExportInput(cpg.GetInputPort("swing_feedback"), "swing_feedback")
    builder.ExportOutput(estimate.GetOutputPort("roll_pitch_yaw"), "estimated_roll_pitch_yaw")
    builder.ExportOutput(estimate.GetOutputPort("angular_velocity"),
                         "estimated_angular_velocity")
    for name in ("setpoints", "phases", "order_parameter"):
        builder.ExportOutput(cpg.GetOutputPort(name), name)
    builder.ExportOutput(internal.GetOutputPort("stance_weight"), "stance_weight")
    diagram = builder.Build()
    diagram.set_name("tqbot_controller")
    return diagram


def affine_map(D, y0):
    """y = D·u + y0 as a stateless C++ AffineSystem."""
    D = np.asarray(D, dtype=float)
    n_out, n_in = D.shape
    return AffineSystem(np.zeros((0, 0)), np.zeros((0, n_in)), np.zeros(0),
                        np.zeros((n_out, 0)), D, np.asarray(y0, dtype=float))


def gait_schedule(gait, yaw_offset: float | None = None):
    """[(0, Gait)] for a gait name (or Gait), optionally turning with a spine yaw offset."""
    gait = load_gait(gait) if isinstance(gait, str) else gait
    if yaw_offset is not None:
        gait = gait.with_yaw_offset(yaw_offset)
    return [(0.0, gait)]


FEEDBACK_SIGNALS = {  # a feedback system's input ports → where they are wired from
    "measured_joint_state": ("station", "tqbot.measured_joint_state"),
    "imu.attitude": ("station", "imu.attitude"),
    "imu.angular_velocity": ("station", "imu.angular_velocity"),
    "phases": ("controller", "phases"),
    "stance_weight": ("controller", "stance_weight"),
    "foot_contact": ("station", "tqbot.foot_contact"),
}


def add_controller(builder, station, scenario, schedule, topology: str = "divergent_2",
                   initial_phases=None, feedback=None, command: float | None = None) -> dict:
    """Adds the controller (and the feedback system) around a station already in
    ``builder``: the simulated one or the hardware one (`make_station(hardware=True)`) alike,
    through the ports both have (``tqbot.command`` in; ``imu.*`` and
    ``tqbot.measured_joint_state`` out). Arguments as `make_walking_diagram`'s. Returns
    {station, controller, feedback}."""
    if schedule is None:
        raise ValueError("the controller needs a gait schedule (gait_schedule(name), or a "
                         "policy's own: PolicySystem.gait_schedule())")
    controller = builder.AddNamedSystem("controller", make_controller(
        scenario, schedule, topology, initial_phases))
    builder.Connect(controller.GetOutputPort("tqbot.command"),
                    station.GetInputPort("tqbot.command"))
    if station.HasInputPort("spine.joint_command"):
        builder.Connect(controller.GetOutputPort("spine.joint_command"),
                        station.GetInputPort("spine.joint_command"))
    for name in ("imu.attitude", "imu.angular_velocity"):
        builder.Connect(station.GetOutputPort(name), controller.GetInputPort(name))
    parts = dict(station=station, controller=controller, feedback=None)
    if feedback is not None:
        if not hasattr(feedback, "GetOutputPort"):  # a factory
            feedback = feedback(scenario)
        parts["feedback"] = _add_feedback(builder, feedback, station, controller, command)
    return parts


def _add_feedback(builder, feedback, station, controller, command):
    """Wires a feedback system between the station's measurements and the controller."""
    if not feedback.HasOutputPort("feedback") or \
            feedback.GetOutputPort("feedback").size() != FEEDBACK_SIZE:
        raise ValueError(f"the feedback system {feedback.get_name()!r} needs a 'feedback' "
                         f"output of {FEEDBACK_SIZE}")
    feedback = builder.AddSystem(feedback)
    sources = dict(station=station, controller=controller)
    for k in range(feedback.num_input_ports()):
        port = feedback.get_input_port(k)
        name = port.get_name()
        if name in FEEDBACK_SIGNALS:
            system, output = FEEDBACK_SIGNALS[name]
            if not sources[system].HasOutputPort(output):
                raise UserError(f"the feedback system {feedback.get_name()!r} reads {name!r}, "
                                f"which this {system} ({sources[system].get_name()}) does not "
                                f"offer (no output {output!r})")
            builder.Connect(sources[system].GetOutputPort(output), port)
        elif name == "command" and command is not None:
            if not np.isfinite(command):
                raise UserError(f"feedback command {command!r} m/s is not finite")
            source = builder.AddNamedSystem("policy_command",
                                            ConstantVectorSource(np.full(port.size(), command)))
            builder.Connect(source.get_output_port(), port)
        else:
            builder.ExportInput(port, f"policy.{name}")
    if command is not None and not feedback.HasInputPort("command"):
        raise UserError(f"the feedback system {feedback.get_name()!r} takes no speed command")
    builder.Connect(feedback.GetOutputPort("feedback"), controller.GetInputPort("feedback"))
    if feedback.HasOutputPort("swing_feedback"):
        builder.Connect(feedback.GetOutputPort("swing_feedback"),
                        controller.GetInputPort("swing_feedback"))
    return feedback



__all__ = ["make_controller", "add_controller", "gait_schedule", "FEEDBACK_SIGNALS",
           "leg_command_map", "spine_joint_map", "ImuAttitudeEstimate", "roll_pitch_yaw",
           "affine_map", "FEEDBACK_SIZE"]
