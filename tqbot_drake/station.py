"""The TQbot station: the simulated robot as one Diagram with namespaced ports.

`make_station(scenario)` returns a Diagram whose exported ports are what the real robot offers
over its interface, so a controller wired to them runs unchanged against a hardware variant:

* ``tqbot.command`` (input, 80): the 16-actuator command of `tqbot_drake.actuators`;
* ``tqbot.state`` (output, 57): the robot's MultibodyPlant state [q; v] (q: middle-segment
  quaternion w, x, y, z and position, then the joints in `station_joint_order`);
* ``tqbot.measured_joint_state`` (output, 48): what the 16 motors report, [q, dq, τ] in actuator
  order (`add_measured_joint_state`) — what controllers and policies read;
* ``imu.attitude`` (4), ``imu.angular_velocity`` (3), ``imu.acceleration`` (3): the middle
  segment's IMU;
* ``tqbot.foot_contact`` (4): each foot touching the ground (1) or not (0), what the feet's
  force sensors measure (`tqbot_drake.foot_contact.FootContactSensor`; evaluated when read).

The ground is the scenario's ``terrain``: flat, or a tile of rough blocks (`find_rough_terrain`
gives its `RoughTerrain`, whose heights a Context can change without a rebuild).

The spine depends on the scenario's ``robot.spine.model``:

* ``cables`` (default): the winches in ``tqbot.command`` drive the spine through the tension-only
  wires of `tqbot_drake.cables`; outputs ``spine.cable_tensions``, ``spine.cable_lengths`` and
  ``spine.cable_slack`` (8 each: winch i's front end, then its rear end);
* ``joints``: no wires; the six spine joints are position servos (built-in PD, actuators
  ``{joint}_servo``) fed by the input ``spine.joint_command`` (12: desired angles of
  `SPINE_JOINTS`, then their rates). The winch entries of the command move free drums.

Simulation-only outputs carry the ``plant.`` prefix: ``plant.body_poses``,
``plant.body_spatial_velocities``, ``plant.body_spatial_accelerations``,
``plant.contact_results``, ``plant.geometry_query`` (the scene graph's query object: geometric
contact without the contact solve). The plant computes its outputs on demand (the scenario's
``plant.use_sampled_output_ports`` is false): accelerations and contact results read at a time
t are those of the step that starts at t, and reading them between two plant steps costs a
contact solve of its own — read them at multiples of the plant step (the walking diagram's
50 Hz loggers do) or from the state.
"""

import contextlib

import numpy as np
from pydrake.geometry import Meshcat, MeshcatParams, Role
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlant
from pydrake.multibody.tree import PdControllerGains
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import (
    DiscreteTimeDelay,
    MatrixGain,
    Multiplexer,
    Saturation,
    ZeroOrderHold,
)
from pydrake.visualization import ApplyVisualizationConfig, VisualizationConfig

from tqbot_drake.actuators import (
    COMMAND_SIZE,
    MEASURED_JOINT_STATE_SIZE,
    A1Actuator,
    CommandValidator,
    builtin_pd_selectors,
    default_gains,
    pack_command,
)
from tqbot_drake.cable_visual import add_cable_visualizer
from tqbot_drake.cables import add_spine_cables
from tqbot_drake.foot_contact import FootContactSensor
from tqbot_drake.hardware_station import make_hardware_station
from tqbot_drake.imu import add_imu
from tqbot_drake.leg_kinematics import LegLengths, foot_jacobian, standing_leg_angles
from tqbot_drake.model import (
    ACTUATED_JOINTS,
    MODEL_NAME,
    NUM_ACTUATORS,
    SPINE_JOINTS,
    WINCH_JOINTS,
    add_tqbot,
)
from tqbot_drake.mujoco_station import MUJOCO_SYSTEM, make_mujoco_station
from tqbot_drake.spine_statics import neutral_winch_command
from tqbot_drake.terrain import (
    START_CLEARANCE,
    RoughTerrain,
    add_ground,
    block_heights,
    start_lift,
)

PLANT_NAME = "plant"
# Meshcat's camera starts looking at the standing robot from its front left (assumed framing).
CAMERA_POSITION = np.array([1.4, 1.2, 0.9])
CAMERA_TARGET = np.array([0.0, 0.0, 0.3])
COMMAND_HOLD = "command_hold"


