"""The HFI-A9 inertial measurement unit (SPEC §1.2) as a sampled Drake system.

Measurement model (noise and bias figures are assumptions of the scenario's ``imu`` block):

* attitude q_WB (w, x, y, z) of the body, perturbed by a small random rotation of per-axis
  standard deviation ``attitude_noise``;
* angular velocity ω_B (in the body frame) + bias + white noise, saturated at ±gyro_range;
* proper acceleration f_B = R_BW (a_WB − g_W) (in the body frame; +g upward at rest) + bias +
  white noise, saturated at ±accel_range.

White noise of density σ has per-sample standard deviation σ·√rate; biases follow a random walk
of density σ_b (per-sample step σ_b/√rate) from an initial draw.

Randomness is a pure function of (seed, sample index): the same seed gives the same readings
whatever else the simulation does, and re-initialising a Context replays them.
"""

import numba
import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import EventStatus, LeafSystem
from pydrake.systems.primitives import MatrixGain
from pydrake.systems.sensors import Accelerometer, Gyroscope

GRAVITY_W = np.array([0.0, 0.0, -9.81])  # [m/s²], MultibodyPlant's default gravity
_BLOCK = 1024  # samples of noise drawn at once
# Discrete state layout.
_QUAT, _GYRO, _ACCEL, _GYRO_BIAS, _ACCEL_BIAS, _TICK = (slice(0, 4), slice(4, 7), slice(7, 10),
                                                      slice(10, 13), slice(13, 16), 16)


class ImuSensor(LeafSystem):
    """The IMU's measurement stage: noise, bias, saturation and sample-and-hold.

    .. pydrake_system::

        name: ImuSensor
        input_ports:
        - true_attitude
        - true_angular_velocity
        - true_acceleration
        output_ports:
        - attitude
        - angular_velocity
        - acceleration

    The inputs are the ideal quantities at the sensor, which `add_imu` takes from Drake's C++
    ``Gyroscope`` and ``Accelerometer`` systems and the plant's state (cheap to evaluate):
    ``true_attitude`` (4) q_WB [w, x, y, z], ``true_angular_velocity`` (3) ω_WB in B [rad/s],
    ``true_acceleration`` (3) proper acceleration in B [m/s²]. Outputs are held between
    samples: ``attitude`` (4), ``angular_velocity`` (3), ``acceleration`` (3).

    Args:
        imu: the scenario's `Imu` block.
        rate_hz: sampling rate.
        seed: the scenario's random seed.
    """

    def __init__(self, imu, rate_hz: float, seed: int):
        super().__init__()
        self._imu = imu
        self._seed = int(seed)
        self._gyro_white = imu.gyro_noise_density * np.sqrt(rate_hz)
        self._accel_white = imu.accel_noise_density * np.sqrt(rate_hz)
        self._gyro_walk = imu.gyro_bias_random_walk / np.sqrt(rate_hz)
        self._accel_walk = imu.accel_bias_random_walk / np.sqrt(rate_hz)
        self._params = np.array([self._gyro_walk, self._accel_walk, self._gyro_white,
                                 self._accel_white, imu.gyro_range, imu.accel_range,
                                 imu.attitude_noise])
        self._block_index, self._block = None, None
        self._true_attitude = self.DeclareVectorInputPort("true_attitude", 4)
        self._true_angular_velocity = self.DeclareVectorInputPort("true_angular_velocity", 3)
        self._true_acceleration = self.DeclareVectorInputPort("true_acceleration", 3)
        initial = np.zeros(17)
        initial[_QUAT] = [1, 0, 0, 0]
        initial[_ACCEL] = -GRAVITY_W
        bias = np.random.default_rng([self._seed, 0x1A9]).standard_normal(6)
        initial[_GYRO_BIAS] = imu.gyro_initial_bias * bias[:3]
        initial[_ACCEL_BIAS] = imu.accel_initial_bias * bias[3:]
        self._state = self.DeclareDiscreteState(initial)
        self.DeclarePeriodicDiscreteUpdateEvent(1.0 / rate_hz, 0.0, self._Sample)
        state_only = {self.xd_ticket()}
        for name, part in (("attitude", _QUAT), ("angular_velocity", _GYRO),
                           ("acceleration", _ACCEL)):
            self.DeclareVectorOutputPort(
                name, part.stop - part.start,
                lambda context, output, part=part: output.SetFromVector(
                    context.get_discrete_state(self._state).value()[part]),
                prerequisites_of_calc=state_only)

    def noise(self, tick: int) -> np.ndarray:
        """The 15 standard normals of sample `tick`: gyro, accel, their bias steps, attitude."""
        block_index, row = divmod(int(tick), _BLOCK)
        if block_index != self._block_index:
            rng = np.random.default_rng([self._seed, block_index])
            self._block, self._block_index = rng.standard_normal((_BLOCK, 15)), block_index
        return self._block[row]

    def _Sample(self, context, discrete_state):
        x = discrete_state.get_mutable_vector(self._state).get_mutable_value()
        _sample_kernel(x, self.noise(int(x[_TICK])), self._true_angular_velocity.Eval(context),
                       self._true_acceleration.Eval(context), self._true_attitude.Eval(context),
                       self._params)
        return EventStatus.Succeeded()


