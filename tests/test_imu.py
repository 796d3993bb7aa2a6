import numpy as np
import pytest
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RollPitchYaw, RotationMatrix
from pydrake.multibody.math import SpatialVelocity

from tqbot_drake.imu import GRAVITY_W, ImuSensor
from tqbot_drake.scenario import load_scenario


def sample(sensor, context, n):
    """Runs n samples of the sensor alone; returns the outputs of each."""
    out = []
    for _ in range(n):
        context.SetDiscreteState(sensor.EvalUniquePeriodicDiscreteUpdate(context))
        out.append(np.concatenate([sensor.GetOutputPort(name).Eval(context) for name in
                                   ("attitude", "angular_velocity", "acceleration")]))
    return np.array(out)


def make(scenario, attitude, omega, accel, seed=0):
    """The sensor alone, its true motion fixed: attitude q_WB, ω_W, and the proper
    acceleration it should read when level (a_W = accel + g_W)."""
    sensor = ImuSensor(scenario.imu, 300.0, seed)
    context = sensor.CreateDefaultContext()
    sensor.GetInputPort("true_motion").FixValue(
        context, np.concatenate([attitude, omega, np.asarray(accel) + GRAVITY_W]))
    return sensor, context


def test_at_rest_reads_identity_and_plus_g_within_noise(scenario):
    sensor, context = make(scenario, [1, 0, 0, 0], [0, 0, 0], -GRAVITY_W)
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
    sensor, context = make(scenario, [1, 0, 0, 0], [100.0, -100.0, 1.0], [200.0, 0, -200.0])
    out = sample(sensor, context, 3)
    assert np.allclose(out[:, 4:6], [np.radians(2000), -np.radians(2000)])
    assert np.allclose(out[:, [7, 9]], [8 * 9.80665, -8 * 9.80665])
    assert np.all(np.abs(out[:, 6] - 1.0) < 0.05)


def test_same_seed_same_readings_other_seed_other_readings(scenario):
    a = sample(*make(scenario, [1, 0, 0, 0], [0, 0, 0], -GRAVITY_W, seed=3), 20)
    b = sample(*make(scenario, [1, 0, 0, 0], [0, 0, 0], -GRAVITY_W, seed=3), 20)
    c = sample(*make(scenario, [1, 0, 0, 0], [0, 0, 0], -GRAVITY_W, seed=4), 20)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)


NOISE_FREE = """imu: {gyro_noise_density: 0, gyro_bias_random_walk: 0,
  gyro_initial_bias: 0, accel_noise_density: 0, accel_bias_random_walk: 0,
  accel_initial_bias: 0, attitude_noise: 0}"""


def test_noise_free_imu_is_exact_in_the_body_frame():
    scenario = load_scenario(data=NOISE_FREE)
    q = np.array([np.cos(0.2), 0.1, np.sin(0.2), -0.3])
    q /= np.linalg.norm(q)
    omega_W, a_W = np.array([0.1, 0.2, 0.3]), np.array([1.0, 2.0, 3.0])
    sensor = ImuSensor(scenario.imu, 300.0, 0)
    context = sensor.CreateDefaultContext()
    sensor.GetInputPort("true_motion").FixValue(context, np.concatenate([q, omega_W, a_W]))
    out = sample(sensor, context, 2)
    R_WB = RotationMatrix(Quaternion(q)).matrix()
    np.testing.assert_allclose(out[-1], [*q, *(R_WB.T @ omega_W), *(R_WB.T @ (a_W - GRAVITY_W))],
                               atol=1e-14)


def test_station_imu_matches_drakes_gyroscope_and_accelerometer():
    """The fast path (state and v̇ selected by C++ gains, rotated in the sensor) reads what
    Drake's own Gyroscope and Accelerometer read on the tumbling, accelerating robot."""
    from pydrake.math import RigidTransform
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.sensors import Accelerometer, Gyroscope

    from tqbot_drake.imu import add_imu
    from tqbot_drake.station import add_plant

    scenario = load_scenario(data=NOISE_FREE)
    builder = DiagramBuilder()
    plant, _, instance = add_plant(builder, scenario)
    body = plant.GetBodyByName("middle", instance)
    imu = add_imu(builder, plant, body, scenario.imu, 1000.0, 0)
    gyro = builder.AddSystem(Gyroscope(body, RigidTransform()))
    accel = builder.AddSystem(Accelerometer(body, RigidTransform(), GRAVITY_W))
    for sensor in (gyro, accel):
        builder.Connect(plant.get_body_poses_output_port(), sensor.GetInputPort("body_poses"))
        builder.Connect(plant.get_body_spatial_velocities_output_port(),
                        sensor.GetInputPort("body_spatial_velocities"))
    builder.Connect(plant.get_body_spatial_accelerations_output_port(),
                    accel.GetInputPort("body_spatial_accelerations"))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    plant_context = plant.GetMyContextFromRoot(context)
    plant.SetFreeBodyPose(plant_context, body, RigidTransform(
        RotationMatrix(RollPitchYaw(0.3, -0.2, 0.5)), [0, 0, 0.25]))
    plant.SetFreeBodySpatialVelocity(plant_context, body,
                                     SpatialVelocity([1.0, -2.0, 0.5], [0.3, 0.0, 1.0]))
    simulator.AdvanceTo(0.2)  # tumbled onto the ground
    # A sample taken now, next to Drake's sensors evaluated now (same context).
    imu_context = imu.GetMyContextFromRoot(context)
    reading = imu.EvalUniquePeriodicDiscreteUpdate(imu_context).get_vector().value()
    expected_gyro = gyro.get_output_port().Eval(gyro.GetMyContextFromRoot(context))
    expected_accel = accel.get_output_port().Eval(accel.GetMyContextFromRoot(context))
    np.testing.assert_allclose(reading[4:7], expected_gyro, atol=1e-12)
    np.testing.assert_allclose(reading[7:10], expected_accel, atol=1e-9)
    pose = plant.EvalBodyPoseInWorld(plant_context, body)
    np.testing.assert_allclose(reading[:4], pose.rotation().ToQuaternion().wxyz(), atol=1e-12)
    # Tumbling and pushed by the ground: the comparison could fail.
    assert np.linalg.norm(expected_gyro) > 1.0 and np.linalg.norm(expected_accel) > 2.0
