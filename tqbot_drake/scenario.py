"""The scenario: one typed parameter tree for the robot, its simulation and its controller.

Every figure of the robot (SPEC §1) lives here, each marked *(thesis)* or *(assumed)* in the
comment beside it, together with the rates (plant step, 300 Hz control) and the one random seed.
A scenario is loaded from YAML with pydrake's ``yaml_load_typed``; a file only needs the keys it
changes. Loading refuses unknown keys and wrong types (pydrake names the key), and then
:func:`validate_scenario` refuses physically impossible values with an error naming the field by
its dotted path, e.g. ``robot.leg.thigh_length``.

Example:
    >>> scenario = load_scenario(data="robot: {spine: {configuration: 1}}")
    >>> scenario.robot.spine.configuration
    1
"""


import copy
import dataclasses
import math
import typing
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from pydrake.common.yaml import yaml_load_typed
from pydrake.multibody.plant import MultibodyPlantConfig

from tqbot_drake.errors import ScenarioError
from tqbot_drake.wire.config import HardwareConfig, validate_hardware_config


def _check(kind: str, default, **extra):
    """A dataclass field whose value is checked by :func:`validate_scenario`.

    ``kind`` is one of ``positive`` (> 0), ``nonnegative`` (>= 0), ``choice``
    (``extra['choices']``) or ``finite``.
    """
    return field(default=default, metadata=dict(check=kind, **extra))


def _sub(factory):
    return field(default_factory=factory)


@dataclass
class Rates:
    """Every rate of the simulation and the controller, in one place."""

    plant_time_step: float = _check("positive", 1e-3)  # [s] discrete MultibodyPlant step.
    control_rate_hz: float = _check("positive", 300.0)  # [Hz] motor command rate (thesis).
    imu_rate_hz: float = _check("positive", 300.0)  # [Hz] IMU output rate (thesis).
    visualization_rate_hz: float = _check("positive", 60.0)  # [Hz] Meshcat publishing.


@dataclass
class Segment:
    """A rigid body segment, modelled as a uniform box."""

    mass: float = _check("positive", 6.0)  # [kg] (assumed, SPEC §1 mass split)
    length: float = _check("positive", 0.052)  # [m] along the body x axis (thesis, read as length)
    width: float = _check("positive", 0.33)  # [m] along y (thesis)
    height: float = _check("positive", 0.19)  # [m] along z (thesis)


@dataclass
class MiddleSegment(Segment):
    """The middle segment; its length follows from the overall length unless given."""

    mass: float = _check("positive", 10.0)  # [kg] (assumed)
    # [m] 0 means "derive it": body_length minus both end segments and both spine gaps
    # (assumed, SPEC §1), see Robot.middle_length().
    length: float = _check("nonnegative", 0.0)


@dataclass
class Leg:
    """One leg; all four share these figures (right legs mirror the left ones)."""

    shoulder_hip_offset: float = _check("positive", 0.08)  # [m] l1 (assumed, SPEC §3)
    thigh_length: float = _check("positive", 0.25)  # [m] l2 (assumed)
    calf_length: float = _check("positive", 0.25)  # [m] l3 (assumed)
    foot_radius: float = _check("positive", 0.022)  # [m] 44 mm sphere (thesis)
    # [m] shoulder joint's lateral distance from the body's mid-plane; with l1 and the foot
    # radius this gives the 0.34 m standing width (assumed).
    shoulder_lateral_offset: float = _check("positive", 0.068)
    hip_link_mass: float = _check("positive", 1.30)  # [kg] carries hip + knee motors (assumed)
    thigh_mass: float = _check("positive", 0.45)  # [kg] (assumed)
    calf_mass: float = _check("positive", 0.20)  # [kg] (assumed)
    foot_mass: float = _check("positive", 0.05)  # [kg] (assumed); leg total 2.0 kg
    shoulder_limit: float = _check("positive", math.radians(90))  # [rad] ±, body collision (thesis)
    hip_limit: float = _check("positive", math.pi)  # [rad] ±, "full rotation" (thesis)
    # [rad] the knee's 240° range (thesis) placed as [-160°, +80°] around the straight leg,
    # mostly on the backward-knee side (assumed).
    knee_lower_limit: float = _check("finite", math.radians(-160))
    knee_upper_limit: float = _check("finite", math.radians(80))
    joint_damping: float = _check("nonnegative", 0.05)  # [N·m·s/rad] viscous (assumed)
    # [N/m] Drake only: the foot spheres' point-contact stiffness (the geometry property
    # drake:point_contact_stiffness); 0 leaves the plant's default, 1e6 N/m (with Hunt-Crossley
    # dissipation 50 s/m: read from the scene graph), under which the standing robot's feet sink
    # 0.15 mm (the plant's penetration_allowance does not change it with the SAP family of
    # discrete solvers: measured, the same state to the last digit at 1 and 10 mm).
    foot_contact_stiffness: float = _check("nonnegative", 0.0)