@numba.njit(cache=True)
def _sample_kernel(x, n, true_rate, true_acceleration, q, params):
    """One sample, in place on the state x: bias random walks, white noise, saturation (the
    sensor's physics, ±2000 °/s and ±8 g, not a clean-up of bad data), and the attitude error,
    a small rotation δ applied as q ⊗ [1, δ/2] and renormalised (sign: w ≥ 0).

    params = (gyro_walk, accel_walk, gyro_white, accel_white, gyro_range, accel_range,
    attitude_noise).
    """
    gyro_walk, accel_walk, gyro_white, accel_white, gyro_range, accel_range, attitude = params
    for i in range(3):
        x[10 + i] += gyro_walk * n[6 + i]
        x[13 + i] += accel_walk * n[9 + i]
        gyro = true_rate[i] + x[10 + i] + gyro_white * n[i]
        accel = true_acceleration[i] + x[13 + i] + accel_white * n[3 + i]
        x[4 + i] = min(max(gyro, -gyro_range), gyro_range)
        x[7 + i] = min(max(accel, -accel_range), accel_range)
    bx, by, bz = 0.5 * attitude * n[12], 0.5 * attitude * n[13], 0.5 * attitude * n[14]
    aw, ax, ay, az = q[0], q[1], q[2], q[3]
    w = aw - ax * bx - ay * by - az * bz
    qx = aw * bx + ax + ay * bz - az * by
    qy = aw * by - ax * bz + ay + az * bx
    qz = aw * bz + ax * by - ay * bx + az
    scale = (1.0 if w >= 0 else -1.0) / np.sqrt(w * w + qx * qx + qy * qy + qz * qz)
    x[0], x[1], x[2], x[3] = w * scale, qx * scale, qy * scale, qz * scale
    x[16] += 1.0


class BodyAttitude(LeafSystem):
    """The attitude q_WB [w, x, y, z] of one body, from the plant's body poses.

    .. pydrake_system::

        name: BodyAttitude
        input_ports:
        - body_poses
        output_ports:
        - attitude

    For an IMU on a body that is not the floating base (the front and rear segments on the
    spine bench); the floating base's attitude is read straight from the state instead.
    """

    def __init__(self, body_index):
        super().__init__()
        self._body = int(body_index)
        self._poses = self.DeclareAbstractInputPort("body_poses",
                                                    AbstractValue.Make([RigidTransform()]))
        self.DeclareVectorOutputPort("attitude", 4, self.CalcAttitude)

    def CalcAttitude(self, context, output):
        output.SetFromVector(self._poses.Eval(context)[self._body].rotation().ToQuaternion()
                             .wxyz())


def add_imu(builder, plant, body, imu, rate_hz: float, seed: int, name: str = "imu",
            source=None):
    """Adds an IMU at `body`'s frame origin, wired to the plant; returns the ImuSensor.

    The ideal angular velocity and proper acceleration come from Drake's C++ ``Gyroscope`` and
    ``Accelerometer``; the attitude from the plant state when `body` is a floating base (its
    quaternion is q[0:4] of its model instance), else from `BodyAttitude`.

    Args:
        source: the System whose output ports ``plant.body_poses``,
            ``plant.body_spatial_velocities`` and ``plant.body_spatial_accelerations`` to use
            (e.g. a station Diagram that exports them), instead of the plant's own ports, for
            a body that is not a floating base.
    """
    if source is None:
        poses = plant.get_body_poses_output_port()
        velocities = plant.get_body_spatial_velocities_output_port()
        accelerations = plant.get_body_spatial_accelerations_output_port()
    else:
        poses, velocities, accelerations = (source.GetOutputPort(f"plant.body_{what}") for what
                                            in ("poses", "spatial_velocities",
                                                "spatial_accelerations"))
    X_BS = RigidTransform()
    gyroscope = builder.AddNamedSystem(f"{name}_gyroscope", Gyroscope(body, X_BS))
    accelerometer = builder.AddNamedSystem(f"{name}_accelerometer",
                                           Accelerometer(body, X_BS, GRAVITY_W))
    for sensor in (gyroscope, accelerometer):
        builder.Connect(poses, sensor.GetInputPort("body_poses"))
        builder.Connect(velocities, sensor.GetInputPort("body_spatial_velocities"))
    builder.Connect(accelerations, accelerometer.GetInputPort("body_spatial_accelerations"))
    sensor = builder.AddNamedSystem(name, ImuSensor(imu, rate_hz, seed))
    if body.is_floating_base_body():
        if source is not None:
            raise ValueError("add_imu: a floating-base body's attitude comes from the plant "
                             "state; add its IMU beside the plant (source=None)")
        instance = body.model_instance()
        selector = np.zeros((4, plant.num_multibody_states(instance)))
        selector[:, :4] = np.eye(4)
        attitude = builder.AddNamedSystem(f"{name}_attitude", MatrixGain(selector))
        builder.Connect(plant.get_state_output_port(instance), attitude.get_input_port())
    else:
        attitude = builder.AddNamedSystem(f"{name}_attitude", BodyAttitude(body.index()))
        builder.Connect(poses, attitude.get_input_port())
    builder.Connect(attitude.get_output_port(), sensor.GetInputPort("true_attitude"))
    builder.Connect(gyroscope.get_output_port(), sensor.GetInputPort("true_angular_velocity"))
    builder.Connect(accelerometer.get_output_port(), sensor.GetInputPort("true_acceleration"))
    return sensor