def make_meshcat() -> Meshcat:
    """A Meshcat server bound to localhost only (never all interfaces), on a free port."""
    return Meshcat(MeshcatParams(host="localhost", show_stats_plot=False))


def add_plant(builder, scenario, gantry_height: float | None = None, visual: bool = True):
    """The plant and scene graph with ground and TQbot, finalized. Returns (plant, sg, model).

    With `gantry_height` [m] the middle segment is welded to the world at that height, level
    (the spine bench of SPEC §2.4); otherwise it is the floating base.

    With the ``builtin_pd`` driver the actuators get the scenario's PD gains (and then need the
    desired-state input connected); with ``a1`` they stay plain effort actuators. The ``joints``
    spine model adds six built-in PD servo actuators on the spine joints, after the 16 motors.
    """
    plant, scene_graph = AddMultibodyPlant(scenario.plant, builder)
    plant.set_name(PLANT_NAME)
    add_ground(plant, scenario, visual)
    instance = add_tqbot(plant, scenario, scene_graph)
    if gantry_height is not None:
        plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("middle", instance),
                         RigidTransform([0.0, 0.0, gantry_height]))
    spine = scenario.robot.spine
    if spine.model == "joints":
        for name in SPINE_JOINTS:
            servo = plant.AddJointActuator(f"{name}_servo", plant.GetJointByName(name, instance))
            servo.set_controller_gains(PdControllerGains(p=spine.servo_kp, d=spine.servo_kd))
    if scenario.actuators.driver == "builtin_pd":
        # (GetJointActuatorIndices is empty before Finalize: look the actuators up by name.)
        for joint, kp, kd in zip(ACTUATED_JOINTS, *default_gains(scenario)):
            actuator = plant.GetJointActuatorByName(f"{joint}_motor", instance)
            actuator.set_controller_gains(PdControllerGains(p=kp, d=kd))
    plant.Finalize()
    return plant, scene_graph, instance


def actuated_state_indices(plant, instance):
    """Indices of the actuated joints' positions and velocities in the robot's state vector."""
    q_global = list(plant.GetPositionsFromArray(instance, np.arange(plant.num_positions())))
    v_global = list(plant.GetVelocitiesFromArray(instance, np.arange(plant.num_velocities())))
    nq = len(q_global)
    q_index, v_index = [], []
    for name in ACTUATED_JOINTS:
        joint = plant.GetJointByName(name, instance)
        q_index.append(q_global.index(joint.position_start()))
        v_index.append(nq + v_global.index(joint.velocity_start()))
    return np.array(q_index), np.array(v_index)


def standing_command(scenario, total_mass: float) -> np.ndarray:
    """The 80-vector command holding the IK standing pose, with gravity feed-forward.

    The feed-forward balances a quarter of the robot's weight at each foot through the leg
    Jacobian, τ = −Jᵀ f (link weights neglected), so the PD holds the pose with little sag.
    With the cable spine the winches hold the straight spine's pretension (their feed-forward
    balances the wires' pull on the drums).
    """
    lengths = LegLengths.from_scenario(scenario.robot.leg)
    q_legs = standing_leg_angles(scenario)
    ground_force = np.array([0.0, 0.0, total_mass * 9.81 / 4])
    tau_legs = -np.einsum("lij,i->lj", foot_jacobian(q_legs, lengths), ground_force)
    winch_q, winch_tau = np.zeros(4), np.zeros(4)
    if scenario.robot.spine.model == "cables":
        winch_q, winch_tau = neutral_winch_command(scenario)
    q_des = np.concatenate([q_legs.reshape(12), winch_q])
    tau_ff = np.concatenate([tau_legs.reshape(12), winch_tau])
    kp, kd = default_gains(scenario)
    return pack_command(q_des, 0.0, kp, kd, tau_ff)


