import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder

from tqbot_drake.leg_kinematics import (
    LEG_NAMES,
    ControllerJointMap,
    LegInverseKinematics,
    LegLengths,
    UnreachableFootTarget,
    dh_chain_transforms,
    dh_forward,
    dh_inverse,
    foot_jacobian,
    forward_kinematics,
    inverse_kinematics,
    standing_foot_positions,
)
from tqbot_drake.model import MODEL_NAME, hip_frame_offsets
from tqbot_drake.station import add_plant

LENGTHS = LegLengths(0.08, 0.25, 0.25)


def random_backward_knee_angles(rng, n):
    q = np.empty((n, 4, 3))
    q[..., 0] = rng.uniform(-1.2, 1.2, (n, 4))
    q[..., 1] = rng.uniform(-2.5, 2.5, (n, 4))
    q[..., 2] = rng.uniform(-2.9, -0.05, (n, 4))  # backward knee: sin θ3 < 0
    return q


def test_fk_ik_round_trip_1000_targets_per_leg():
    rng = np.random.default_rng(1)
    q = random_backward_knee_angles(rng, 1000)
    targets = forward_kinematics(q, LENGTHS)
    q_ik = inverse_kinematics(targets, LENGTHS)
    assert np.max(np.abs(forward_kinematics(q_ik, LENGTHS) - targets)) < 1e-9
    # The IK picks the branch with the foot below the shoulder axis (a > 0 in SPEC §3); there
    # it returns the very angles, so the backward-knee branch is unique.
    below = LENGTHS.l2 * np.cos(q[..., 1]) + LENGTHS.l3 * np.cos(q[..., 1] + q[..., 2]) > 1e-3
    assert below.sum() > 1000
    assert np.max(np.abs(q_ik - q)[below]) < 1e-9


def test_fk_is_the_product_of_the_dh_link_transforms():
    rng = np.random.default_rng(2)
    for theta in rng.uniform(-np.pi, np.pi, (50, 3)):
        T = np.eye(4)
        for link in dh_chain_transforms(theta, LENGTHS):
            T = T @ link
        np.testing.assert_allclose(dh_forward(theta, LENGTHS), T[:3, 3], atol=1e-12)


def test_dh_inverse_uses_the_corrected_formulas():
    # SPEC §3: −s1·px + c1·py = l1 at the solution (the thesis printed c1·px).
    p = np.array([0.3, 0.12, -0.1])
    theta = dh_inverse(p, LENGTHS)
    s1, c1 = np.sin(theta[0]), np.cos(theta[0])
    assert -s1 * p[0] + c1 * p[1] == pytest.approx(LENGTHS.l1)
    np.testing.assert_allclose(dh_forward(theta, LENGTHS), p, atol=1e-12)


def test_fk_matches_drakes_kinematics_of_the_model(scenario):
    builder = DiagramBuilder()
    plant, _, instance = add_plant(builder, scenario)
    context = plant.CreateDefaultContext()
    offsets = hip_frame_offsets(scenario)
    lengths = LegLengths.from_scenario(scenario.robot.leg)
    rng = np.random.default_rng(3)
    for q in random_backward_knee_angles(rng, 20):
        for leg, name in enumerate(LEG_NAMES):
            for joint, value in zip(("shoulder", "hip", "knee"), q[leg]):
                plant.GetJointByName(f"{name}_{joint}", instance).set_angle(context, value)
        expected = forward_kinematics(q, lengths)
        for leg, name in enumerate(LEG_NAMES):
            segment = plant.GetBodyByName("front" if name.endswith("F") else "rear", instance)
            foot = plant.GetBodyByName(f"{name}_foot", instance)
            X_SF = plant.CalcRelativeTransform(context, segment.body_frame(), foot.body_frame())
            np.testing.assert_allclose(X_SF.translation() - offsets[leg], expected[leg],
                                       atol=1e-12)


