"""The TQbot station with MuJoCo as its physics: the same ports as Drake's.

`make_mujoco_station(scenario, meshcat)` (what `tqbot_drake.station.make_station` returns when
``physics.engine`` is ``mujoco``) is a Diagram with the simulated station's ports, so the
controller, the policies, the walking job, the studies and the learning envs run on it
unchanged:

* ``tqbot.command`` (input, 80), through the same `CommandValidator` and command hold;
* ``tqbot.state`` (57): the robot's [q; v] in Drake's layout (`MujocoRobot.drake_state`);
* ``tqbot.measured_joint_state`` (48), ``imu.attitude`` / ``angular_velocity`` /
  ``acceleration`` (the same `ImuSensor`), ``tqbot.foot_contact`` (4);
* ``spine.cable_tensions``, ``spine.cable_lengths``, ``spine.cable_slack`` (8 each; cable
  spine), ``spine.joint_command`` (input, 12; joint spine);
* ``plant.geometry_query``: the scene graph of a kinematic MultibodyPlant of the same model,
  posed from the MuJoCo state (`MultibodyPositionToGeometryPose`): the walking job's
  body-contact monitor and Meshcat draw the run through it, so a MuJoCo run replays in Meshcat
  with the robot's own geometry.

The plant-only Drake ports (``plant.body_poses``, ``plant.contact_results``, ...) do not exist
here. `MujocoPlant` is the physics: one discrete update per plant step, its state MuJoCo's
(qpos, qvel, and the solver's warm start, so a Context replays exactly), stepping through the
same `MujocoStepper` as the fast loop.
"""

import numpy as np
from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams, Role, SceneGraph
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import BasicVector, DiagramBuilder, EventStatus, LeafSystem
from pydrake.systems.primitives import (
    DiscreteTimeDelay,
    MatrixGain,
    Multiplexer,
    ZeroOrderHold,
)
from pydrake.systems.rendering import MultibodyPositionToGeometryPose

from tqbot_drake.actuators import (
    COMMAND_SIZE,
    MEASURED_JOINT_STATE_SIZE,
    NUM_ACTUATORS,
    CommandValidator,
    default_gains,
)
from tqbot_drake.errors import ScenarioError
from tqbot_drake.imu import ImuSensor
from tqbot_drake.model import ACTUATED_JOINTS, SPINE_JOINTS, add_tqbot
from tqbot_drake.mujoco_model import MujocoStepper, a1_controls, make_mujoco_robot, pd_torques
from tqbot_drake.terrain import add_ground

COMMAND_HOLD = "command_hold"
MUJOCO_SYSTEM = "mujoco"
# Meshcat's camera as the Drake station's (tqbot_drake.station; assumed framing).
CAMERA_POSITION = np.array([1.4, 1.2, 0.9])
CAMERA_TARGET = np.array([0.0, 0.0, 0.3])