def make_station(scenario, meshcat: Meshcat | None = None, builder: DiagramBuilder | None = None,
                 gantry_height: float | None = None, visual: bool = True, *,
                 hardware: bool = False, lcm=None, command_source=None):
    """The simulated TQbot station (Drake's MultibodyPlant, or with ``physics.engine: mujoco``
    MuJoCo behind the same ports: `tqbot_drake.mujoco_station`), or with ``hardware=True`` the
    real robot behind the same ports over LCM
    (`tqbot_drake.hardware_station.make_hardware_station`: no plant; ``lcm`` is its bus,
    default the scenario's ``hardware.lcm_url``; the plant-only ports are absent).

    Args:
        scenario: a validated `Scenario`.
        meshcat: when given, the scene is drawn there (create it with `make_meshcat()`), the
            cable spine's wires coloured by tension (`tqbot_drake.cable_visual`), the camera
            on the robot.
        builder: build into this builder and return None instead of a Diagram (for callers
            that add their own systems around the plant without a nested diagram).
        gantry_height: weld the middle segment to the world at this height [m] (spine bench).
        visual: false skips rough blocks' illustration geometry (nothing will draw them).
        command_source: with ``builder``, an output port in it that drives the motor command
            instead of an exported ``tqbot.command`` input (Drake only; the fast loop feeds
            each policy period's commands from a `TrajectorySource` this way).

    Returns:
        The station Diagram named ``tqbot_station`` with the ports in the module docstring.
    """
    if hardware:
        if meshcat is not None or builder is not None or gantry_height is not None:
            raise ValueError("make_station(hardware=True) takes only the scenario and lcm")
        return make_hardware_station(scenario, lcm)
    if command_source is not None and (builder is None
                                       or scenario.physics.engine == "mujoco"):
        raise ValueError("make_station(command_source=...) needs a builder and Drake physics")
    if scenario.physics.engine == "mujoco":
        return make_mujoco_station(scenario, meshcat, builder, gantry_height, visual)
    own_builder = builder is None
    builder = DiagramBuilder() if own_builder else builder
    plant, scene_graph, instance = add_plant(builder, scenario, gantry_height,
                                             visual or meshcat is not None)
    period = 1.0 / scenario.rates.control_rate_hz
    kp, kd = default_gains(scenario)
    builtin = scenario.actuators.driver == "builtin_pd"
    validator = builder.AddNamedSystem(
        "command_validator", CommandValidator(np.concatenate([kp, kd]) if builtin else None))
    # The hold is C++ (ZeroOrderHold / DiscreteTimeDelay): Python runs only at the control rate.
    latency = scenario.actuators.latency_ticks
    hold = builder.AddNamedSystem(
        COMMAND_HOLD, ZeroOrderHold(period, COMMAND_SIZE) if latency == 0
        else DiscreteTimeDelay(period, latency, COMMAND_SIZE))
    builder.Connect(validator.get_output_port(), hold.get_input_port())
    joints_spine = scenario.robot.spine.model == "joints"
    servos = len(SPINE_JOINTS) if joints_spine else 0
    nu = NUM_ACTUATORS + servos
    if builtin or joints_spine:
        # Desired state of all nu actuators: [q_d (16 motors, 6 servos); v_d (same)]. Without
        # PD gains (the "a1" driver) the motors' entries are ignored by the plant.
        to_desired_state, to_feedforward = builtin_pd_selectors()
        selector = np.zeros((2 * nu, COMMAND_SIZE + 2 * servos))
        selector[:NUM_ACTUATORS, :COMMAND_SIZE] = to_desired_state[:NUM_ACTUATORS]
        selector[nu:nu + NUM_ACTUATORS, :COMMAND_SIZE] = to_desired_state[NUM_ACTUATORS:]
        selector[NUM_ACTUATORS:nu, COMMAND_SIZE:COMMAND_SIZE + servos] = np.eye(servos)
        selector[nu + NUM_ACTUATORS:, COMMAND_SIZE + servos:] = np.eye(servos)
        desired = builder.AddNamedSystem("desired_state", MatrixGain(selector))
        if joints_spine:
            spine_mux = builder.AddNamedSystem("spine_servo_mux", Multiplexer(
                [COMMAND_SIZE, 2 * servos]))
            builder.Connect(hold.get_output_port(), spine_mux.get_input_port(0))
            builder.Connect(spine_mux.get_output_port(), desired.get_input_port())
            builder.ExportInput(spine_mux.get_input_port(1), "spine.joint_command")
        else:
            builder.Connect(hold.get_output_port(), desired.get_input_port())
        builder.Connect(desired.get_output_port(), plant.get_desired_state_input_port(instance))
    if builtin:
        feedforward = builder.AddNamedSystem(
            "feedforward_torque", MatrixGain(np.vstack([to_feedforward,
                                                        np.zeros((servos, COMMAND_SIZE))])))
        builder.Connect(hold.get_output_port(), feedforward.get_input_port())
        builder.Connect(feedforward.get_output_port(), plant.get_actuation_input_port(instance))
    else:
        q_index, v_index = actuated_state_indices(plant, instance)
        driver = builder.AddNamedSystem("a1_actuators", A1Actuator(
            scenario.actuators, plant.num_multibody_states(instance), q_index, v_index))
        builder.Connect(hold.get_output_port(), driver.GetInputPort("held_command"))
        builder.Connect(plant.get_state_output_port(instance), driver.GetInputPort("state"))
        torque = driver.GetOutputPort("torque")
        if servos:
            pad = builder.AddNamedSystem("servo_feedforward_pad", MatrixGain(
                np.vstack([np.eye(NUM_ACTUATORS), np.zeros((servos, NUM_ACTUATORS))])))
            builder.Connect(torque, pad.get_input_port())
            torque = pad.get_output_port()
        builder.Connect(torque, plant.get_actuation_input_port(instance))
    if not joints_spine:
        cables = add_spine_cables(builder, plant, scenario)
        for name in ("tensions", "lengths", "slack"):
            builder.ExportOutput(cables.GetOutputPort(name), f"spine.cable_{name}")
    imu = add_imu(builder, plant, plant.GetBodyByName("middle", instance), scenario.imu,
                  scenario.rates.imu_rate_hz, scenario.seed, "imu")
    if meshcat is not None:
        # No proximity layer on rough ground: its 2304 collision boxes are what a browser
        # would load besides the one illustration mesh (the layer is hidden by default).
        ApplyVisualizationConfig(VisualizationConfig(
            publish_period=1.0 / scenario.rates.visualization_rate_hz, publish_contacts=False,
            publish_proximity=scenario.terrain.kind != "rough",
            enable_alpha_sliders=False), builder=builder, meshcat=meshcat)
        if not joints_spine:
            add_cable_visualizer(builder, plant, cables, meshcat, scenario, instance)
        meshcat.SetCameraPose(CAMERA_POSITION, CAMERA_TARGET)
    if command_source is None:
        builder.ExportInput(validator.get_input_port(), "tqbot.command")
    else:
        builder.Connect(command_source, validator.get_input_port())
    builder.ExportOutput(plant.get_state_output_port(instance), "tqbot.state")
    builder.ExportOutput(add_measured_joint_state(
        builder, plant, instance, hold.get_output_port(),
        None if builtin else driver.GetOutputPort("torque"), scenario),
        "tqbot.measured_joint_state")
    for name in ("attitude", "angular_velocity", "acceleration"):
        builder.ExportOutput(imu.GetOutputPort(name), f"imu.{name}")
    builder.ExportOutput(plant.get_body_poses_output_port(), "plant.body_poses")
    builder.ExportOutput(plant.get_body_spatial_velocities_output_port(),
                         "plant.body_spatial_velocities")
    builder.ExportOutput(plant.get_body_spatial_accelerations_output_port(),
                         "plant.body_spatial_accelerations")
    builder.ExportOutput(plant.get_contact_results_output_port(), "plant.contact_results")
    builder.ExportOutput(scene_graph.get_query_output_port(), "plant.geometry_query")
    feet = builder.AddNamedSystem("foot_contact", FootContactSensor(plant))
    builder.Connect(scene_graph.get_query_output_port(), feet.get_input_port())
    builder.ExportOutput(feet.get_output_port(), "tqbot.foot_contact")
    if not own_builder:
        return None
    diagram = builder.Build()
    diagram.set_name("tqbot_station")
    return diagram



