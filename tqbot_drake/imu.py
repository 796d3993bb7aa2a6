"""The HFI-A9 inertial measurement unit (SPEC §1.2) as a sampled Drake system.

Measurement model (noise and bias figures are assumptions of the scenario's ``imu`` block):

* attitude q_WB (w, x, y, z) of the body, perturbed by a small random rotation of per-axis
  standard deviation ``attitude_noise``;
* angular velocity ω_B (in the body frame) + bias + white noise, saturated at ±gyro_range;
* proper acceleration f_B = R_BW (ā_WB − g_W) (in the body frame; +g upward at rest) + bias +
  white noise, saturated at ±accel_range, where ā_WB is the mean acceleration since the
  previous sample: the change of the body origin's velocity between the two states the samples
  saw, over the time between them (a delta-velocity IMU, which is what a real IMU's
  anti-aliasing filter approximates; exact for a constant acceleration). Only the plant's
  state is read, so a sample between two plant steps triggers no contact solve.

White noise of density σ has per-sample standard deviation σ·√rate; biases follow a random walk
of density σ_b (per-sample step σ_b/√rate) from an initial draw.

Randomness is a pure function of (seed, sample index): the same seed gives the same readings
whatever else the simulation does, and re-initialising a Context replays them.
"""

import numba
import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialVelocity
from pydrake.systems.framework import EventStatus, LeafSystem
from pydrake.systems.primitives import MatrixGain

GRAVITY_W = np.array([0.0, 0.0, -9.81])  # [m/s²], MultibodyPlant's default gravity
_BLOCK = 1024  # samples of noise drawn at once
# Discrete state layout.
_QUAT, _GYRO, _ACCEL, _GYRO_BIAS, _ACCEL_BIAS, _TICK = (slice(0, 4), slice(4, 7), slice(7, 10),
                                                      slice(10, 13), slice(13, 16), 16)
# Then 17–19: the last sample's v_W, 20: the time of the state it saw, 21: 1 once it exists.


def imu_parameters(imu, rate_hz: float, source_time_step: float | None = None) -> np.ndarray:
    """`_sample_kernel`'s parameters: bias random-walk steps, white-noise standard deviations
    per sample, ranges, attitude noise, the sample period and the source's step (0: none).
    `ImuSensor` and the fast loop (`tqbot_drake.fast_loop`) sample with the same kernel."""
    return np.array([imu.gyro_bias_random_walk / np.sqrt(rate_hz),
                     imu.accel_bias_random_walk / np.sqrt(rate_hz),
                     imu.gyro_noise_density * np.sqrt(rate_hz),
                     imu.accel_noise_density * np.sqrt(rate_hz), imu.gyro_range,
                     imu.accel_range, imu.attitude_noise, 1.0 / rate_hz,
                     source_time_step or 0.0])


def imu_initial_state(imu, seed: int) -> np.ndarray:
    """The sensor's 22-entry state before its first sample (level, at rest, initial biases
    drawn from the seed)."""
    initial = np.zeros(22)
    initial[_QUAT] = [1, 0, 0, 0]
    initial[_ACCEL] = -GRAVITY_W
    bias = np.random.default_rng([int(seed), 0x1A9]).standard_normal(6)
    initial[_GYRO_BIAS] = imu.gyro_initial_bias * bias[:3]
    initial[_ACCEL_BIAS] = imu.accel_initial_bias * bias[3:]
    return initial


class ImuNoise:
    """The IMU's standard normals as a pure function of (seed, sample index), drawn in blocks
    of `_BLOCK` samples: ``noise(tick)`` (15: gyro, accel, their bias steps, attitude)."""

    def __init__(self, seed: int):
        self._seed = int(seed)
        self._block_index, self._block = None, None

    def __call__(self, tick: int) -> np.ndarray:
        block_index, row = divmod(int(tick), _BLOCK)
        if block_index != self._block_index:
            rng = np.random.default_rng([self._seed, block_index])
            self._block, self._block_index = rng.standard_normal((_BLOCK, 15)), block_index
        return self._block[row]

    def rows(self, tick: int, count: int) -> np.ndarray:
        """``noise(tick + i)`` for i < ``count``, stacked (count × 15): block slices."""
        out = np.empty((count, 15))
        done = 0
        while done < count:
            block_index, row = divmod(int(tick) + done, _BLOCK)
            self(block_index * _BLOCK)  # that block drawn
            take = min(count - done, _BLOCK - row)
            out[done:done + take] = self._block[row:row + take]
            done += take
        return out


