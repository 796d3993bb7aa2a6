import numpy as np
import pytest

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
    sensor = ImuSensor(scenario.imu, 300.0, seed)
    context = sensor.CreateDefaultContext()
    sensor.GetInputPort("true_attitude").FixValue(context, attitude)
    sensor.GetInputPort("true_angular_velocity").FixValue(context, omega)
    sensor.GetInputPort("true_acceleration").FixValue(context, accel)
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


def test_noise_free_imu_is_exact():
    scenario = load_scenario(data="""imu: {gyro_noise_density: 0, gyro_bias_random_walk: 0,
      gyro_initial_bias: 0, accel_noise_density: 0, accel_bias_random_walk: 0,
      accel_initial_bias: 0, attitude_noise: 0}""")
    q = np.array([np.cos(0.2), 0, np.sin(0.2), 0])
    out = sample(*make(scenario, q, [0.1, 0.2, 0.3], [1.0, 2.0, 3.0]), 2)
    np.testing.assert_allclose(out[-1], [*q, 0.1, 0.2, 0.3, 1.0, 2.0, 3.0], atol=1e-15)