def add_measured_joint_state(builder, plant, instance, hold_output, a1_torque=None,
                             scenario=None):
    """What the 16 motors report: [q (16), dq (16), τ (16)] in actuator order, output side.

    τ is the motor's own torque estimate, the PD law it runs on the held command at the current
    joint state: with the ``a1`` driver the `A1Actuator`'s torque; with ``builtin_pd``
    sat(kp (q_d − q) + kd (dq_d − dq) + τ_ff) at the scenario's gains and effort limit (the
    plant's implicit PD applies the same law at the step's end velocities, so the two differ
    by one step's change). All C++ (gains, a saturation): reading it costs no Python call and no
    contact solve of its own, which the plant's on-demand outputs do (measured in one run, 50
    reads at 50 Hz during a trot: the contact results cost 0.36 ms a read, and the policy's
    observation 0.54 ms while it read the net-actuation port; with this law and the env's
    geometric contact check, the env's whole observation took 0.54 ms).

    The controller and policies read this port, as they would the real robot's motor replies,
    never the plant's full state.
    """
    q_index, v_index = actuated_state_indices(plant, instance)
    n_state = plant.num_multibody_states(instance)
    n = NUM_ACTUATORS
    rows = np.arange(n)
    if a1_torque is None:
        kp, kd = default_gains(scenario)
        # [held command (80); state] → kp q_d + kd dq_d + τ_ff − kp q − kd dq.
        pd = np.zeros((n, COMMAND_SIZE + n_state))
        pd[rows, rows] = kp
        pd[rows, n + rows] = kd
        pd[rows, 4 * n + rows] = 1.0
        pd[rows, COMMAND_SIZE + q_index] = -kp
        pd[rows, COMMAND_SIZE + v_index] = -kd
        mux = builder.AddNamedSystem("motor_torque_mux", Multiplexer([COMMAND_SIZE, n_state]))
        builder.Connect(hold_output, mux.get_input_port(0))
        builder.Connect(plant.get_state_output_port(instance), mux.get_input_port(1))
        law = builder.AddNamedSystem("motor_pd_law", MatrixGain(pd))
        builder.Connect(mux.get_output_port(), law.get_input_port())
        limit = np.full(n, scenario.actuators.effort_limit)
        saturation = builder.AddNamedSystem("motor_torque_limit", Saturation(-limit, limit))
        builder.Connect(law.get_output_port(), saturation.get_input_port())
        a1_torque = saturation.get_output_port()
    mux = builder.AddNamedSystem("measured_joint_state_mux", Multiplexer([n_state, n]))
    builder.Connect(plant.get_state_output_port(instance), mux.get_input_port(0))
    builder.Connect(a1_torque, mux.get_input_port(1))
    select = np.zeros((MEASURED_JOINT_STATE_SIZE, n_state + n))
    select[rows, q_index] = 1.0
    select[n + rows, v_index] = 1.0
    select[2 * n + rows, n_state + rows] = 1.0
    gain = builder.AddNamedSystem("measured_joint_state", MatrixGain(select))
    builder.Connect(mux.get_output_port(), gain.get_input_port())
    return gain.get_output_port()