class ImuSensor(LeafSystem):
    """The IMU's measurement stage: noise, bias, saturation and sample-and-hold.

    .. pydrake_system::

        name: ImuSensor
        input_ports:
        - true_motion
        output_ports:
        - attitude
        - angular_velocity
        - acceleration

    The input is the ideal motion of the sensor's body, in the world frame: ``true_motion``
    (10) = q_WB [w, x, y, z], ω_WB expressed in W [rad/s], v_WB (the velocity of the sensor
    point, the body origin) expressed in W [m/s]. For a floating base `add_imu` selects these
    straight from the plant's state with a C++ gain, so a sample makes one Python call and
    reads nothing the plant must solve for. The sensor turns them into body-frame readings,
    ω_B = R_BW ω_W and f_B = R_BW (ā_W − g_W), ā_W = Δv_W/Δt between consecutive samples,
    before noise and saturation. Outputs are held between samples: ``attitude`` (4),
    ``angular_velocity`` (3), ``acceleration`` (3).

    When the motion comes from a discrete plant of step h (``source_time_step``), a sample at
    time t sees the state of the plant's last step, at ⌊t/h⌋·h, and Δt is measured between
    those step times (a 300 Hz sensor on a 1 ms plant sees 3 or 4 steps between samples);
    otherwise Δt is the sample period. The first sample reads ā_W = 0.

    Args:
        imu: the scenario's `Imu` block.
        rate_hz: sampling rate.
        seed: the scenario's random seed.
        source_time_step: the discrete step [s] of the system the motion comes from (None: the
            motion is current at every sample time).
    """

    def __init__(self, imu, rate_hz: float, seed: int, source_time_step: float | None = None):
        super().__init__()
        self._imu = imu
        self._seed = int(seed)
        self._params = imu_parameters(imu, rate_hz, source_time_step)
        self._noise = ImuNoise(self._seed)
        self._true_motion = self.DeclareVectorInputPort("true_motion", 10)
        initial = imu_initial_state(imu, self._seed)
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
        return self._noise(tick)

    def _Sample(self, context, discrete_state):
        x = discrete_state.get_mutable_vector(self._state).get_mutable_value()
        _sample_kernel(x, self.noise(int(x[_TICK])), self._true_motion.Eval(context),
                       context.get_time(), self._params)
        return EventStatus.Succeeded()


@numba.njit(cache=True)
def rotation_of_unit_quaternion(w, x, y, z, R) -> None:
    """The rotation matrix of the unit quaternion (w, x, y, z) into the 3 × 3 array ``R``
    (compiled: the IMU's sample and MuJoCo's world-tree refit call it)."""
    R[0, 0], R[0, 1], R[0, 2] = 1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)
    R[1, 0], R[1, 1], R[1, 2] = 2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)
    R[2, 0], R[2, 1], R[2, 2] = 2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)


@numba.njit(cache=True)
def _sample_kernel(x, n, motion, time, params):
    """One sample, in place on the state x: body-frame rate and proper acceleration from the
    world-frame motion (the acceleration from the velocity change since the last sample), bias
    random walks, white noise, saturation (the sensor's physics, ±2000 °/s and ±8 g, not a
    clean-up of bad data), and the attitude error, a small rotation δ applied as q ⊗ [1, δ/2]
    and renormalised (sign: w ≥ 0).

    motion = (q_WB, ω_W, v_W); params = (gyro_walk, accel_walk, gyro_white, accel_white,
    gyro_range, accel_range, attitude_noise, sample period, source time step or 0).
    """
    gyro_walk, accel_walk, gyro_white, accel_white, gyro_range, accel_range, attitude = (
        params[0], params[1], params[2], params[3], params[4], params[5], params[6])
    period, source_step = params[7], params[8]
    # The time of the state this sample sees (the source's last step), and ā_W since the last.
    seen = np.floor(time / source_step + 1e-9) * source_step if source_step > 0.0 else time
    a_W = np.zeros(3)
    if x[21] != 0.0:
        elapsed = seen - x[20] if source_step > 0.0 else period
        if elapsed > 0.0:
            for i in range(3):
                a_W[i] = (motion[7 + i] - x[17 + i]) / elapsed
    x[17], x[18], x[19], x[20], x[21] = motion[7], motion[8], motion[9], seen, 1.0
    aw, ax, ay, az = motion[0], motion[1], motion[2], motion[3]
    norm = np.sqrt(aw * aw + ax * ax + ay * ay + az * az)
    aw, ax, ay, az = aw / norm, ax / norm, ay / norm, az / norm
    # R_WB of the unit quaternion; body-frame vectors are R_WBᵀ times world-frame ones.
    R = np.empty((3, 3))
    rotation_of_unit_quaternion(aw, ax, ay, az, R)
    g = GRAVITY_W
    for i in range(3):
        true_rate = R[0, i] * motion[4] + R[1, i] * motion[5] + R[2, i] * motion[6]
        true_accel = (R[0, i] * (a_W[0] - g[0]) + R[1, i] * (a_W[1] - g[1])
                      + R[2, i] * (a_W[2] - g[2]))
        x[10 + i] += gyro_walk * n[6 + i]
        x[13 + i] += accel_walk * n[9 + i]
        gyro = true_rate + x[10 + i] + gyro_white * n[i]
        accel = true_accel + x[13 + i] + accel_white * n[3 + i]
        x[4 + i] = min(max(gyro, -gyro_range), gyro_range)
        x[7 + i] = min(max(accel, -accel_range), accel_range)
    bx, by, bz = 0.5 * attitude * n[12], 0.5 * attitude * n[13], 0.5 * attitude * n[14]
    w = aw - ax * bx - ay * by - az * bz
    qx = aw * bx + ax + ay * bz - az * by
    qy = aw * by - ax * bz + ay + az * bx
    qz = aw * bz + ax * by - ay * bx + az
    scale = (1.0 if w >= 0 else -1.0) / np.sqrt(w * w + qx * qx + qy * qy + qz * qz)
    x[0], x[1], x[2], x[3] = w * scale, qx * scale, qy * scale, qz * scale
    x[16] += 1.0


