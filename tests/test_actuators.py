import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from tqbot_drake.actuators import (
    A1Actuator,
    ActuatorCommandError,
    CommandValidator,
    check_command,
    hybrid_torque,
    pack_command,
    torque_speed_limit,
    unpack_command,
)
from tqbot_drake.scenario import load_scenario
from tqbot_drake.station import get_plant, make_station, set_standing_state, standing_command

LIMITS = (33.5, 10.0, 21.0)


def test_hybrid_law_and_saturation():
    blocks = unpack_command(pack_command(1.0, 0.5, 20.0, 2.0, 0.3))
    tau = hybrid_torque(blocks, np.full(16, 0.9), np.full(16, 0.1), *LIMITS)
    np.testing.assert_allclose(tau, 0.3 + 20 * 0.1 + 2 * 0.4)
    blocks = unpack_command(pack_command(10.0, 0.0, 100.0, 0.0, 0.0))
    assert np.all(hybrid_torque(blocks, np.zeros(16), np.zeros(16), *LIMITS) == 33.5)


def test_torque_speed_envelope_reaches_zero_at_the_speed_limit():
    speeds = np.array([0.0, 10.0, 15.5, 21.0, 25.0])
    np.testing.assert_allclose(torque_speed_limit(speeds, 1.0, *LIMITS),
                               [33.5, 33.5, 33.5 / 2, 0.0, 0.0])
    # Braking (torque against the motion) keeps the full limit.
    np.testing.assert_allclose(torque_speed_limit(speeds, -1.0, *LIMITS), 33.5)
    blocks = unpack_command(pack_command(0.0, 30.0, 0.0, 10.0, 0.0))
    tau = hybrid_torque(blocks, np.zeros(16), np.full(16, 15.5), *LIMITS)
    np.testing.assert_allclose(tau, 33.5 / 2)


@pytest.mark.parametrize("field, index, value, words", [
    (0, 3, np.nan, "q_des for LR_shoulder is nan"),
    (4, 15, np.inf, "tau_ff for winch_4 is inf"),
    (2, 0, -1.0, "kp for LF_shoulder is -1.0"),
])
def test_bad_commands_are_refused(field, index, value, words):
    command = unpack_command(pack_command(0.0, 0.0, 10.0, 1.0, 0.0)).copy()
    command[field, index] = value
    with pytest.raises(ActuatorCommandError, match=words):
        check_command(command.reshape(-1))


def test_validator_refuses_gains_the_builtin_driver_cannot_apply():
    gains = np.concatenate([np.full(16, 150.0), np.full(16, 3.0)])
    validator = CommandValidator(gains)
    context = validator.CreateDefaultContext()
    good = pack_command(0.1, 0.0, 150.0, 3.0, 0.0)
    validator.get_input_port().FixValue(context, good)
    np.testing.assert_array_equal(validator.get_output_port().Eval(context), good)
    bad = unpack_command(good).copy()
    bad[3, 5] = 4.0
    validator.get_input_port().FixValue(context, bad.reshape(-1))
    with pytest.raises(ActuatorCommandError, match="kd = 4.0 for LR_knee differs"):
        validator.get_output_port().Eval(context)


def test_a1_actuator_system_applies_the_law():
    scenario = load_scenario(data="actuators: {driver: a1}")
    system = A1Actuator(scenario.actuators, 4 * 16, np.arange(16), 16 + np.arange(16))
    context = system.CreateDefaultContext()
    system.GetInputPort("held_command").FixValue(context, pack_command(0.2, 0.0, 50.0, 1.0,
                                                                       0.5))
    x = np.zeros(64)
    x[16:32] = 0.3
    system.GetInputPort("state").FixValue(context, x)
    np.testing.assert_allclose(system.get_output_port().Eval(context), 0.5 + 50 * 0.2 - 0.3)


def test_nan_command_stops_the_simulation_with_a_clear_error(scenario):
    builder = DiagramBuilder()
    station = builder.AddSystem(make_station(scenario))
    command = standing_command(scenario, 30.24)
    command[20] = np.nan
    source = builder.AddSystem(ConstantVectorSource(command))
    builder.Connect(source.get_output_port(), station.GetInputPort("tqbot.command"))
    simulator = Simulator(builder.Build())
    set_standing_state(station, simulator.get_mutable_context(), scenario)
    with pytest.raises(ActuatorCommandError, match="dq_des for LR_hip is nan"):
        simulator.AdvanceTo(0.01)


def test_latency_delays_the_command_by_whole_control_periods():
    scenario = load_scenario(data="actuators: {driver: a1, latency_ticks: 3}")
    builder = DiagramBuilder()
    station = builder.AddSystem(make_station(scenario))
    command = standing_command(scenario, 30.24)
    source = builder.AddSystem(ConstantVectorSource(command))
    builder.Connect(source.get_output_port(), station.GetInputPort("tqbot.command"))
    simulator = Simulator(builder.Build())
    context = simulator.get_mutable_context()
    set_standing_state(station, context, scenario)
    hold = station.GetSubsystemByName("command_hold")
    plant = get_plant(station)
    assert plant is not None
    # Change the command after the standing hold was set: the hold outputs it 3 ticks later.
    changed = command.copy()
    changed[64] = 1.0
    source.get_mutable_source_value(source.GetMyMutableContextFromRoot(context)) \
        .SetFromVector(changed)
    period = 1.0 / 300.0
    seen = []
    for tick in range(5):
        simulator.AdvanceTo(tick * period + 1e-6)
        seen.append(hold.get_output_port().Eval(hold.GetMyContextFromRoot(context))[64])
    assert seen[:3] == pytest.approx([command[64]] * 3)
    assert seen[3] == 1.0
