"""The main job: TQbot walks a gait on flat ground, and the numbers say how well.

`make_walking_diagram` wires `make_controller` to `make_station`; `run_walk` simulates it from
the standing pose (the CPG's amplitudes and offsets grow from zero, time constant 50 ms) and
computes the metrics of `tqbot_drake.metrics` from the middle segment's logged state.
"""

import copy
import time

import numpy as np
from pydrake.math import RollPitchYaw
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource, TrajectorySource, VectorLogSink
from pydrake.trajectories import PiecewisePolynomial

from tqbot_drake import metrics
from tqbot_drake.actuators import unpack_command
from tqbot_drake.controller import (  # the controller's wiring, used here and on the robot
    FEEDBACK_SIGNALS,
    add_controller,
    gait_schedule,
)
from tqbot_drake.fast_loop import fast_walk, make_fast_walker
from tqbot_drake.foot_contact import GroundContacts
from tqbot_drake.metrics import LOG_RATE_HZ, WalkResult, roll_pitch_yaw
from tqbot_drake.model import LEG_NAMES, MODEL_NAME, add_tqbot
from tqbot_drake.station import (
    add_plant,
    frame_path,
    get_plant,
    make_station,
    meshcat_recording,
    set_held_command,
    set_standing_state,
    standing_command,
)


class BodyContactMonitor(LeafSystem):
    """Records, at a fixed rate, whether a body segment (front, middle, rear) touches the
    ground (`GroundContacts`).

    Legs touching the ground (a calf brushing it) are not a fall; the trunk touching it is.

    .. pydrake_system::

        name: BodyContactMonitor
        input_ports:
        - geometry_query

    Its samples (time, touching) accumulate in ``samples`` (a publish event; no state).
    """

    def __init__(self, plant, rate_hz: float = LOG_RATE_HZ):
        super().__init__()
        self._contacts = GroundContacts(plant)
        self._query = self.DeclareAbstractInputPort(
            "geometry_query", plant.get_geometry_query_input_port().Allocate())
        self.samples = []
        self.DeclarePeriodicPublishEvent(1.0 / rate_hz, 0.0, self._record)

    def _record(self, context):
        _, trunk = self._contacts.classify(self._query.Eval(context))
        self.samples.append((context.get_time(), trunk))


_WALKERS = {}  # per process: scenario → a fast-loop walker to reuse (run_walk)


def make_walking_diagram(scenario, schedule, meshcat=None, topology: str = "divergent_2",
                         initial_phases=None, feedback=None, command: float | None = None,
                         loggers: bool = True, visual: bool = True):
    """Controller + station (+ a feedback system) + loggers. Returns (diagram, parts).

    Args:
        scenario: the `Scenario` (its ``terrain`` gives the ground).
        schedule: [(start, Gait), ...] (`gait_schedule`).
        meshcat: draw the run there.
        topology, initial_phases: the CPG's (see `make_controller`).
        feedback: a System (or a factory ``scenario → System``) whose ``feedback`` output (45:
            F^x, F^r, F^v, SPEC eq. 4.17) drives the controller's ``feedback`` port in the
            closed loop, e.g. a learned policy (`tqbot_drake.rl.policy.load_policy_system`).
            Its inputs are wired by name from `FEEDBACK_SIGNALS`; a ``command`` input gets
            `command`, and any other input (a training env's ``action``) is exported as
            ``policy.<name>``.
        command: [m/s] the value of the feedback system's ``command`` input (a constant
            source); None exports that input as ``policy.command``.
        loggers: add the 50 Hz state, set-point and stance loggers and the body-contact monitor
            (the learning envs, which measure for themselves, leave them out).
        visual: false skips rough blocks' illustration geometry.

    ``parts`` holds ``station``, ``controller``, ``feedback`` (or None) and with loggers
    ``state_log``, ``setpoint_log``, ``stance_log`` and ``contact_monitor``.
    """
    builder = DiagramBuilder()
    station = builder.AddNamedSystem("station", make_station(scenario, meshcat, visual=visual))
    parts = add_controller(builder, station, scenario, schedule, topology, initial_phases,
                           feedback, command)
    if loggers:
        parts.update(_add_loggers(builder, station, parts["controller"]))
    diagram = builder.Build()
    diagram.set_name("tqbot_walking")
    return diagram, parts