class MujocoPlant(LeafSystem):
    """MuJoCo's physics of the robot as a discrete Drake system.

    .. pydrake_system::

        name: MujocoPlant
        input_ports:
        - held_command
        - spine_joint_command (joint spine)
        output_ports:
        - state
        - motor_torques
        - cable_tensions (cable spine)
        - cable_lengths (cable spine)
        - cable_slack (cable spine)
        - foot_contact

    ``held_command`` (80) the motors' held command; ``spine_joint_command`` (12) the joint
    spine servos' targets. Every plant step (offset 0), the update restores MuJoCo's data from
    the discrete state (qpos, qvel, qacc_warmstart), steps it once (`MujocoStepper.step`:
    motors and wires at the step's start) and stores it back. ``state`` (57) is the robot's
    [q; v] in Drake's layout; ``motor_torques`` (16) the motor law at the held command and the
    current state (what the motors report); the wires' tensions, lengths and slack flags are
    those of the last step's start; ``foot_contact`` (4) each foot touching the ground now.

    Attributes:
        robot: the `MujocoRobot`; kinematic_plant: the MultibodyPlant of the same model that
            draws it (`tqbot_drake.station.get_plant` returns it for a MuJoCo station).
    """

    def __init__(self, scenario, robot=None):
        super().__init__()
        self.robot = robot if robot is not None else make_mujoco_robot(scenario)
        self.stepper = MujocoStepper(self.robot)
        self.kinematic_plant = None
        m = self.robot.model
        self._nq, self._nv = m.nq, m.nv
        initial = np.concatenate([m.qpos0, np.zeros(2 * m.nv)])
        self._state = self.DeclareDiscreteState(initial)
        n = len(self.robot.cable_tendons)
        self._diagnostics = self.DeclareDiscreteState(np.zeros(3 * n)) if n else None
        self._command = self.DeclareVectorInputPort("held_command", COMMAND_SIZE)
        self._servo = (self.DeclareVectorInputPort("spine_joint_command", 2 * len(SPINE_JOINTS))
                       if len(self.robot.servo_actuators) else None)
        self.DeclarePeriodicDiscreteUpdateEvent(scenario.rates.plant_time_step, 0.0,
                                                self._update)
        state_only = {self.xd_ticket()}
        r = self.robot
        self.DeclareVectorOutputPort("state", r.nq_drake + r.nv_drake, self._calc_state,
                                     prerequisites_of_calc=state_only)
        self.DeclareVectorOutputPort("motor_torques", NUM_ACTUATORS, self._calc_torques,
                                     prerequisites_of_calc={self.xd_ticket(),
                                                            self._command.ticket()})
        if n:
            for k, name in enumerate(("cable_tensions", "cable_lengths", "cable_slack")):
                self.DeclareVectorOutputPort(
                    name, n, lambda context, output, k=k: output.SetFromVector(
                        context.get_discrete_state(self._diagnostics).value()[k * n:(k + 1) * n]),
                    prerequisites_of_calc=state_only)
        self.DeclareVectorOutputPort("foot_contact", 4, self._calc_feet,
                                     prerequisites_of_calc=state_only)

    def _load(self, context) -> None:
        """The context's state into the stepper's MjData."""
        x = context.get_discrete_state(self._state).value()
        d = self.stepper.data
        nq, nv = self._nq, self._nv
        d.qpos[:] = x[:nq]
        d.qvel[:] = x[nq:nq + nv]
        d.qacc_warmstart[:] = x[nq + nv:]

    def _update(self, context, discrete_state):
        self._load(context)
        if self._servo is not None:
            self.stepper.servo_command[:] = self._servo.Eval(context)
        self.stepper.step(self._command.Eval(context))
        d = self.stepper.data
        if not np.all(np.isfinite(d.qpos)):
            raise RuntimeError(f"MuJoCo's simulation diverged at t = {context.get_time():.4f} s "
                               f"(non-finite state)")
        discrete_state.get_mutable_vector(self._state).SetFromVector(
            np.concatenate([d.qpos, d.qvel, d.qacc_warmstart]))
        if self._diagnostics is not None:
            s = self.stepper
            discrete_state.get_mutable_vector(self._diagnostics).SetFromVector(
                np.concatenate([s.tensions, s.lengths, s.slack]))
        return EventStatus.Succeeded()

    def set_robot_state(self, context, x_drake) -> None:
        """Puts the robot at Drake-layout state ``x_drake`` in this system's ``context`` (the
        solver's warm start cleared, the wires' diagnostics those of that state)."""
        d = self.stepper.data
        d.qpos[:] = self.robot.model.qpos0
        d.qvel[:] = 0.0
        self.robot.set_drake_state(d, x_drake)
        context.get_mutable_discrete_state(self._state).SetFromVector(
            np.concatenate([d.qpos, d.qvel, np.zeros(self._nv)]))

    def _calc_state(self, context, output: BasicVector) -> None:
        x = context.get_discrete_state(self._state).value()
        nq = self._nq
        self.robot.drake_state(x[:nq], x[nq:nq + self._nv], output.get_mutable_value())

    def _calc_torques(self, context, output: BasicVector) -> None:
        self._load(context)
        r, d = self.robot, self.stepper.data
        command = self._command.Eval(context)
        out = output.get_mutable_value()
        if r.driver == "builtin_pd":
            _motor_law(command, d.qpos, d.qvel, r.actuated_qpos, r.actuated_dof,
                       r.scenario.actuators, out, builtin=True)
        else:
            _motor_law(command, d.qpos, d.qvel, r.actuated_qpos, r.actuated_dof,
                       r.scenario.actuators, out, builtin=False)

    def _calc_feet(self, context, output: BasicVector) -> None:
        # Deferred: mujoco (the optional [mujoco] extra).
        import mujoco
        self._load(context)
        m, d, r = self.stepper.model, self.stepper.data, self.robot
        mujoco.mj_kinematics(m, d)
        mujoco.mj_collision(m, d)
        feet = np.zeros(4)
        if d.ncon:
            geoms = d.contact.geom[:d.ncon][d.contact.dist[:d.ncon] < 0.0]
            for k, g in enumerate(r.foot_geoms):
                feet[k] = float(np.any(geoms == g))
        output.SetFromVector(feet)


