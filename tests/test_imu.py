import numpy as np
import pytest
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RollPitchYaw, RotationMatrix
from pydrake.multibody.math import SpatialVelocity

from tqbot_drake.imu import GRAVITY_W, ImuSensor
from tqbot_drake.scenario import load_scenario


def sample(sensor, context, n, velocity=None):
    """Runs n samples of the sensor alone; returns the outputs of each. With `velocity` (a
    function of the sample index giving v_W), the true motion's velocity moves between
    samples."""
    out = []
    for k in range(n):
        if velocity is not None:
            motion = sensor.GetInputPort("true_motion").Eval(context).copy()
            motion[7:] = velocity(k)
            sensor.GetInputPort("true_motion").FixValue(context, motion)
        context.SetDiscreteState(sensor.EvalUniquePeriodicDiscreteUpdate(context))
        out.append(np.concatenate([sensor.GetOutputPort(name).Eval(context) for name in
                                   ("attitude", "angular_velocity", "acceleration")]))
    return np.array(out)


def make(scenario, attitude, omega, seed=0, rate=300.0):
    """The sensor alone at `rate`, its true motion fixed: attitude q_WB, ω_W, at rest."""
    sensor = ImuSensor(scenario.imu, rate, seed)
    context = sensor.CreateDefaultContext()
    sensor.GetInputPort("true_motion").FixValue(
        context, np.concatenate([attitude, omega, np.zeros(3)]))
    return sensor, context


def test_at_rest_reads_identity_and_plus_g_within_noise(scenario):
    sensor, context = make(scenario, [1, 0, 0, 0], [0, 0, 0])
    out = sample(sensor, context, 600)
    imu = scenario.imu
    # Attitude: identity within 4 σ of the 0.1° attitude noise.
    tilt = 2 * np.arccos(np.clip(out[:, 0], -1, 1))
    assert np.max(tilt) < 4 * np.sqrt(3) * imu.attitude_noise
    # Means are the biases (initial draw + slow walk); spreads are the white noise.
    white_accel = imu.accel_noise_density * np.sqrt(300)
    assert np.mean(out[:, 9]) == pytest.approx(9.81, abs=4 * imu.accel_initial_bias + 0.01)
    assert np.std(out[:, 7]) == pytest.approx(white_accel, rel=0.2)
    assert np.abs(np.mean(out[:, 4:7], axis=0)).max() < 4 * imu.gyro_initial_bias + 1e-3


def test_saturation_at_2000_deg_s_and_8_g(scenario):
    sensor, context = make(scenario, [1, 0, 0, 0], [100.0, -100.0, 1.0])
    # a_W = (200, 0, −190.19) m/s² (f = a − g = (200, 0, −180.38)) from the velocity change.
    accel = np.array([200.0, 0.0, -190.19])
    out = sample(sensor, context, 3, velocity=lambda k: accel * k / 300.0)
    assert np.allclose(out[:, 4:6], [np.radians(2000), -np.radians(2000)])
    assert np.allclose(out[1:, [7, 9]], [8 * 9.80665, -8 * 9.80665])
    assert np.all(np.abs(out[:, 6] - 1.0) < 0.05)


def test_same_seed_same_readings_other_seed_other_readings(scenario):
    a = sample(*make(scenario, [1, 0, 0, 0], [0, 0, 0], seed=3), 20)
    b = sample(*make(scenario, [1, 0, 0, 0], [0, 0, 0], seed=3), 20)
    c = sample(*make(scenario, [1, 0, 0, 0], [0, 0, 0], seed=4), 20)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)


NOISE_FREE = """imu: {gyro_noise_density: 0, gyro_bias_random_walk: 0,
  gyro_initial_bias: 0, accel_noise_density: 0, accel_bias_random_walk: 0,
  accel_initial_bias: 0, attitude_noise: 0}"""


