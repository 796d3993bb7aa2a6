import itertools
import math

import numpy as np
import pytest
from pydrake.math import RotationMatrix
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import DiagramBuilder

from tqbot_drake.model import SPINE_JOINTS
from tqbot_drake.scenario import load_scenario
from tqbot_drake.spine_statics import (
    SpineCableStatics,
    SpineGeometry,
    SpineStaticsError,
    closure_margin,
    closure_margin_grid,
    passive_spring_torque,
    rear_posture,
    solve_spine_statics,
    spine_posture,
    spine_rotation,
    tension_distribution,
    wire_structure_matrix,
)
from tqbot_drake.station import add_plant

DEG = math.pi / 180


def _hand_geometry(d=0.16, e=0.08, b=0.1, h=0.05):
    # Top wires from (−d, ±b, h) to U = (e, 0, h); bottom wires straight along x at z = −h.
    outlets = np.array([[-d, b, h], [-d, -b, h], [-d, b, -h], [-d, -b, -h]])
    attachments = np.array([[e, 0, h], [e, 0, h], [e, b, -h], [e, -b, -h]])
    return SpineGeometry(outlets, attachments)


def test_structure_matrix_and_tensions_match_the_hand_computed_neutral_case():
    d, e, b, h = 0.16, 0.08, 0.1, 0.05
    W = wire_structure_matrix(_hand_geometry(d, e, b, h), np.zeros(3))
    L = math.hypot(e + d, b)
    # By hand: w1 = A1 × p1 = (h·b, h·(e+d), −b·e)/L, w3 = A3 × x̂ = (0, −h, −b); 2, 4 mirrored.
    expected = np.array([[h * b / L, -h * b / L, 0, 0],
                         [h * (e + d) / L, h * (e + d) / L, -h, -h],
                         [-b * e / L, b * e / L, -b, b]])
    np.testing.assert_allclose(W, expected, atol=1e-15)
    tensions = tension_distribution(W, 100.0)
    # Mirrored wires carry equal tension; the y row gives τ3 = τ1·(e+d)/L.
    assert tensions[0] == pytest.approx(tensions[1], rel=1e-12)
    assert tensions[2] == pytest.approx(tensions[3], rel=1e-12)
    assert tensions[2] == pytest.approx(tensions[0] * (e + d) / L, rel=1e-12)
    np.testing.assert_allclose(W @ tensions, 0.0, atol=1e-10)


def test_rotation_convention_is_y_x_z_and_round_trips():
    rng = np.random.default_rng(0)
    for roll, pitch, yaw in rng.uniform(-0.6, 0.6, size=(50, 3)):
        R = (RotationMatrix.MakeYRotation(pitch) @ RotationMatrix.MakeXRotation(roll)
             @ RotationMatrix.MakeZRotation(yaw)).matrix()
        np.testing.assert_allclose(spine_rotation([roll, pitch, yaw]), R, atol=1e-14)
        np.testing.assert_allclose(spine_posture(R), [roll, pitch, yaw], atol=1e-12)


def _plant_with_front_posture(scenario, roll, pitch, yaw):
    """The robot's plant and a context with the front spine joint at (roll, pitch, yaw)."""
    plant, _, _ = add_plant(DiagramBuilder(), scenario)
    context = plant.CreateDefaultContext()
    for name, angle in zip(("front_spine_roll", "front_spine_pitch", "front_spine_yaw"),
                           (roll, pitch, yaw)):
        plant.GetJointByName(name).set_angle(context, angle)
    return plant, context


def test_rotation_matches_the_models_spine_joints(scenario):
    roll, pitch, yaw = 0.2, -0.3, 0.15
    plant, context = _plant_with_front_posture(scenario, roll, pitch, yaw)
    X_MF = plant.GetFrameByName("front").CalcPose(context, plant.GetFrameByName("middle"))
    np.testing.assert_allclose(X_MF.rotation().matrix(), spine_rotation([roll, pitch, yaw]),
                               atol=1e-12)


def test_rear_posture_mirrors_in_config_1_and_twists_in_config_2():
    p = np.array([0.2, 0.1, -0.15])
    np.testing.assert_allclose(rear_posture(p, 1), [0.2, -0.1, 0.15], atol=1e-12)
    for axis in range(3):
        single = np.zeros(3)
        single[axis] = 0.3
        np.testing.assert_allclose(rear_posture(single, 2), -single, atol=1e-12)
    with pytest.raises(ValueError, match="configuration"):
        rear_posture(p, 3)


