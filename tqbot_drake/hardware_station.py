"""``make_station(scenario, hardware=True)``: the robot behind the simulated station's ports.

No plant: an `LcmSubscriberSystem` on the status channel feeds a `StatusDecoder`, and a
`CommandEncoder` feeds an `LcmPublisherSystem` on the command channel, on one `DrakeLcm` bus
(the scenario's ``hardware.lcm_url`` unless one is given). The exported ports are those of the
simulated station that a real robot can fill:

* input ``tqbot.command`` (80: q, dq, kp, kd, τ_ff of the 16 motors, `tqbot_drake.actuators`);
* outputs ``tqbot.measured_joint_state`` (48: q, dq, τ as the motors report them),
  ``imu.attitude`` (4), ``imu.angular_velocity`` (3), ``imu.acceleration`` (3),
  ``tqbot.foot_contact`` (4: each foot's force sensor says it touches the ground, 1, or not,
  0; zeros while a status has ``feet_valid`` false — `tqbot_drake.hardware.control` then
  refuses a policy that reads them);
* and two of its own: ``hardware.status_time`` (1, [s] the status's utime) and
  ``hardware.bridge_mode`` (1, the bridge's mode, `tqbot_status_t.MODE_*`).

The plant's outputs (``tqbot.state``, ``plant.*``, ``spine.cable_*``) do not exist here; the
controller and the policies never need them. Each command carries the utime and sequence of
the status it answers. The publisher publishes on a forced publish only when
``publish_period`` is None (the message-driven `tqbot control` loop calls it once per status),
else periodically.
"""

import numpy as np
from pydrake.common.value import Value
from pydrake.lcm import DrakeLcm
from pydrake.systems.framework import DiagramBuilder, LeafSystem, TriggerType
from pydrake.systems.lcm import LcmPublisherSystem, LcmSubscriberSystem

from tqbot_drake.actuators import COMMAND_SIZE, MEASURED_JOINT_STATE_SIZE
from tqbot_drake.wire.config import NUM_MOTORS
from tqbot_drake.wire.lcmtypes.tqbot_lcm import tqbot_command_t, tqbot_status_t
from tqbot_drake.wire.messages import (
    make_command,
    new_controller_id,
    status_measured_joint_state,
)

STATUS_SUBSCRIBER = "status_subscriber"
COMMAND_PUBLISHER = "command_publisher"


def _status_is_valid(msg) -> bool:
    return msg.num_motors == NUM_MOTORS


class StatusDecoder(LeafSystem):
    """``tqbot_status_t`` → the station's measurement ports (zeros, identity attitude and
    ``hardware.status_time`` NaN before the first status; the IMU's and the feet's zeros and
    identity while the status says they are not valid)."""

    def __init__(self):
        super().__init__()
        self._status = self.DeclareAbstractInputPort("status", Value(tqbot_status_t()))
        self.DeclareVectorOutputPort("measured_joint_state", MEASURED_JOINT_STATE_SIZE,
                                     self._joint_state)
        self.DeclareVectorOutputPort("attitude", 4, self._attitude)
        self.DeclareVectorOutputPort("angular_velocity", 3, self._rate)
        self.DeclareVectorOutputPort("acceleration", 3, self._acceleration)
        self.DeclareVectorOutputPort("foot_contact", 4, self._feet)
        self.DeclareVectorOutputPort("status_time", 1, self._time)
        self.DeclareVectorOutputPort("bridge_mode", 1, self._mode)

    def _msg(self, context):
        return self._status.Eval(context)

    def _joint_state(self, context, output):
        msg = self._msg(context)
        output.SetFromVector(status_measured_joint_state(msg) if _status_is_valid(msg)
                             else np.zeros(MEASURED_JOINT_STATE_SIZE))

    def _imu(self, context, field, default, valid="imu_valid"):
        msg = self._msg(context)
        return np.asarray(getattr(msg, field), float) if getattr(msg, valid) \
            else np.asarray(default)

    def _attitude(self, context, output):
        output.SetFromVector(self._imu(context, "imu_quaternion", [1.0, 0, 0, 0]))

    def _rate(self, context, output):
        output.SetFromVector(self._imu(context, "imu_angular_velocity", np.zeros(3)))

    def _acceleration(self, context, output):
        output.SetFromVector(self._imu(context, "imu_acceleration", np.zeros(3)))

    def _feet(self, context, output):
        output.SetFromVector(self._imu(context, "foot_contact", np.zeros(4), "feet_valid"))

    def _time(self, context, output):
        msg = self._msg(context)
        output.SetFromVector([msg.utime * 1e-6 if _status_is_valid(msg) else np.nan])

    def _mode(self, context, output):
        output.SetFromVector([float(self._msg(context).mode)])