@dataclass
class SpineVariant:
    """The passive tensegrity of one spine configuration, lumped at each spine joint.

    Each spine joint is three revolute joints in series (pitch y, roll x, yaw z, so that the
    front segment's rotation is R_y·R_x·R_z as in SPEC §2.3) with a torsional spring and damper
    per axis.

    Why lumped, not built from tetrahedra and springs: the passive part carries compression and
    constrains translation, so to first order it is a 3-DOF rotational joint with stiffness
    (SPEC §2.1), and its bars and springs are unknown figures. Built explicitly, its light
    tetrahedra would need explicit spring forces on bodies of tens of grams, which break the
    explicit-integration bound at a 1 ms step (DRAKE_NOTES: light bodies, not the segments, are
    what diverge); the joints' springs and damping here are implicit in SAP and cost nothing.
    The active part — the wires — is simulated as what it is (`tqbot_drake.cables`).
    """

    gap: float = _check("positive", 0.15)  # [m] between segments (thesis: 0.10 / 0.15)
    # [N·m/rad] passive stiffness about roll, pitch, yaw (assumed; config 1 >> config 2). The
    # wires must overcome it: holding 20° against K needs about K·0.35/lever of extra tension
    # (lever ≈ 0.05 m in roll), and one winch (33.5 N·m on a 15 mm drum, two wire ends) gives
    # about 1100 N per end. Configuration 2's figures let the winches reach ±20° on every axis;
    # configuration 1's restrict roll most (thesis). Standing still relies on the wires (or the
    # joint servos of the "joints" spine model), not on these springs.
    stiffness_roll: float = _check("nonnegative", 30.0)
    stiffness_pitch: float = _check("nonnegative", 60.0)
    stiffness_yaw: float = _check("nonnegative", 30.0)
    damping: float = _check("nonnegative", 2.0)  # [N·m·s/rad] per axis (assumed)
    joint_limit: float = _check("positive", math.radians(30))  # [rad] ± per axis (assumed)


def _spine_config_1() -> SpineVariant:
    # Fishing-line tensegrity: stiff, most of all in roll (thesis); figures assumed.
    return SpineVariant(gap=0.10, stiffness_roll=300.0, stiffness_pitch=200.0,
                        stiffness_yaw=200.0, damping=5.0)


@dataclass
class Cables:
    """The spine's wires (SPEC §2.2): four winches, each clamping one wire with a front end and a
    rear end.

    Points are given in the front spine joint's frame Σ0 (centre of the gap, x forward, y left,
    z up). Their x coordinates are depths behind the faces of the gap, so the same figures fit
    both gaps. SPEC §2.2's placement (top outlets y ±0.144, z 0.040; U z 0.089; bottom y
    ±0.078) keeps closure but its margin min(β̂)/max(β̂) falls to 0.326 at the corners of the
    ±12° cube (measured on a 7³ grid), below the 1/3 it asks; a grid search over those four
    figures gave the values below, whose worst margin is 0.376 (±20° per axis, ±12° cube, both
    gaps). U moves to the front segment's top face (z = height/2). All assumed.
    """

    outlet_depth: float = _check("positive", 0.085)  # [m] outlets A1–A4 inside the middle's face
    attachment_depth: float = _check("nonnegative", 0.007)  # [m] U, P, Q inside the front's face
    top_outlet_y: float = _check("positive", 0.160)  # [m] ± y of A1 (left) / A2 (right)
    top_outlet_z: float = _check("finite", 0.040)  # [m] z of A1, A2
    top_attachment_z: float = _check("finite", 0.095)  # [m] z of the shared point U (y = 0)
    bottom_y: float = _check("positive", 0.090)  # [m] ± y of A3/Q (left) and A4/P (right)
    bottom_z: float = _check("finite", -0.058)  # [m] z of A3, A4, Q, P
    # [N/m] axial stiffness k of each wire end between outlet and attachment (assumed: a
    # ~0.25 m steel-cored line; k·ℓ·ρ_base ≈ 250 N of pretension per end).
    stiffness: float = _check("positive", 1.0e5)
    damping: float = _check("nonnegative", 200.0)  # [N·s/m] c per wire end (assumed)
    pretension_ratio: float = _check("positive", 0.01)  # ρ_base: tautest wire's strain (thesis)
    max_rotation_rate: float = _check("positive", 1.0)  # [rad/s] commanded spine rate (thesis)
    # Explicit-integration bound: k·dt²/m + 2·c·dt/m must stay below this (4 is the stability
    # limit of an explicit spring on mass m; DRAKE_NOTES recommends ≤ 1).
    max_stability_number: float = _check("positive", 1.0)
    # The statics add the passive springs' torque at the commanded posture to the load the wires
    # must balance (else the springs pull the spine back toward neutral by K_spring/K_cable).
    passive_compensation: bool = True