class BodyMotion(LeafSystem):
    """The world-frame motion (q_WB, ω_WB in W, v_WB in W; 10) of one body, from the plant's
    body pose and spatial velocity lists: an `ImuSensor`'s ``true_motion`` for a body that is
    not a floating base (the front and rear segments on the spine bench), whose motion is not
    a slice of the state.

    .. pydrake_system::

        name: BodyMotion
        input_ports:
        - body_poses
        - body_spatial_velocities
        output_ports:
        - motion
    """

    def __init__(self, body_index):
        super().__init__()
        self._body = int(body_index)
        self._poses = self.DeclareAbstractInputPort("body_poses",
                                                    AbstractValue.Make([RigidTransform()]))
        self._velocities = self.DeclareAbstractInputPort(
            "body_spatial_velocities", AbstractValue.Make([SpatialVelocity()]))
        self.DeclareVectorOutputPort("motion", 10, self.CalcMotion)

    def CalcMotion(self, context, output):
        body = self._body
        velocity = self._velocities.Eval(context)[body]
        output.SetFromVector(np.concatenate([
            self._poses.Eval(context)[body].rotation().ToQuaternion().wxyz(),
            velocity.rotational(), velocity.translational()]))


def floating_base_motion_selector(plant, body) -> np.ndarray:
    """The (10, nx) gain taking the state [q; v] of a floating-base `body`'s model instance to
    its (q_WB, ω_WB in W, v_WB in W).

    Drake's quaternion floating joint has q = [q_WB (w, x, y, z), p_WB] and v = [ω_WB, v_WB],
    both expressed in the world frame.
    """
    instance = body.model_instance()
    nq, nv = plant.num_positions(), plant.num_velocities()
    q_of = list(plant.GetPositionsFromArray(instance, np.arange(nq, dtype=float)).astype(int))
    v_of = list(plant.GetVelocitiesFromArray(instance, np.arange(nv, dtype=float)).astype(int))
    nq_i = len(q_of)
    q0, v0 = body.floating_positions_start(), body.floating_velocities_start_in_v()
    selector = np.zeros((10, nq_i + len(v_of)))
    for row in range(4):
        selector[row, q_of.index(q0 + row)] = 1.0
    for row in range(6):
        selector[4 + row, nq_i + v_of.index(v0 + row)] = 1.0  # ω_WB, then v_WB
    return selector


def add_imu(builder, plant, body, imu, rate_hz: float, seed: int, name: str = "imu",
            source=None):
    """Adds an IMU at `body`'s frame origin, wired to the plant; returns the ImuSensor.

    For a floating-base `body` the true motion is selected from the plant's state output of
    its model instance by a C++ gain (`floating_base_motion_selector`); else a `BodyMotion`
    reads the body lists. Either way the sensor knows the plant's step (``source_time_step``).

    Args:
        source: the System whose output ports ``plant.body_poses`` and
            ``plant.body_spatial_velocities`` to use (e.g. a station Diagram that exports
            them), instead of the plant's own ports, for a body that is not a floating base.
    """
    step = plant.time_step() or None  # 0 for a continuous plant
    sensor = builder.AddNamedSystem(name, ImuSensor(imu, rate_hz, seed, step))
    if body.is_floating_base_body():
        if source is not None:
            raise ValueError("add_imu: a floating-base body's motion comes from the plant's "
                             "state; add its IMU beside the plant (source=None)")
        motion = builder.AddNamedSystem(f"{name}_true_motion", MatrixGain(
            floating_base_motion_selector(plant, body)))
        builder.Connect(plant.get_state_output_port(body.model_instance()),
                        motion.get_input_port())
    else:
        if source is None:
            ports = (plant.get_body_poses_output_port(),
                     plant.get_body_spatial_velocities_output_port())
        else:
            ports = tuple(source.GetOutputPort(f"plant.body_{what}") for what in
                          ("poses", "spatial_velocities"))
        motion = builder.AddNamedSystem(f"{name}_true_motion", BodyMotion(body.index()))
        for port, input_port in zip(ports, ("body_poses", "body_spatial_velocities")):
            builder.Connect(port, motion.GetInputPort(input_port))
    builder.Connect(motion.get_output_port(), sensor.GetInputPort("true_motion"))
    return sensor