def test_noise_free_imu_is_exact_in_the_body_frame():
    """Rate and proper acceleration (from the velocity change) rotated into the body frame; the
    first sample, with no previous velocity, reads gravity alone."""
    scenario = load_scenario(data=NOISE_FREE)
    q = np.array([np.cos(0.2), 0.1, np.sin(0.2), -0.3])
    q /= np.linalg.norm(q)
    omega_W, a_W = np.array([0.1, 0.2, 0.3]), np.array([1.0, 2.0, 3.0])
    sensor, context = make(scenario, q, omega_W)
    out = sample(sensor, context, 3, velocity=lambda k: np.array([4.0, 0, 0]) + a_W * k / 300)
    R_WB = RotationMatrix(Quaternion(q)).matrix()
    np.testing.assert_allclose(out[0, 7:], R_WB.T @ -GRAVITY_W, atol=1e-12)
    for row in out[1:]:
        np.testing.assert_allclose(row, [*q, *(R_WB.T @ omega_W), *(R_WB.T @ (a_W - GRAVITY_W))],
                                   atol=1e-12)


def test_station_imu_reads_a_pushed_tumbling_body_exactly():
    """A free body in gravity under a constant world force F spins torque-free about a
    principal axis (ω_W constant) while its origin, the centre of mass, accelerates at
    g + F/m. The 300 Hz IMU on the 1 ms plant reads ω_B = R_BW ω_W and f_B = R_BW F/m at
    every sample, although the samples see 3 or 4 plant steps apart: the step-time
    bookkeeping could fail this (it does, by 4 %, if the sensor is not told the plant's
    step)."""
    from pydrake.common.value import AbstractValue
    from pydrake.math import RigidTransform
    from pydrake.multibody.math import SpatialForce
    from pydrake.multibody.plant import (
        AddMultibodyPlant,
        ExternallyAppliedSpatialForce,
        MultibodyPlantConfig,
    )
    from pydrake.multibody.tree import SpatialInertia
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import ConstantValueSource

    from tqbot_drake.imu import add_imu

    scenario = load_scenario(data=NOISE_FREE)
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(MultibodyPlantConfig(time_step=1e-3), builder)
    mass = 2.0
    body = plant.AddRigidBody("box", SpatialInertia.SolidBoxWithMass(mass, 0.3, 0.2, 0.1))
    plant.Finalize()
    force = ExternallyAppliedSpatialForce()
    force.body_index = body.index()
    force.p_BoBq_B = np.zeros(3)
    F_W = np.array([3.0, -1.0, 25.0])
    force.F_Bq_W = SpatialForce(np.zeros(3), F_W)
    push = builder.AddSystem(ConstantValueSource(AbstractValue.Make([force])))
    builder.Connect(push.get_output_port(), plant.get_applied_spatial_force_input_port())
    imu = add_imu(builder, plant, body, scenario.imu, 300.0, 0)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    plant_context = plant.GetMyContextFromRoot(context)
    R0 = RotationMatrix(RollPitchYaw(0.3, -0.2, 0.5))
    plant.SetFreeBodyPose(plant_context, body, RigidTransform(R0, [0, 0, 2.0]))
    omega_W = R0.matrix() @ [0.0, 0.0, 2.0]  # about a principal axis: stays constant
    plant.SetFreeBodySpatialVelocity(plant_context, body,
                                     SpatialVelocity(omega_W, [0.3, 0.0, 1.0]))
    imu_context = imu.GetMyContextFromRoot(context)
    for k in range(1, 12):  # samples at k/300 s, then compare with the state they saw
        simulator.AdvanceTo(k / 300.0 + 1e-6)
        reading = imu.get_output_port(2).Eval(imu_context)
        rate = imu.get_output_port(1).Eval(imu_context)
        attitude = imu.get_output_port(0).Eval(imu_context)
        R_WB = RotationMatrix(Quaternion(attitude)).matrix()
        np.testing.assert_allclose(rate, R_WB.T @ omega_W, atol=1e-9)
        np.testing.assert_allclose(reading, R_WB.T @ (F_W / mass), atol=1e-9)


def test_noise_rows_are_the_per_sample_draws_across_blocks():
    """`ImuNoise.rows` (the fast loop's normals of a stretch of samples) is the per-sample
    `noise(tick)` stacked, across the draw blocks' edges."""
    from tqbot_drake.imu import _BLOCK, ImuNoise
    one, rows = ImuNoise(7), ImuNoise(7)
    for tick, count in [(0, 0), (0, 6), (_BLOCK - 4, 10), (2 * _BLOCK - 1, 1),
                        (5000, 3 * _BLOCK)]:
        expected = (np.stack([one(tick + i) for i in range(count)]) if count
                    else np.zeros((0, 15)))
        np.testing.assert_array_equal(rows.rows(tick, count), expected)