@dataclass
class Spine:
    """Both spine configurations of SPEC §2; `configuration` picks the one simulated."""

    configuration: int = _check("choice", 2, choices=(1, 2))
    # "cables": the winches drive the spine through tension-only wires (the default, the real
    # mechanism); "joints": the thesis's simplification, spine joint angles tracked directly.
    model: str = _check("choice", "cables", choices=("cables", "joints"))
    configuration_1: SpineVariant = _sub(_spine_config_1)
    configuration_2: SpineVariant = _sub(SpineVariant)
    cables: Cables = _sub(Cables)
    # "joints" model only: the spine joints' position servos (the thesis's rigid joints
    # "hard-coded to move together"), built-in PD on each of the six spine joints (assumed).
    # Measured on the 5 s trot: at 2000 N·m/rad (kd 40) the robot tips over at 2.9 s; at 500
    # (kd 20) it walks 0.73 m; at 200 (kd 10) 0.20 m.
    servo_kp: float = _check("positive", 500.0)  # [N·m/rad]
    servo_kd: float = _check("nonnegative", 20.0)  # [N·m·s/rad]
    winch_radius: float = _check("positive", 0.015)  # [m] r_w (assumed, SPEC §2.2)
    winch_drum_mass: float = _check("positive", 0.05)  # [kg] (assumed)

    def variant(self) -> SpineVariant:
        """The passive figures of the selected configuration."""
        return self.configuration_1 if self.configuration == 1 else self.configuration_2


@dataclass
class Robot:
    """TQbot's geometry and mass (SPEC §1, §3)."""

    body_length: float = _check("positive", 0.94)  # [m] standing length (thesis)
    front: Segment = _sub(Segment)
    middle: MiddleSegment = _sub(MiddleSegment)
    rear: Segment = _sub(Segment)
    leg: Leg = _sub(Leg)
    spine: Spine = _sub(Spine)

    def middle_length(self) -> float:
        """[m] The middle segment's length: given, or (if 0) what the overall length leaves."""
        if self.middle.length > 0:
            return self.middle.length
        gap = self.spine.variant().gap
        return self.body_length - self.front.length - self.rear.length - 2 * gap


@dataclass
class Actuators:
    """The 16 Unitree A1 motors (12 leg joints, 4 spine winches), SPEC §1.1."""

    # Which driver simulates them: the plant's implicit PD ("builtin_pd") or the explicit
    # A1Actuator LeafSystem with the torque-speed envelope ("a1").
    driver: str = _check("choice", "builtin_pd", choices=("builtin_pd", "a1"))
    gear_ratio: float = _check("positive", 9.1)  # (thesis)
    effort_limit: float = _check("positive", 33.5)  # [N·m] peak output torque (thesis)
    speed_limit: float = _check("positive", 21.0)  # [rad/s] peak output speed (thesis)
    # [rad/s] speed up to which full torque is available; above it the motoring torque falls
    # linearly to zero at speed_limit (assumed, typical of BLDC torque-speed curves).
    envelope_corner_speed: float = _check("positive", 10.0)
    rotor_inertia: float = _check("nonnegative", 1.2e-4)  # [kg·m²] at the rotor (assumed)
    # Command → motor delay in whole control periods (both drivers; 0 = none, assumed).
    latency_ticks: int = _check("nonnegative", 0)
    leg_kp: float = _check("nonnegative", 150.0)  # [N·m/rad] default leg stiffness (assumed)
    # [N·m·s/rad] default leg damping (assumed). Measured over 20 s of each gait (kp 150): at 3
    # the turning, trot-in-place and walk runs tip over in roll (6.4, 5.5, 17.8 s); at 6 the
    # sideways gaits drift backward more than sideways; 4.5 keeps every gait but the pace up.
    leg_kd: float = _check("nonnegative", 4.5)
    winch_kp: float = _check("nonnegative", 20.0)  # [N·m/rad] default winch stiffness (assumed)
    winch_kd: float = _check("nonnegative", 0.5)  # [N·m·s/rad] (assumed)