@pytest.mark.parametrize("configuration", [1, 2])
def test_vector_closure_holds_over_the_workspace(configuration):
    scenario = load_scenario(data=f"robot: {{spine: {{configuration: {configuration}}}}}")
    geometry = SpineGeometry.from_scenario(scenario)
    for axis in range(3):
        postures = np.zeros((41, 3))
        postures[:, axis] = np.linspace(-20, 20, 41) * DEG
        assert closure_margin_grid(geometry, postures).min() >= 1 / 3
    cube = np.array(list(itertools.product(np.linspace(-12, 12, 7) * DEG, repeat=3)))
    assert closure_margin_grid(geometry, cube).min() >= 1 / 3


def test_bad_geometries_fail_vector_closure():
    # Every wire above Σ0: all pull the front segment's top backward, so none can balance the
    # others in pitch — no positive β solves W·β = 0.
    above = SpineGeometry(np.array([[-0.16, 0.144, 0.04], [-0.16, -0.144, 0.04],
                                    [-0.16, 0.078, 0.06], [-0.16, -0.078, 0.06]]),
                          np.array([[0.082, 0.0, 0.089], [0.082, 0.0, 0.089],
                                    [0.082, 0.078, 0.06], [0.082, -0.078, 0.06]]))
    assert closure_margin(wire_structure_matrix(above, np.zeros(3))) < 0
    with pytest.raises(SpineStaticsError, match=r"outside vector closure"):
        solve_spine_statics(np.array([0.1, 0, 0]), above, 1e5, 0.01, 0.015)
    # All four wires in one plane through Σ0 cannot resist a torque about its normal.
    planar = SpineGeometry(np.array([[-0.1, 0.1, 0], [-0.1, -0.1, 0], [-0.1, 0.05, 0],
                                     [-0.1, -0.05, 0]]),
                           np.array([[0.1, 0.05, 0], [0.1, -0.05, 0], [0.1, 0.1, 0],
                                     [0.1, -0.1, 0]]))
    assert closure_margin(wire_structure_matrix(planar, np.zeros(3))) == -math.inf
    with pytest.raises(SpineStaticsError):
        solve_spine_statics(np.zeros(3), planar, 1e5, 0.01, 0.015)


def test_statics_balance_the_load_and_strain_the_tautest_wire_by_rho(scenario):
    geometry = SpineGeometry.from_scenario(scenario)
    k, rho, r_w = 1e5, 0.01, 0.015
    neutral = solve_spine_statics(np.zeros(3), geometry, k, rho, r_w)
    assert neutral.pretension_ratios.max() == pytest.approx(rho, rel=1e-12)
    assert neutral.tensions[0] == pytest.approx(neutral.tensions[1], rel=1e-12)
    assert neutral.tensions[2] == pytest.approx(neutral.tensions[3], rel=1e-12)
    posture = np.array([0.1, -0.2, 0.15])
    load = np.array([3.0, -5.0, 2.0])
    loaded = solve_spine_statics(posture, geometry, k, rho, r_w, load)
    np.testing.assert_allclose(loaded.W @ loaded.tensions, load, atol=1e-9)
    unloaded = solve_spine_statics(posture, geometry, k, rho, r_w)
    assert np.all(loaded.tensions >= unloaded.tensions - 1e-9)
    np.testing.assert_allclose(loaded.rest_lengths, loaded.lengths - loaded.tensions / k)
    np.testing.assert_allclose(loaded.winch_angles * r_w,
                               neutral.lengths - loaded.rest_lengths, atol=1e-15)


def test_passive_torque_maps_to_the_joint_springs(scenario):
    roll, pitch, yaw = 0.25, -0.2, 0.3
    plant, context = _plant_with_front_posture(scenario, roll, pitch, yaw)
    middle, front = plant.GetFrameByName("middle"), plant.GetFrameByName("front")
    J = plant.CalcJacobianAngularVelocity(context, JacobianWrtVariable.kV, front, middle,
                                          middle)
    columns = [plant.GetJointByName(n).velocity_start() for n in SPINE_JOINTS[:3]]
    K = (10.0, 20.0, 30.0)  # roll, pitch, yaw
    t = passive_spring_torque((roll, pitch, yaw), K)
    # Joint order pitch, roll, yaw: τ = Jᵀ t must equal −K·q.
    np.testing.assert_allclose(J[:, columns].T @ t, [-20.0 * pitch, -10.0 * roll, -30.0 * yaw],
                               atol=1e-12)