class CommandEncoder(LeafSystem):
    """The 80-vector command → ``tqbot_command_t`` answering the latest status (its utime and
    sequence), mode RUN, from ``controller_id`` (the bridge follows one controller)."""

    def __init__(self, controller_id: int):
        super().__init__()
        self.controller_id = int(controller_id)
        self._command = self.DeclareVectorInputPort("command", COMMAND_SIZE)
        self._status = self.DeclareAbstractInputPort("status", Value(tqbot_status_t()))
        self.DeclareAbstractOutputPort("message", lambda: Value(tqbot_command_t()), self._encode)

    def _encode(self, context, output):
        status = self._status.Eval(context)
        output.set_value(make_command(status.utime, status.sequence,
                                      self._command.Eval(context),
                                      controller_id=self.controller_id))


def make_hardware_station(scenario, lcm: DrakeLcm | None = None,
                          publish_period: float | None = None,
                          controller_id: int | None = None):
    """The hardware station Diagram (named ``tqbot_hardware_station``); ports above.

    Args:
        scenario: the `Scenario` (its ``hardware`` section: bus and channels).
        lcm: the bus; None creates ``DrakeLcm(scenario.hardware.lcm_url)``. Tests pass one
            shared ``DrakeLcm("memq://")``.
        publish_period: [s] publish the command periodically; None: on forced publish only.
        controller_id: the id every command carries (None: a fresh one,
            `new_controller_id`): one per controller run.
    """
    hw = scenario.hardware
    lcm = lcm if lcm is not None else DrakeLcm(hw.lcm_url)
    builder = DiagramBuilder()
    subscriber = builder.AddNamedSystem(STATUS_SUBSCRIBER, LcmSubscriberSystem.Make(
        hw.status_channel, tqbot_status_t, lcm))
    decoder = builder.AddNamedSystem("status_decoder", StatusDecoder())
    builder.Connect(subscriber.get_output_port(), decoder.GetInputPort("status"))
    encoder = builder.AddNamedSystem("command_encoder", CommandEncoder(
        new_controller_id() if controller_id is None else controller_id))
    builder.Connect(subscriber.get_output_port(), encoder.GetInputPort("status"))
    if publish_period is None:
        publisher = LcmPublisherSystem.Make(hw.command_channel, tqbot_command_t, lcm,
                                            publish_triggers={TriggerType.kForced})
    else:
        publisher = LcmPublisherSystem.Make(hw.command_channel, tqbot_command_t, lcm,
                                            publish_period=publish_period)
    publisher = builder.AddNamedSystem(COMMAND_PUBLISHER, publisher)
    builder.Connect(encoder.GetOutputPort("message"), publisher.get_input_port())
    builder.ExportInput(encoder.GetInputPort("command"), "tqbot.command")
    builder.ExportOutput(decoder.GetOutputPort("measured_joint_state"),
                         "tqbot.measured_joint_state")
    for name in ("attitude", "angular_velocity", "acceleration"):
        builder.ExportOutput(decoder.GetOutputPort(name), f"imu.{name}")
    builder.ExportOutput(decoder.GetOutputPort("foot_contact"), "tqbot.foot_contact")
    builder.ExportOutput(decoder.GetOutputPort("status_time"), "hardware.status_time")
    builder.ExportOutput(decoder.GetOutputPort("bridge_mode"), "hardware.bridge_mode")
    diagram = builder.Build()
    diagram.set_name("tqbot_hardware_station")
    return diagram


__all__ = ["make_hardware_station", "StatusDecoder", "CommandEncoder", "STATUS_SUBSCRIBER",
           "COMMAND_PUBLISHER"]