def find_rough_terrain(station, scenario) -> RoughTerrain | None:
    """The station's `RoughTerrain` (None on flat ground), its blocks found by name (a Diagram
    cannot carry what `add_ground` returned)."""
    if scenario.terrain.kind != "rough":
        return None
    inspector = station.GetSubsystemByName("scene_graph").model_inspector()
    terrain = scenario.terrain
    n = terrain.blocks_per_side
    ids = [None] * (n * n)
    for geometry_id in inspector.GetGeometries(inspector.world_frame_id(), Role.kProximity):
        name = inspector.GetName(geometry_id).rsplit("::", 1)[-1]
        if name.startswith("block_"):
            i, j = (int(k) for k in name.split("_")[1:3])
            ids[i * n + j] = geometry_id
    if any(g is None for g in ids):
        raise RuntimeError("the station's rough terrain is incomplete (blocks missing)")
    return RoughTerrain(terrain, get_plant(station).get_source_id(), ids,
                        block_heights(terrain, terrain.seed))


@contextlib.contextmanager
def meshcat_recording(station, meshcat):
    """Records what `station` draws in Meshcat during the with-block, then publishes it (so
    `meshcat.StaticHtml()` replays it). Does nothing when `meshcat` is None."""
    if meshcat is None:
        yield
        return
    visualizer = station.GetSubsystemByName("meshcat_visualizer(illustration)")
    visualizer.StartRecording(False)
    try:
        yield
    finally:
        visualizer.StopRecording()
        visualizer.PublishRecording()


def frame_path(meshcat, positions, heading_offset=(1.4, 1.2, 0.9)) -> None:
    """Points Meshcat's camera at the middle of a walk's path, far enough back that the whole
    path (``positions``, (N, 3) [m]) stays in view: a replay then keeps the robot in frame
    (measured: with the camera left on the start, a 20 s trot walked out of the frame at the
    left edge by 15 s of play)."""
    if meshcat is None or len(positions) == 0:
        return
    xyz = np.asarray(positions, dtype=float)
    low, high = xyz.min(axis=0), xyz.max(axis=0)
    centre = 0.5 * (low + high)
    extent = float(np.linalg.norm((high - low)[:2]))
    direction = np.asarray(heading_offset, dtype=float)
    scale = max(1.0, 0.7 * extent / np.linalg.norm(direction[:2]) + 0.5)
    target = np.array([centre[0], centre[1], max(centre[2] - 0.1, 0.2)])
    meshcat.SetCameraPose(target + scale * direction, target)