@dataclass
class Imu:
    """The HFI-A9 IMU on the middle segment (SPEC §1.2); noise figures are assumed."""

    gyro_range: float = _check("positive", math.radians(2000.0))  # [rad/s] ± (thesis)
    accel_range: float = _check("positive", 8 * 9.80665)  # [m/s²] ± 8 g (thesis)
    gyro_noise_density: float = _check("nonnegative", 1.7e-4)  # [rad/s/√Hz] (assumed)
    gyro_bias_random_walk: float = _check("nonnegative", 2.0e-5)  # [rad/s²/√Hz] (assumed)
    gyro_initial_bias: float = _check("nonnegative", 1.0e-3)  # [rad/s] std (assumed)
    accel_noise_density: float = _check("nonnegative", 2.0e-3)  # [m/s²/√Hz] (assumed)
    accel_bias_random_walk: float = _check("nonnegative", 3.0e-4)  # [m/s³/√Hz] (assumed)
    accel_initial_bias: float = _check("nonnegative", 0.02)  # [m/s²] std (assumed)
    attitude_noise: float = _check("nonnegative", math.radians(0.1))  # [rad] std (thesis 0.1°)


@dataclass
class Ground:
    """Flat ground."""

    static_friction: float = _check("positive", 1.0)  # rough TPE feet (thesis: high, assumed 1)
    dynamic_friction: float = _check("positive", 0.9)  # (assumed)
    size: float = _check("positive", 100.0)  # [m] side of the square ground patch


@dataclass
class Terrain:
    """The ground the robot walks on: ``flat`` (the `Ground` box) or ``rough`` (SPEC §5)."""

    kind: str = _check("choice", "flat", choices=("flat", "rough"))
    # Rough ground: one square tile of blocks centred on the origin, heights uniform in
    # ±height_range (thesis: 12 m tiles of 48 × 48 blocks of 0.25 m, ±5 cm).
    tile_size: float = _check("positive", 12.0)  # [m] (thesis)
    blocks_per_side: int = _check("positive", 48)  # (thesis)
    height_range: float = _check("positive", 0.05)  # [m] ± (thesis)
    seed: int = 0  # the tile's random seed (learning envs redraw it in the Context)


@dataclass
class DomainRandomization:
    """Per-episode randomisation for the learning environments; off by default (assumed
    ranges, typical of legged-robot sim-to-real work)."""

    enabled: bool = False
    friction_min: float = _check("positive", 0.6)  # feet's Coulomb friction, uniform in range
    friction_max: float = _check("positive", 1.25)
    payload_max: float = _check("nonnegative", 2.0)  # [kg] added to the middle segment, U(0, max)
    # Leg PD gains scaled by U(min, max) and command latency in whole control periods,
    # U{0..max}: both change what the diagram is built with (drake 1.51 keeps PD gains on the
    # model), so each env draws them once when it is built, not per episode.
    motor_strength_min: float = _check("positive", 0.9)
    motor_strength_max: float = _check("positive", 1.1)
    latency_ticks_max: int = _check("nonnegative", 2)


@dataclass
class Stand:
    """The standing job."""

    # [m] shoulder-joint height above the foot centre in the standing pose (assumed; puts the
    # segments' top at the thesis's 0.5 m standing height).
    leg_height: float = _check("positive", 0.383)
    duration: float = _check("positive", 5.0)  # [s]
    settle_time: float = _check("nonnegative", 0.5)  # [s] excluded from drift figures