def _add_loggers(builder, station, controller) -> dict:
    """The 50 Hz state, set-point and stance loggers and the body-contact monitor."""
    period = 1.0 / LOG_RATE_HZ
    parts = {}
    for key, system, port in (("state_log", station, "tqbot.state"),
                              ("setpoint_log", controller, "setpoints"),
                              ("stance_log", controller, "stance_weight")):
        output = system.GetOutputPort(port)
        parts[key] = builder.AddNamedSystem(key, VectorLogSink(output.size(), period))
        builder.Connect(output, parts[key].get_input_port())
    parts["contact_monitor"] = builder.AddNamedSystem("body_contact_monitor",
                                                      BodyContactMonitor(get_plant(station)))
    builder.Connect(station.GetOutputPort("plant.geometry_query"),
                    parts["contact_monitor"].get_input_port())
    return parts


def run_walk(scenario, gait="trot", duration: float = 20.0, meshcat=None,
             yaw_offset: float | None = None, spine_model: str | None = None,
             configuration: int | None = None, stop_on_fall: bool = True,
             schedule=None, initial_phases=None, feedback=None,
             command: float | None = None, start_xy=(0.0, 0.0)) -> WalkResult:
    """Simulates a gait from the standing pose, on the scenario's terrain.

    Args:
        scenario: the `Scenario` (copied; the overrides below apply to the copy).
        gait: a gait name from the library, or a `Gait`.
        duration: [s] simulated.
        meshcat: record the run there (save `meshcat.StaticHtml()` for a replay).
        yaw_offset: spine yaw offset X_3 [rad] (turning; negative left).
        spine_model: "cables" or "joints" (the scenario's when None).
        configuration: spine configuration 1 or 2 (the scenario's when None).
        stop_on_fall: end the simulation at the first second with a fall detected.
        schedule: a full gait schedule instead of `gait` and `yaw_offset`.
        initial_phases: (16,) CPG start phases (default: the gait's lags).
        feedback: a feedback system, or a factory ``scenario → System`` (called with the
            overridden scenario: a policy's reference pose depends on the spine model), in the
            loop (see `make_walking_diagram`); `tqbot_drake.rl.walk.walk_policy` walks a
            trained policy with its own gait.
        command: [m/s] the feedback system's speed command input.
        start_xy: [m] where the middle segment starts (on flat ground any start is the same
            physics; a millimetre apart, two runs show how sensitive a walk is to its start).

    With ``physics.engine: mujoco`` (or on Drake ``physics.loop: fast``, the cable spine), no
    Meshcat and no feedback system, the walk runs through the fast loop
    (`tqbot_drake.fast_loop.fast_walk`), which repeats this Diagram exactly.
    """
    start_xy = tuple(float(v) for v in start_xy)
    if len(start_xy) != 2 or not np.all(np.isfinite(start_xy)):
        raise ValueError(f"start_xy {start_xy}: two finite values [m]")
    scenario = copy.deepcopy(scenario)
    if spine_model is not None:
        scenario.robot.spine.model = spine_model
    if configuration is not None:
        scenario.robot.spine.configuration = configuration
    schedule = schedule or gait_schedule(gait, yaw_offset)
    fast = scenario.physics.engine == "mujoco" or (
        scenario.physics.loop == "fast" and scenario.robot.spine.model == "cables")
    if fast and meshcat is None and feedback is None:
        # The same walk through the fast loop: identical to this Diagram to the last digit
        # (tests/test_fast_loop.py), faster; one walker per scenario and process (a study's
        # worker builds its station once).
        key = repr(scenario)  # every field, the plant's config included
        walker = _WALKERS.get(key)
        if walker is None:
            walker = make_fast_walker(scenario, schedule, initial_phases=initial_phases)
            if len(_WALKERS) < 4:
                _WALKERS[key] = walker
        return fast_walk(scenario, duration=duration, schedule=schedule,
                         initial_phases=initial_phases, start_xy=start_xy,
                         stop_on_fall=stop_on_fall, walker=walker)
    diagram, parts = make_walking_diagram(scenario, schedule, meshcat,
                                          initial_phases=initial_phases, feedback=feedback,
                                          command=command)
    station = parts["station"]
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    prepare_walk(parts, context, scenario, xy=start_xy)
    simulator.Initialize()
    with meshcat_recording(station, meshcat):
        start = time.perf_counter()
        t = 0.0
        while t < duration - 1e-9:
            t = min(duration, t + 1.0)
            simulator.AdvanceTo(t)
            if stop_on_fall and _fall_so_far(parts, context) is not None:
                break
        wall = time.perf_counter() - start
    result = _result(scenario, schedule, parts, context, t, wall)
    frame_path(meshcat, result.base_positions)  # the replay keeps the robot in view
    return result