def _motor_law(command, qpos, qvel, qpos_index, dof_index, actuators, out, builtin):
    if builtin:
        pd_torques(command, qpos, qvel, qpos_index, dof_index, float(actuators.effort_limit),
                   out)
    else:
        scratch = np.zeros(NUM_ACTUATORS)
        a1_controls(command, qpos, qvel, qpos_index, dof_index, float(actuators.effort_limit),
                    float(actuators.envelope_corner_speed), float(actuators.speed_limit),
                    scratch, np.arange(NUM_ACTUATORS), out)


def make_mujoco_station(scenario, meshcat=None, builder: DiagramBuilder | None = None,
                        gantry_height: float | None = None, visual: bool = True):
    """The station of the module docstring (arguments as `make_station`'s; the gantry is
    Drake's only: refused, naming the field)."""
    if gantry_height is not None:
        raise ScenarioError("physics.engine = mujoco: the spine bench's gantry (a welded "
                            "middle segment) is built for Drake only; run it with engine drake")
    own_builder = builder is None
    builder = DiagramBuilder() if own_builder else builder
    physics = builder.AddNamedSystem(MUJOCO_SYSTEM, MujocoPlant(scenario))
    robot = physics.robot
    period = 1.0 / scenario.rates.control_rate_hz
    kp, kd = default_gains(scenario)
    builtin = scenario.actuators.driver == "builtin_pd"
    validator = builder.AddNamedSystem(
        "command_validator", CommandValidator(np.concatenate([kp, kd]) if builtin else None))
    latency = scenario.actuators.latency_ticks
    hold = builder.AddNamedSystem(
        COMMAND_HOLD, ZeroOrderHold(period, COMMAND_SIZE) if latency == 0
        else DiscreteTimeDelay(period, latency, COMMAND_SIZE))
    builder.Connect(validator.get_output_port(), hold.get_input_port())
    builder.Connect(hold.get_output_port(), physics.GetInputPort("held_command"))
    builder.ExportInput(validator.get_input_port(), "tqbot.command")
    if physics.HasInputPort("spine_joint_command"):
        builder.ExportInput(physics.GetInputPort("spine_joint_command"), "spine.joint_command")
    state = physics.GetOutputPort("state")
    builder.ExportOutput(state, "tqbot.state")
    nx = robot.nq_drake + robot.nv_drake

    # The IMU on the middle segment: (q_WB, ω_W, v_W) selected from the state, as Drake's.
    selector = np.zeros((10, nx))
    q0, v0 = robot.base_q_drake, robot.nq_drake + robot.base_v_drake
    for row in range(4):
        selector[row, q0 + row] = 1.0
    for row in range(6):
        selector[4 + row, v0 + row] = 1.0
    motion = builder.AddNamedSystem("imu_true_motion", MatrixGain(selector))
    builder.Connect(state, motion.get_input_port())
    imu = builder.AddNamedSystem("imu", ImuSensor(scenario.imu, scenario.rates.imu_rate_hz,
                                                  scenario.seed,
                                                  scenario.rates.plant_time_step))
    builder.Connect(motion.get_output_port(), imu.GetInputPort("true_motion"))
    for name in ("attitude", "angular_velocity", "acceleration"):
        builder.ExportOutput(imu.GetOutputPort(name), f"imu.{name}")

    # What the motors report: q, dq of the 16 motors from the state, and their torques.
    index = dict(zip(robot.joint_names, robot.joint_q_drake))
    vindex = dict(zip(robot.joint_names, robot.joint_v_drake))
    mux = builder.AddNamedSystem("measured_joint_state_mux", Multiplexer([nx, NUM_ACTUATORS]))
    builder.Connect(state, mux.get_input_port(0))
    builder.Connect(physics.GetOutputPort("motor_torques"), mux.get_input_port(1))
    select = np.zeros((MEASURED_JOINT_STATE_SIZE, nx + NUM_ACTUATORS))
    for k, name in enumerate(ACTUATED_JOINTS):
        select[k, index[name]] = 1.0
        select[NUM_ACTUATORS + k, robot.nq_drake + vindex[name]] = 1.0
        select[2 * NUM_ACTUATORS + k, nx + k] = 1.0
    measured = builder.AddNamedSystem("measured_joint_state", MatrixGain(select))
    builder.Connect(mux.get_output_port(), measured.get_input_port())
    builder.ExportOutput(measured.get_output_port(), "tqbot.measured_joint_state")
    if physics.HasOutputPort("cable_tensions"):
        for name in ("tensions", "lengths", "slack"):
            builder.ExportOutput(physics.GetOutputPort(f"cable_{name}"), f"spine.cable_{name}")
    builder.ExportOutput(physics.GetOutputPort("foot_contact"), "tqbot.foot_contact")

    # The same model's geometry, posed from the MuJoCo state: contact queries and Meshcat.
    scene_graph = builder.AddNamedSystem("scene_graph", SceneGraph())
    plant = MultibodyPlant(0.0)
    plant.RegisterAsSourceForSceneGraph(scene_graph)
    add_ground(plant, scenario, visual or meshcat is not None)
    add_tqbot(plant, scenario, scene_graph)
    plant.Finalize()
    physics.kinematic_plant = plant
    to_pose = builder.AddNamedSystem("geometry_pose",
                                     MultibodyPositionToGeometryPose(plant))
    positions = builder.AddNamedSystem("positions", MatrixGain(np.eye(nx)[:robot.nq_drake]))
    builder.Connect(state, positions.get_input_port())
    builder.Connect(positions.get_output_port(), to_pose.get_input_port())
    builder.Connect(to_pose.get_output_port(),
                    scene_graph.get_source_pose_port(plant.get_source_id()))
    builder.ExportOutput(scene_graph.get_query_output_port(), "plant.geometry_query")
    if meshcat is not None:
        # The model's illustration geometry, posed from the MuJoCo state (Drake's
        # visualization config looks for a MultibodyPlant in the diagram: there is none).
        visualizer = MeshcatVisualizer.AddToBuilder(
            builder, scene_graph, meshcat, MeshcatVisualizerParams(
                publish_period=1.0 / scenario.rates.visualization_rate_hz,
                role=Role.kIllustration, prefix="illustration"))
        visualizer.set_name("meshcat_visualizer(illustration)")
        meshcat.SetCameraPose(CAMERA_POSITION, CAMERA_TARGET)
    if not own_builder:
        return None
    diagram = builder.Build()
    diagram.set_name("tqbot_station_mujoco")
    return diagram


__all__ = ["make_mujoco_station", "MujocoPlant", "MUJOCO_SYSTEM"]