def get_plant(station):
    """The station's MultibodyPlant (a MuJoCo station's: the kinematic plant of the same model
    that draws it and answers its geometry queries, never simulated)."""
    if station.HasSubsystemNamed(MUJOCO_SYSTEM):
        return station.GetSubsystemByName(MUJOCO_SYSTEM).kinematic_plant
    return station.GetSubsystemByName(PLANT_NAME)


def mujoco_physics(station):
    """A MuJoCo station's `MujocoPlant`, or None for Drake's station."""
    if isinstance(station, MultibodyPlant) or not station.HasSubsystemNamed(MUJOCO_SYSTEM):
        return None
    return station.GetSubsystemByName(MUJOCO_SYSTEM)


def set_held_command(station, root_context, command) -> None:
    """Sets the command the motors hold before the first control tick (default: all zero).

    The plant's first step runs simultaneously with the first sample at t = 0 and so uses this
    value; set it to the command you start with to avoid a kick.
    """
    hold = station.GetSubsystemByName(COMMAND_HOLD)
    context = hold.GetMyMutableContextFromRoot(root_context)
    command = np.asarray(command, dtype=float)
    state = context.get_mutable_discrete_state(0)
    state.SetFromVector(np.tile(command, state.size() // command.size))


def set_standing_state(station, root_context, scenario, xy=(0.0, 0.0), heading: float = 0.0,
                       heights=None) -> None:
    """Puts the robot in its IK standing pose, feet on the ground, at rest, holding the pose.

    Args:
        station: the station Diagram (or a bare plant, whose PD inputs are then yours).
        root_context: the root Context of the diagram that contains the station (or of the
            station itself).
        scenario: the station's scenario.
        xy, heading: where the middle segment stands [m] and which way it faces [rad].
        heights: the rough blocks' heights in this Context (default: those of the seed).
    """
    physics = mujoco_physics(station)
    if physics is not None:
        physics.set_robot_state(physics.GetMyMutableContextFromRoot(root_context),
                                physics.robot.standing_state(xy, heading, heights))
        mass = float(physics.robot.model.body_mass.sum())
        set_held_command(station, root_context, standing_command(scenario, mass))
        return
    plant = station if isinstance(station, MultibodyPlant) else get_plant(station)
    context = plant.GetMyMutableContextFromRoot(root_context)
    instance = plant.GetModelInstanceByName(MODEL_NAME)
    q_legs = standing_leg_angles(scenario).reshape(12)
    for name, q in zip(ACTUATED_JOINTS[:12], q_legs):
        plant.GetJointByName(name, instance).set_angle(context, q)
    for name in SPINE_JOINTS:
        plant.GetJointByName(name, instance).set_angle(context, 0.0)
    if scenario.robot.spine.model == "cables":
        # Start with the wires already wound to their pretension: no transient at t = 0.
        for name, psi in zip(WINCH_JOINTS, neutral_winch_command(scenario)[0]):
            plant.GetJointByName(name, instance).set_angle(context, psi)
    height = (scenario.stand.leg_height + scenario.robot.leg.foot_radius
              + start_lift(scenario, xy, heights))
    plant.SetFreeBodyPose(context, plant.GetBodyByName("middle", instance), RigidTransform(
        RotationMatrix.MakeZRotation(heading), [xy[0], xy[1], height]))
    plant.SetVelocities(context, instance, np.zeros(plant.num_velocities(instance)))
    if station is not plant:
        mass = plant.CalcTotalMass(context, [instance])
        set_held_command(station, root_context, standing_command(scenario, mass))


__all__ = ["make_station", "make_meshcat", "find_rough_terrain", "start_lift", "mujoco_physics",
           "add_measured_joint_state", "MEASURED_JOINT_STATE_SIZE", "START_CLEARANCE",
           "meshcat_recording", "get_plant", "set_standing_state",
           "set_held_command", "standing_command", "frame_path", "neutral_winch_command",
           "NUM_ACTUATORS"]