def _tick(system, context, desired):
    system.GetInputPort("desired_posture").FixValue(context, desired)
    context.SetDiscreteState(system.EvalUniquePeriodicDiscreteUpdate(context))


def test_spine_statics_system_limits_rate_refuses_nan_and_holds_outside_closure(scenario):
    system = SpineCableStatics(scenario)
    context = system.CreateDefaultContext()
    period = 1.0 / scenario.rates.control_rate_hz
    previous = system.GetOutputPort("posture").Eval(context).copy()
    target = np.array([0.3, -0.2, 0.25])
    for _ in range(150):
        _tick(system, context, target)
        posture = system.GetOutputPort("posture").Eval(context).copy()
        assert np.linalg.norm(posture - previous) / period <= 1.0 + 1e-9
        previous = posture
    np.testing.assert_allclose(previous, target, atol=1e-12)
    assert system.GetOutputPort("status").Eval(context)[0] == 0
    command = system.GetOutputPort("winch_command").Eval(context)
    statics = system.solve(target)
    np.testing.assert_allclose(command[:4], statics.winch_angles)
    np.testing.assert_array_equal(command[4:8], 0.0)  # holding: no winch rate
    np.testing.assert_allclose(command[8:16], [scenario.actuators.winch_kp] * 4
                               + [scenario.actuators.winch_kd] * 4)
    np.testing.assert_allclose(command[16:],
                               2 * scenario.robot.spine.winch_radius * statics.tensions)
    for bad in ([np.nan, 0, 0], [0, np.inf, 0]):
        with pytest.raises(ValueError, match="not finite"):
            _tick(system, context, bad)
    # Far outside the workspace the statics stop at the last posture they can hold.
    for _ in range(300):
        _tick(system, context, [1.4, 0.0, 0.0])
    held = system.GetOutputPort("posture").Eval(context).copy()
    assert system.GetOutputPort("status").Eval(context)[0] > 0
    _tick(system, context, [1.4, 0.0, 0.0])
    np.testing.assert_array_equal(system.GetOutputPort("posture").Eval(context), held)
    assert held[0] < 1.4
    system.solve(held)  # the held posture is valid


def test_system_load_is_springs_plus_gravity(scenario):
    from tqbot_drake.spine_statics import gravity_torque
    v = scenario.robot.spine.variant()
    load = (9.5, np.array([0.12, 0.01, -0.2]))
    system = SpineCableStatics(scenario, front_load=load)
    posture = np.array([0.2, -0.15, 0.1])
    expected = passive_spring_torque(posture, (v.stiffness_roll, v.stiffness_pitch,
                                               v.stiffness_yaw)) + gravity_torque(posture, *load)
    np.testing.assert_allclose(system.external_torque(posture), expected, atol=1e-12)
    statics = system.solve(posture)
    np.testing.assert_allclose(statics.W @ statics.tensions, expected, atol=1e-9)


def test_compiled_tick_applies_the_systems_own_load(scenario):
    """One tick toward a posture within the rate limit lands on it, with the winch angles and
    feed-forward of `solve` (springs and gravity), and winch rates of the angle change."""
    load = (9.5, np.array([0.12, 0.01, -0.2]))
    system = SpineCableStatics(scenario, front_load=load)
    context = system.CreateDefaultContext()
    before = system.GetOutputPort("winch_angles").Eval(context).copy()
    posture = np.array([0.002, -0.001, 0.0015])
    _tick(system, context, posture)
    statics = system.solve(posture)
    command = system.GetOutputPort("winch_command").Eval(context)
    np.testing.assert_allclose(system.GetOutputPort("posture").Eval(context), posture)
    np.testing.assert_allclose(command[:4], statics.winch_angles, atol=1e-12)
    np.testing.assert_allclose(command[4:8], (statics.winch_angles - before)
                               * scenario.rates.control_rate_hz, rtol=1e-9)
    np.testing.assert_allclose(command[16:], 2 * scenario.robot.spine.winch_radius
                               * statics.tensions, rtol=1e-12)