@dataclass
class Mujoco:
    """MuJoCo's settings when ``physics.engine`` is ``mujoco`` (`tqbot_drake.mujoco_model`).

    The robot, its cables, motors and ground are the same figures as Drake's (no second copy):
    only how each engine solves contact differs, and these set MuJoCo's side of it. Contact is
    soft in both: MuJoCo's through ``solref``/``solimp`` (acceleration-level, not a stiffness
    in N/m), fitted to Drake's point contact on the standing robot and a drop
    (docs/engines.md); friction is the ground's dynamic coefficient, as SAP uses.
    """

    # "implicitfast" integrates joint damping and the motors' velocity gains implicitly (what
    # SAP does for the built-in PD); "Euler" and "RK4" are MuJoCo's explicit options.
    integrator: str = _check("choice", "implicitfast",
                             choices=("implicitfast", "implicit", "Euler", "RK4"))
    # Friction cone: "elliptic" is the exact Coulomb cone (as Drake's), "pyramidal" cheaper.
    cone: str = _check("choice", "elliptic", choices=("elliptic", "pyramidal"))
    iterations: int = _check("positive", 50)  # constraint solver (Newton) iterations
    ls_iterations: int = _check("positive", 20)  # its line-search iterations
    tolerance: float = _check("positive", 1e-8)  # its convergence tolerance
    # Contact solref (direct form: time constant [s], damping ratio) and solimp (d_min, d_max,
    # width [m]): see docs/engines.md for the fit to Drake's standing penetration and rebound.
    contact_time_constant: float = _check("positive", 0.005)
    contact_damping_ratio: float = _check("positive", 1.0)
    contact_solimp_dmin: float = _check("positive", 0.9)
    contact_solimp_dmax: float = _check("positive", 0.95)
    contact_solimp_width: float = _check("positive", 0.001)
    impratio: float = _check("positive", 1.0)  # frictional-to-normal impedance ratio
    # The rough tile's blocks as MuJoCo geoms: a window of block_window × block_window blocks
    # that follows the robot (`tqbot_drake.mujoco_model.BlockWindow`; the geometry the robot can
    # reach is the tile's, block for block), or 0 for all n² blocks as geoms. MuJoCo computes
    # every geom's pose and bounding box at every step: the full 48 × 48 tile made a plant
    # step 2.3x a flat ground's (measured once on a loaded host, 0.173 against 0.076 ms
    # standing, docs/engines.md).
    # Must leave the robot's length on every side ((block_window // 2 - 1) blocks, checked).
    block_window: int = _check("nonnegative", 12)


@dataclass
class Physics:
    """Which engine simulates the robot: Drake's MultibodyPlant (``plant``) or MuJoCo, behind
    the same station ports (`tqbot_drake.station.make_station`)."""

    engine: str = _check("choice", "drake", choices=("drake", "mujoco"))
    # How a learning env and run_walk step Drake's physics: "diagram" (the walking Diagram
    # with the PolicySystem, as deployed) or "fast" (the fast loop: the station Diagram alone,
    # the controller's kernels called directly; the same steps to the last digit, faster;
    # cable spine only). MuJoCo's envs and walks without Meshcat always take the fast loop.
    loop: str = _check("choice", "diagram", choices=("diagram", "fast"))
    mujoco: Mujoco = _sub(Mujoco)


@dataclass
class Scenario:
    """Everything one simulation of TQbot needs."""

    seed: int = 0  # the one random seed (IMU noise, randomised runs)
    rates: Rates = _sub(Rates)
    # The physics engine (drake by default); the plant step is rates.plant_time_step for both.
    physics: Physics = _sub(Physics)
    # Drake's plant settings. Its time_step must equal rates.plant_time_step (checked).
    # Output ports are computed on demand (use_sampled_output_ports false): a sampled plant
    # computes and stores contact results, reaction forces and accelerations at every step
    # whether read or not, which cost 14 % of the walking diagram's time (measured in one A/B
    # run: trot at 1 ms, 2.88x -> 3.36x real time, the IMU taken out of both). On demand, an output
    # read at a step time shares that step's solve; nothing here reads contact results or
    # accelerations between steps (the IMU reads the state only).
    plant: MultibodyPlantConfig = _sub(lambda: MultibodyPlantConfig(
        time_step=1e-3, discrete_contact_approximation="lagged", contact_model="point",
        use_sampled_output_ports=False))
    robot: Robot = _sub(Robot)
    actuators: Actuators = _sub(Actuators)
    imu: Imu = _sub(Imu)
    ground: Ground = _sub(Ground)
    terrain: Terrain = _sub(Terrain)
    randomization: DomainRandomization = _sub(DomainRandomization)
    stand: Stand = _sub(Stand)
    # The real robot: LCM bus, the bridge's limits and safety, the motor buses
    # (tqbot_drake.wire.config; the Drake-free bridge reads this section on its own).
    hardware: HardwareConfig = _sub(HardwareConfig)