def test_jacobian_matches_finite_differences():
    rng = np.random.default_rng(4)
    q = random_backward_knee_angles(rng, 1)[0]
    J = foot_jacobian(q, LENGTHS)
    eps = 1e-6
    for k in range(3):
        dq = np.zeros((4, 3))
        dq[:, k] = eps
        numeric = (forward_kinematics(q + dq, LENGTHS) - forward_kinematics(q - dq, LENGTHS))
        np.testing.assert_allclose(J[:, :, k], numeric / (2 * eps), atol=1e-8)


def test_right_legs_mirror_left_legs():
    q = np.array([[0.2, 0.5, -1.0]] * 4)
    q[2:, 0] *= -1  # right shoulders: mirrored angle
    p = forward_kinematics(q, LENGTHS)
    np.testing.assert_allclose(p[2], p[0] * [1, -1, 1], atol=1e-15)
    np.testing.assert_allclose(p[3], p[1] * [1, -1, 1], atol=1e-15)


@pytest.mark.parametrize("leg, target, words", [
    (2, [0.0, -0.08, -0.7], "RF.*0.2000 m beyond the leg's reach"),
    (1, [0.0, 0.02, 0.0], "LR.*inside the shoulder-hip offset"),
    (3, [np.nan, 0.0, -0.3], "RR.*not finite"),
])
def test_unreachable_targets_raise_naming_the_leg(leg, target, words):
    targets = standing_foot_positions(LENGTHS, 0.38)
    targets[leg] = target
    with pytest.raises(UnreachableFootTarget, match=words):
        inverse_kinematics(targets, LENGTHS)


def test_a_leg_that_cannot_fold_refuses_targets_too_close():
    unequal = LegLengths(0.08, 0.25, 0.20)
    targets = standing_foot_positions(unequal, 0.38)
    targets[0] = [0.0, 0.08, -0.02]
    with pytest.raises(UnreachableFootTarget, match="LF.*0.0300 m closer than the leg can fold"):
        inverse_kinematics(targets, unequal)


def test_controller_map_zero_is_the_standing_pose_and_signs_are_explicit(scenario):
    joint_map = ControllerJointMap.from_scenario(scenario)
    lengths = LegLengths.from_scenario(scenario.robot.leg)
    feet = forward_kinematics(joint_map.to_model(np.zeros((4, 3))), lengths)
    np.testing.assert_allclose(feet[:, 2], -scenario.stand.leg_height, atol=1e-12)
    np.testing.assert_allclose(feet[:, 0], 0.0, atol=1e-12)
    # A positive controller hip angle swings every foot forward (+x); a positive shoulder
    # angle moves every foot outward.
    theta = np.zeros((4, 3))
    theta[:, 1] = 0.1
    assert np.all(forward_kinematics(joint_map.to_model(theta), lengths)[:, 0] > 0.01)
    theta = np.zeros((4, 3))
    theta[:, 0] = 0.1
    lateral = forward_kinematics(joint_map.to_model(theta), lengths)[:, 1] - feet[:, 1]
    assert np.all(lateral * np.array([1, 1, -1, -1]) > 0.01)
    rng = np.random.default_rng(5)
    theta = rng.normal(size=(4, 3))
    np.testing.assert_allclose(joint_map.to_controller(joint_map.to_model(theta)), theta)
    order = np.arange(12.0)
    np.testing.assert_array_equal(
        ControllerJointMap.to_joint_major(ControllerJointMap.from_joint_major(order)), order)
    assert ControllerJointMap.from_joint_major(order)[1, 2] == 9  # LR knee


def test_leg_inverse_kinematics_system(scenario):
    lengths = LegLengths.from_scenario(scenario.robot.leg)
    system = LegInverseKinematics(lengths)
    context = system.CreateDefaultContext()
    targets = standing_foot_positions(lengths, 0.36) + [0.03, 0.0, 0.0]
    system.get_input_port().FixValue(context, targets.reshape(12))
    q = system.get_output_port().Eval(context).reshape(4, 3)
    np.testing.assert_allclose(forward_kinematics(q, lengths), targets, atol=1e-12)
    targets[1, 2] = -0.9
    system.get_input_port().FixValue(context, targets.reshape(12))
    with pytest.raises(UnreachableFootTarget, match="LR"):
        system.get_output_port().Eval(context)


def test_model_name_is_stable():
    assert MODEL_NAME == "tqbot"