def prepare_walk(parts, context, scenario, **pose) -> None:
    """Standing pose (`pose`: `set_standing_state`'s xy, heading, heights), CPG soft start, and
    the motors holding the controller's first command."""
    station, controller = parts["station"], parts["controller"]
    set_standing_state(station, context, scenario, **pose)
    cpg = controller.GetSubsystemByName("cpg")
    cpg.SetSoftStart(cpg.GetMyMutableContextFromRoot(context))
    set_held_command(station, context, controller.GetOutputPort("tqbot.command").Eval(
        controller.GetMyContextFromRoot(context)))


def _rpy_from_state(x):
    return roll_pitch_yaw(x[:, 0:4])


def _fall_so_far(parts, context):
    x = parts["state_log"].FindLog(context).data().T
    rpy = _rpy_from_state(x)
    contact = [touching for _, touching in parts["contact_monitor"].samples]
    return metrics.detect_fall(rpy[:, 0], rpy[:, 1], contact)


def _result(scenario, schedule, parts, context, simulated, wall) -> WalkResult:
    log = parts["state_log"].FindLog(context)
    times, x = log.sample_times(), log.data().T
    rpy = _rpy_from_state(x)
    xyz = x[:, 4:7]
    contact = np.array([touching for _, touching in parts["contact_monitor"].samples])
    reason = metrics.detect_fall(rpy[:, 0], rpy[:, 1], contact)
    fall_time = None
    if reason is not None:
        tilted = np.nonzero(metrics.tilt(rpy[:, 0], rpy[:, 1]) > metrics.FALL_TILT)[0]
        touched = np.nonzero(contact)[0] if len(contact) else np.array([], dtype=int)
        candidates = ([times[tilted[0]]] if len(tilted) else []) + (
            [parts["contact_monitor"].samples[touched[0]][0]] if len(touched) else [])
        fall_time = float(min(candidates))
    heading = float(rpy[0, 2])
    displacement = metrics.net_displacement(xyz, heading)
    plant = get_plant(parts["station"])
    nq = plant.num_positions(plant.GetModelInstanceByName(MODEL_NAME))
    gait = schedule[0][1].name if len(schedule) == 1 else "+".join(g.name for _, g in schedule)
    return WalkResult(
        gait=gait, duration_s=float(simulated),
        stability_value=metrics.stability_value(rpy[:, 0], rpy[:, 1]),
        travel_distance_m=metrics.travel_distance(xyz),
        net_displacement_m=(float(displacement[0]), float(displacement[1])),
        mean_speed_mps=float(displacement[0] / simulated),
        fell=reason is not None, fall_reason=reason, fall_time_s=fall_time,
        realtime_factor=float(simulated / wall), times=times, base_positions=xyz,
        base_roll_pitch_yaw=rpy,
        setpoints=parts["setpoint_log"].FindLog(context).data().T,
        stance_weight=parts["stance_log"].FindLog(context).data().T,
        joint_positions=x[:, 7:nq])


def build_bare_plant(scenario):
    """The same robot with only C++ systems: built-in PD motors fed by constant sources, and the
    spine held straight by the built-in PD servos of the "joints" spine model (no cables)."""
    scenario = copy.deepcopy(scenario)
    scenario.actuators.driver = "builtin_pd"
    scenario.robot.spine.model = "joints"
    builder = DiagramBuilder()
    plant, _, instance = add_plant(builder, scenario)
    mass = plant.CalcTotalMass(plant.CreateDefaultContext(), [instance])
    blocks = unpack_command(standing_command(scenario, mass))
    servos = plant.num_actuators(instance) - blocks.shape[1]
    desired_state = np.concatenate([blocks[0], np.zeros(servos), blocks[1], np.zeros(servos)])
    desired = builder.AddSystem(ConstantVectorSource(desired_state))
    feedforward = builder.AddSystem(ConstantVectorSource(np.concatenate([blocks[4],
                                                                          np.zeros(servos)])))
    builder.Connect(desired.get_output_port(), plant.get_desired_state_input_port(instance))
    builder.Connect(feedforward.get_output_port(), plant.get_actuation_input_port(instance))
    return builder.Build(), plant


