"""The fast loop (`tqbot_drake.fast_loop`) against the Diagrams it stands in for: the same
kernels in the same order give the same set-points and motor commands, tick by tick."""

import numpy as np
import pytest

from tqbot_drake.controller import gait_schedule, make_controller
from tqbot_drake.cpg import load_gait
from tqbot_drake.fast_loop import FastController, event_times
from tqbot_drake.scenario import load_scenario


def _drake_and_fast(scenario, schedule, seconds, feedback_at):
    """Each tick's (Drake, fast) command and set-points, with the feedback input set to
    ``feedback_at(k)`` before advancing to tick k."""
    from pydrake.systems.analysis import Simulator
    controller = make_controller(scenario, schedule)
    simulator = Simulator(controller)
    context = simulator.get_mutable_context()
    cpg = controller.GetSubsystemByName("cpg")
    cpg.SetSoftStart(cpg.GetMyMutableContextFromRoot(context))
    controller.GetInputPort("imu.attitude").FixValue(context, [1.0, 0.0, 0.0, 0.0])
    controller.GetInputPort("imu.angular_velocity").FixValue(context, np.zeros(3))
    feedback_port = controller.GetInputPort("feedback")
    swing_port = controller.GetInputPort("swing_feedback")
    fast = FastController(scenario, schedule)
    fast.soft_start()
    simulator.Initialize()
    period = 1.0 / scenario.rates.control_rate_hz
    rows = []
    times = event_times(period, 0.0, seconds)
    for k, t in enumerate(times):
        feedback = feedback_at(k)
        feedback_port.FixValue(context, feedback[:45])
        swing_port.FixValue(context, feedback[45:])
        if k:
            # Drake runs the events at t_{k-1} at the start of this advance, with the input
            # as it is now (they are left pending by the advance that ended at t_{k-1}).
            simulator.AdvanceTo(t)
            fast.tick(times[k - 1], feedback)
        drake = controller.GetOutputPort("tqbot.command").Eval(context)
        setpoints = controller.GetOutputPort("setpoints").Eval(context)
        rows.append((drake.copy(), fast.command(t, feedback), setpoints.copy(),
                     fast.setpoints(t, feedback).copy()))
        if not scenario.robot.spine.model == "cables":
            np.testing.assert_allclose(
                fast.spine_joint_command(t, feedback),
                controller.GetOutputPort("spine.joint_command").Eval(context), atol=1e-9)
    return rows


@pytest.mark.parametrize("spine", ["cables", "joints"])
def test_fast_controller_matches_the_controller_diagram_tick_by_tick(spine):
    """3 s: a walk switching to a trot with flat-topped knees at 1.5 s, with a feedback that
    changes every 0.1 s (offsets, amplitudes, phases, the swing offsets and amplitudes; and the
    spine posture through it): every command entry and set-point within 1e-9 of the Diagram's
    at every one of the 900 ticks."""
    scenario = load_scenario(data=f"robot: {{spine: {{model: {spine}}}}}")
    schedule = [(0.0, load_gait("walk")), (1.5, load_gait("trot").with_flat_top({"knee": 3.0}))]
    rng = np.random.default_rng(5)
    changes = [0.05 * rng.standard_normal(75) for _ in range(31)]
    rows = _drake_and_fast(scenario, schedule, 3.0, lambda k: changes[k // 30])
    assert len(rows) == 900
    worst_command = max(np.abs(d - f).max() for d, f, _, _ in rows)
    worst_setpoint = max(np.abs(d - f).max() for _, _, d, f in rows)
    assert worst_command <= 1e-9 and worst_setpoint <= 1e-9, (worst_command, worst_setpoint)
    # The comparison is not vacuous: the commands moved, and the winches followed the spine.
    commands = np.array([d for d, _, _, _ in rows])
    assert np.ptp(commands[:, :12], axis=0).min() > 0.05
    if spine == "cables":
        assert np.ptp(commands[:, 12:16], axis=0).min() > 0.01


def test_event_times_are_drakes_k_times_period():
    times = event_times(1.0 / 300, 0.0, 0.02)
    assert times == [k * (1.0 / 300) for k in range(6)]
    assert event_times(0.001, 0.005, 0.007) == [0.005, 0.006]
    assert gait_schedule("trot")[0][0] == 0.0


@pytest.mark.parametrize("gait, spine", [("trot", "cables"), ("bound", "cables"),
                                         ("trot", "joints")])
def test_fast_walk_is_the_mujoco_walking_diagram_to_the_last_digit(gait, spine):
    """`fast_walk` (the fast loop) and `run_walk` through the MuJoCo station (the walking
    Diagram, with its loggers, IMU and contact monitor) run the same events in the same order
    on the same physics: 2 s of walking give equal series and metrics to 1e-12."""
    pytest.importorskip("mujoco")
    from tqbot_drake.fast_loop import fast_walk
    from tqbot_drake.station import make_meshcat
    from tqbot_drake.walking import run_walk
    scenario = load_scenario(
        data=f"physics: {{engine: mujoco}}\nrobot: {{spine: {{model: {spine}}}}}")
    diagram = run_walk(scenario, gait, duration=2.0, meshcat=make_meshcat())  # the Diagram
    fast = fast_walk(scenario, gait, duration=2.0)
    assert len(fast.times) == len(diagram.times) == 101
    np.testing.assert_allclose(fast.base_positions, diagram.base_positions, atol=1e-12)
    np.testing.assert_allclose(fast.setpoints, diagram.setpoints, atol=1e-12)
    np.testing.assert_allclose(fast.stance_weight, diagram.stance_weight, atol=1e-12)
    for key, value in diagram.summary().items():
        if key != "realtime_factor":
            assert fast.summary()[key] == pytest.approx(value, abs=1e-12), key
    assert diagram.travel_distance_m > 0.1


@pytest.mark.parametrize("spine", ["cables", "joints"])
def test_fused_control_tick_is_command_then_tick(spine):
    """`command_and_tick` (one compiled call) gives the command and the state of `command`
    followed by `tick`, exactly."""
    scenario = load_scenario(data=f"robot: {{spine: {{model: {spine}}}}}")
    schedule = [(0.0, load_gait("walk")), (0.5, load_gait("trot"))]
    a, b = FastController(scenario, schedule), FastController(scenario, schedule)
    a.soft_start(), b.soft_start()
    rng = np.random.default_rng(2)
    for k in range(300):
        t = k / 300
        feedback = 0.05 * rng.standard_normal(75)
        expected = a.command(t, feedback).copy()
        a.tick(t, feedback)
        np.testing.assert_array_equal(b.command_and_tick(t, feedback), expected)
        np.testing.assert_array_equal(b.cpg, a.cpg)
        if spine == "cables":
            np.testing.assert_array_equal(b.statics, a.statics)


def test_fast_walk_on_drake_is_the_walking_diagram_to_the_last_digit():
    """physics.loop: fast on Drake (`DrakeFastWalker`: the station Diagram alone, the
    controller's kernels called directly) against the walking Diagram: the same 2 s trot."""
    from tqbot_drake.fast_loop import fast_walk
    from tqbot_drake.walking import run_walk
    scenario = load_scenario()
    diagram = run_walk(scenario, "trot", duration=2.0)
    fast = fast_walk(scenario, "trot", duration=2.0)
    np.testing.assert_array_equal(fast.base_positions, diagram.base_positions)
    np.testing.assert_array_equal(fast.setpoints, diagram.setpoints)
    assert fast.summary()["stability_value"] == diagram.summary()["stability_value"]