def _validate(obj, path: str) -> None:
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        name = f"{path}.{f.name}" if path else f.name
        if dataclasses.is_dataclass(value) and not isinstance(value, type):
            if type(value).__module__ == __name__:
                _validate(value, name)
            continue
        kind = f.metadata.get("check")
        if kind is None:
            continue
        if kind == "choice":
            if value not in f.metadata["choices"]:
                raise ScenarioError(
                    f"{name} = {value!r} is not one of {list(f.metadata['choices'])}")
            continue
        if not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ScenarioError(f"{name} = {value!r} must be a finite number")
        if kind == "positive" and not value > 0:
            raise ScenarioError(f"{name} = {value!r} must be positive")
        if kind == "nonnegative" and not value >= 0:
            raise ScenarioError(f"{name} = {value!r} must not be negative")


def validate_scenario(scenario: Scenario) -> Scenario:
    """Checks physical plausibility; raises ScenarioError naming the field. Returns scenario."""
    _validate(scenario, "")
    robot = scenario.robot
    if robot.middle_length() <= 0:
        raise ScenarioError(
            f"robot.body_length = {robot.body_length} leaves no room for the middle segment "
            f"(derived length {robot.middle_length():.3f} m)")
    leg = robot.leg
    if not leg.knee_lower_limit < 0 < leg.knee_upper_limit:
        raise ScenarioError("robot.leg.knee_lower_limit < 0 < robot.leg.knee_upper_limit must hold")
    reach = leg.thigh_length + leg.calf_length
    if not abs(leg.thigh_length - leg.calf_length) < scenario.stand.leg_height < reach:
        raise ScenarioError(
            f"stand.leg_height = {scenario.stand.leg_height} is outside the leg's reach "
            f"({abs(leg.thigh_length - leg.calf_length):.3f}, {reach:.3f}) m")
    if scenario.plant.time_step != scenario.rates.plant_time_step:
        raise ScenarioError(
            f"plant.time_step = {scenario.plant.time_step} differs from rates.plant_time_step = "
            f"{scenario.rates.plant_time_step}; set the plant step in rates.plant_time_step only")
    if scenario.plant.time_step <= 0:
        raise ScenarioError("rates.plant_time_step must be positive (TQbot uses a discrete plant)")
    if scenario.plant.discrete_contact_approximation == "tamsi":
        raise ScenarioError("plant.discrete_contact_approximation = 'tamsi' ignores the built-in "
                            "PD actuators; use 'lagged' or 'sap'")
    if scenario.actuators.envelope_corner_speed >= scenario.actuators.speed_limit:
        raise ScenarioError("actuators.envelope_corner_speed must be below actuators.speed_limit")
    if scenario.ground.dynamic_friction > scenario.ground.static_friction:
        raise ScenarioError("ground.dynamic_friction must not exceed ground.static_friction")
    terrain = scenario.terrain
    if terrain.kind == "rough" and terrain.tile_size >= scenario.ground.size:
        raise ScenarioError(f"terrain.tile_size = {terrain.tile_size} m must be smaller than "
                            f"ground.size = {scenario.ground.size} m")
    r = scenario.randomization
    for low, high in (("friction_min", "friction_max"),
                      ("motor_strength_min", "motor_strength_max")):
        if getattr(r, low) > getattr(r, high):
            raise ScenarioError(f"randomization.{low} = {getattr(r, low)} exceeds "
                                f"randomization.{high} = {getattr(r, high)}")
    m = scenario.physics.mujoco
    if not 0 < m.contact_solimp_dmin <= m.contact_solimp_dmax < 1:
        raise ScenarioError("physics.mujoco.contact_solimp_dmin <= contact_solimp_dmax, both in "
                            f"(0, 1), must hold (got {m.contact_solimp_dmin}, "
                            f"{m.contact_solimp_dmax})")
    window, block = m.block_window, terrain.tile_size / terrain.blocks_per_side
    if window and (window // 2 - 1) * block < robot.body_length:
        raise ScenarioError(
            f"physics.mujoco.block_window = {window} blocks of {block:.3g} m leaves "
            f"{max(window // 2 - 1, 0) * block:.3g} m around the robot, less than its "
            f"robot.body_length = {robot.body_length} m: give at least "
            f"{2 * (math.ceil(robot.body_length / block) + 1)}, or 0 for every block")
    validate_hardware_config(scenario.hardware)
    return scenario


def _check_yaml_tree(schema, node, path: str) -> None:
    """Names the dotted path of an unknown key or a mistyped number before pydrake loads it."""
    if not isinstance(node, dict):
        raise ScenarioError(f"{path or 'the scenario'} must be a mapping, got {node!r}")
    hints = typing.get_type_hints(schema)
    names = [f.name for f in dataclasses.fields(schema)]
    for key, value in node.items():
        name = f"{path}.{key}" if path else str(key)
        if key not in names:
            raise ScenarioError(f"{name} is not a scenario field (known here: {', '.join(names)})")
        kind = hints[key]
        if dataclasses.is_dataclass(kind):
            _check_yaml_tree(kind, value, name)
        elif kind is float and (isinstance(value, bool) or not isinstance(value, (int, float))):
            raise ScenarioError(f"{name} must be a number, got {value!r}")
        elif kind is int and (isinstance(value, bool) or not isinstance(value, int)):
            raise ScenarioError(f"{name} must be an integer, got {value!r}")
        elif kind is str and not isinstance(value, str):
            raise ScenarioError(f"{name} must be a string, got {value!r}")


PRESETS_DIR = Path(__file__).resolve().parent / "scenarios"


def preset_names() -> list[str]:
    """The named scenario presets (``tqbot_drake/scenarios/<name>.yaml``)."""
    return sorted(p.stem for p in PRESETS_DIR.glob("*.yaml"))


def load_scenario(filename: str | Path | None = None, *, data: str | None = None,
                  defaults: Scenario | None = None) -> Scenario:
    """Loads a scenario from a YAML file or string, layered over defaults, and validates it.

    Args:
        filename: a YAML file, or the name of a preset (`preset_names`, e.g. ``fast``); keys
            it does not give keep their defaults.
        data: YAML text instead of a file.
        defaults: the scenario to layer over (the built-in defaults when None).

    Raises:
        ScenarioError: the file names an unknown key, a value of the wrong type, or a physically
            impossible value; the message names the field.
    """
    base = defaults if defaults is not None else Scenario()
    if filename is None and data is None:
        scenario = copy.deepcopy(base)
    else:
        # yaml_load_typed layers the YAML over `defaults` (a copy); an unknown key or a wrong
        # type raises with the key's name.
        if filename is not None and not Path(filename).suffix and str(filename) in preset_names():
            filename = PRESETS_DIR / f"{filename}.yaml"
        try:
            text = Path(filename).read_text() if filename is not None else data
        except OSError as e:
            raise ScenarioError(f"cannot read scenario file {filename}: {e.strerror}") from e
        try:
            tree = yaml.safe_load(text)
        except yaml.YAMLError as e:
            raise ScenarioError(f"{filename or 'scenario text'} is not valid YAML: {e}") from e
        _check_yaml_tree(Scenario, {} if tree is None else tree, "")
        try:
            scenario = yaml_load_typed(schema=Scenario, filename=None if filename is None
                                       else str(filename), data=data, defaults=base)
        except (RuntimeError, TypeError, ValueError) as e:
            source = filename if filename is not None else "scenario text"
            raise ScenarioError(f"{source}: {e}") from e
    # Keep the plant step in rates: a YAML that sets only rates.plant_time_step also moves the
    # plant's; one that sets plant.time_step to something else is refused by the validator.
    if scenario.plant.time_step == base.plant.time_step:
        scenario.plant.time_step = scenario.rates.plant_time_step
    return validate_scenario(scenario)


def default_scenario() -> Scenario:
    """The built-in scenario (configuration 2, built-in PD actuators)."""
    return load_scenario()