def time_simulation(diagram, prepare, duration):
    """[s] Wall time of advancing ``diagram`` by ``duration`` from ``prepare(context)``
    (a fresh Simulator, initialised; the build and initialisation not timed)."""
    simulator = Simulator(diagram)
    prepare(simulator.get_mutable_context())
    simulator.Initialize()
    start = time.perf_counter()
    simulator.AdvanceTo(duration)
    return time.perf_counter() - start


def standing_bare(scenario):
    """(bare plant, its standing pose's prepare) for `time_simulation`."""
    diagram, plant = build_bare_plant(scenario)

    return diagram, lambda context: set_standing_state(plant, context, scenario)


def walking_replay(scenario, duration: float):
    """The station alone (cable spine, no controller) replaying the commands a trot sent over
    `duration` — read at every control tick of one walking run, fed back through a C++
    zero-order-hold trajectory: what the walking diagram costs without its controller, the
    physics floor of walking."""

    walking, parts = make_walking_diagram(scenario, gait_schedule("trot"), loggers=False)
    simulator = Simulator(walking)
    context = simulator.get_mutable_context()
    prepare_walk(parts, context, scenario)
    simulator.Initialize()
    controller = parts["controller"]
    command = controller.GetOutputPort("tqbot.command")
    period = 1.0 / scenario.rates.control_rate_hz
    ticks = np.arange(int(np.ceil(duration / period)) + 1) * period
    commands = []
    for t in ticks:  # the command the hold samples at t (the state before the tick's update)
        simulator.AdvanceTo(t)
        commands.append(command.Eval(controller.GetMyContextFromRoot(context)).copy())
    commands = np.array(commands).T
    source = PiecewisePolynomial.ZeroOrderHold(np.append(ticks, ticks[-1] + period),
                                               np.column_stack([commands, commands[:, -1]]))
    builder = DiagramBuilder()
    station = builder.AddNamedSystem("station", make_station(scenario))
    feed = builder.AddSystem(TrajectorySource(source))
    builder.Connect(feed.get_output_port(), station.GetInputPort("tqbot.command"))
    diagram = builder.Build()

    def prepare(context):
        set_standing_state(station, context, scenario)
        set_held_command(station, context, commands[:, 0])
    return diagram, prepare


def gait_metrics(scenario, result, contact_tolerance: float = 0.002) -> dict:
    """Duty factor and foot slip of a walk on flat ground, from its 50 Hz states: each foot's
    centre from the model's kinematics; a foot is down while its centre is within
    ``contact_tolerance`` [m] of the foot radius above the ground (both engines' contact is
    compliant, by under a millimetre at rest). ``duty_factor``: the mean fraction of samples a
    foot is down; ``slip_mps``: the mean horizontal speed of a foot between two samples it is
    down in, [m/s]."""
    plant = MultibodyPlant(0.0)
    instance = add_tqbot(plant, scenario)
    plant.Finalize()
    context = plant.CreateDefaultContext()
    feet = [plant.GetBodyByName(f"{leg}_foot", instance) for leg in LEG_NAMES]
    rpy = np.asarray(result.base_roll_pitch_yaw)
    positions = np.zeros((len(rpy), 4, 3))
    for k, (angles, xyz, joints) in enumerate(zip(rpy, result.base_positions,
                                                  result.joint_positions)):
        quaternion = RollPitchYaw(angles).ToQuaternion().wxyz()
        plant.SetPositions(context, instance, np.concatenate([quaternion, xyz, joints]))
        positions[k] = [f.EvalPoseInWorld(context).translation() for f in feet]
    down = positions[:, :, 2] <= scenario.robot.leg.foot_radius + contact_tolerance
    dt = np.diff(result.times)[:, None]
    both = down[1:] & down[:-1]
    step = np.linalg.norm(np.diff(positions[:, :, :2], axis=0), axis=2) / dt
    return dict(duty_factor=float(down.mean()),
                duty_factor_per_foot=down.mean(axis=0).round(4).tolist(),
                slip_mps=float(step[both].mean()) if both.any() else 0.0)


__all__ = ["run_walk", "make_walking_diagram", "add_controller", "prepare_walk", "gait_metrics",
           "walking_replay", "build_bare_plant", "standing_bare", "time_simulation",
           "gait_schedule", "FEEDBACK_SIGNALS",
           "WalkResult", "BodyContactMonitor", "GroundContacts", "LOG_RATE_HZ"]
