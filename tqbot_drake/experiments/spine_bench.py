"""Experiment 6, the spine bench test (SPEC §2.4), in simulation.

The middle segment is welded to a gantry, level, 1 m above the ground; the front and rear
segments hang from the cable spine with their legs held in the standing pose. The front
segment's desired posture sweeps each axis in turn — 0 → +A → −A → 0 in slow ramps with holds
— through the spine drive (rate limit, statics, winch commands, A1 winches, wires). IMUs on the
front and rear segments (the bench's sensors, with the scenario's noise) measure the result.

Per axis the report gives the commanded and achieved postures of both segments at the end of
each hold (mean over its last `HOLD_AVERAGE` s), the tracking error, the motion leaking into the
two other axes, the range of wire tensions and the number of slack events.
"""

import copy
import dataclasses
import json
import time
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, TrajectorySource, VectorLogSink
from pydrake.trajectories import PiecewisePolynomial

from tqbot_drake.actuators import pack_command
from tqbot_drake.atomic import write_text_atomic
from tqbot_drake.imu import add_imu
from tqbot_drake.leg_kinematics import standing_leg_angles
from tqbot_drake.model import LEG_JOINTS, MODEL_NAME, WINCH_JOINTS
from tqbot_drake.spine_drive import leg_part, make_spine_drive
from tqbot_drake.spine_statics import rear_posture, spine_posture
from tqbot_drake.station import (
    default_gains,
    get_plant,
    make_station,
    meshcat_recording,
    neutral_winch_command,
)

AXES = ("roll", "pitch", "yaw")
GANTRY_HEIGHT = 1.0  # [m] middle segment above the ground (assumed: the legs hang clear)
HOLD_AVERAGE = 0.3  # [s] averaged at the end of each hold


@dataclasses.dataclass
class BenchProfile:
    """The commanded sweep (all assumed: slow, as the thesis's bench)."""

    amplitude: float = np.radians(20.0)  # [rad] ± per axis (thesis)
    ramp_rate: float = 0.35  # [rad/s] of the command ramps (below the 1 rad/s limit)
    hold: float = 1.0  # [s] at +A, at −A and back at 0
    settle: float = 0.5  # [s] at 0 before each axis


def bench_schedule(axes, profile: BenchProfile):
    """Knot times (N), postures (N, 3) and per-axis segments of the commanded sweep.

    Each segment is a dict with ``axis``, ``start``, ``end`` and ``holds``: the end times of the
    +A and −A holds with their commanded front postures.
    """
    A, rate, hold = profile.amplitude, profile.ramp_rate, profile.hold
    times, postures, segments = [0.0], [np.zeros(3)], []
    t = 0.0

    def go(target, duration):
        nonlocal t
        t += duration
        times.append(t)
        postures.append(np.array(target, dtype=float))

    for axis in axes:
        k = AXES.index(axis)
        start = t
        go(postures[-1], profile.settle)
        holds = []
        for sign, distance in ((1.0, A), (-1.0, 2 * A)):
            target = np.zeros(3)
            target[k] = sign * A
            go(target, distance / rate)
            go(target, hold)
            holds.append((t, target))
        go(np.zeros(3), A / rate)
        go(np.zeros(3), hold)
        segments.append(dict(axis=axis, start=start, end=t, holds=holds))
    return np.array(times), np.array(postures), segments


def front_segment_load(plant, context):
    """(mass [kg], p_Com (3) in the front joint's Σ0) of everything the front spine joint
    carries — the segment, its two legs, the spine's light links — in the current pose."""
    instance = plant.GetModelInstanceByName(MODEL_NAME)
    X_WS = plant.GetBodyByName("front", instance).EvalPoseInWorld(context)
    carried, stack = [], [plant.GetBodyByName("front_spine_link1", instance)]
    children = {}
    for index in plant.GetJointIndices(instance):
        joint = plant.get_joint(index)
        children.setdefault(int(joint.parent_body().index()), []).append(joint.child_body())
    while stack:
        body = stack.pop()
        carried.append(body)
        stack.extend(children.get(int(body.index()), []))
    mass = sum(b.get_mass(context) for b in carried)
    p_WCom = sum(b.get_mass(context) * b.EvalPoseInWorld(context).multiply(
        b.CalcCenterOfMassInBodyFrame(context)) for b in carried) / mass
    return mass, X_WS.inverse().multiply(p_WCom)


def _hanging_leg_command(scenario):
    """Leg motors hold the standing joint angles (no ground, so no weight feed-forward)."""
    q = standing_leg_angles(scenario).reshape(12)
    kp, kd = default_gains(scenario)
    return leg_part(pack_command(np.concatenate([q, np.zeros(4)]), 0.0, kp, kd, 0.0)), q


def run_spine_bench(scenario, axes=AXES, gravity_compensation: bool = False,
                    profile: BenchProfile | None = None, meshcat=None) -> dict:
    """Runs the bench for the scenario's spine configuration; returns the report and logs.

    Args:
        scenario: the `Scenario` (its spine configuration is the one tested).
        axes: which of roll, pitch, yaw to sweep, in order.
        gravity_compensation: add the front segment's weight to the statics.
        profile: the commanded sweep.
        meshcat: when given, the run is recorded there (`meshcat.StaticHtml()` then replays it).
    """
    scenario = copy.deepcopy(scenario)
    scenario.robot.spine.model = "cables"
    profile = profile or BenchProfile()
    configuration = scenario.robot.spine.configuration
    times, postures, segments = bench_schedule(axes, profile)
    builder = DiagramBuilder()
    station = builder.AddNamedSystem("station", make_station(scenario, meshcat,
                                                             gantry_height=GANTRY_HEIGHT))
    plant = get_plant(station)
    instance = plant.GetModelInstanceByName(MODEL_NAME)
    leg_command, leg_angles = _hanging_leg_command(scenario)
    plant_context = plant.CreateDefaultContext()
    for name, q in zip(LEG_JOINTS, leg_angles):
        plant.GetJointByName(name, instance).set_angle(plant_context, q)
    load = front_segment_load(plant, plant_context) if gravity_compensation else None
    drive = builder.AddNamedSystem("spine_drive", make_spine_drive(scenario, load))
    desired = builder.AddNamedSystem("desired_posture", TrajectorySource(
        PiecewisePolynomial.FirstOrderHold(times, postures.T)))
    legs = builder.AddNamedSystem("leg_hold", ConstantVectorSource(leg_command))
    builder.Connect(desired.get_output_port(), drive.GetInputPort("desired_posture"))
    builder.Connect(legs.get_output_port(), drive.GetInputPort("leg_command"))
    builder.Connect(drive.GetOutputPort("command"), station.GetInputPort("tqbot.command"))
    rate = scenario.rates.imu_rate_hz
    logs = {}
    for side in ("front", "rear"):
        imu = add_imu(builder, plant, plant.GetBodyByName(side, instance), scenario.imu, rate,
                      scenario.seed + (1 if side == "front" else 2), f"{side}_imu",
                      source=station)
        logs[side] = imu.GetOutputPort("attitude")
    logs["command"] = drive.GetOutputPort("posture")
    logs["status"] = drive.GetOutputPort("status")
    logs["tensions"] = station.GetOutputPort("spine.cable_tensions")
    logs["slack"] = station.GetOutputPort("spine.cable_slack")
    sinks = {}
    for name, port in logs.items():
        sinks[name] = builder.AddNamedSystem(f"{name}_log", VectorLogSink(port.size(),
                                                                          1.0 / rate))
        builder.Connect(port, sinks[name].get_input_port())
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    for name, q in zip(LEG_JOINTS, leg_angles):
        plant.GetJointByName(name, instance).set_angle(plant_context, q)
    for name, psi in zip(WINCH_JOINTS, neutral_winch_command(scenario)[0]):
        plant.GetJointByName(name, instance).set_angle(plant_context, psi)
    simulator.Initialize()
    with meshcat_recording(station, meshcat):
        start = time.perf_counter()
        simulator.AdvanceTo(float(times[-1]))
        wall = time.perf_counter() - start
    data = {name: sink.FindLog(context) for name, sink in sinks.items()}
    t = data["front"].sample_times()
    series = dict(
        time=t,
        front=_postures_from_quaternions(data["front"].data().T),
        rear=_postures_from_quaternions(data["rear"].data().T),
        command=data["command"].data().T,
        status=data["status"].data().T[:, 0],
        tensions=data["tensions"].data().T,
        slack=data["slack"].data().T)
    series["rear_command"] = rear_posture(series["command"], configuration)
    report = {axis_segment["axis"]: _segment_report(series, axis_segment, configuration)
              for axis_segment in segments}
    return dict(configuration=configuration, gravity_compensation=gravity_compensation,
                simulated_s=float(times[-1]), realtime_factor=float(times[-1] / wall),
                axes=report, series=series, segments=segments)


def _postures_from_quaternions(quaternions):
    """(roll, pitch, yaw) of each segment quaternion (w, x, y, z) relative to the level middle."""
    q = quaternions / np.linalg.norm(quaternions, axis=1, keepdims=True)
    w, x, y, z = q.T
    R = np.empty((len(q), 3, 3))
    R[:, 0, 0], R[:, 0, 1], R[:, 0, 2] = 1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (
        x * z + w * y)
    R[:, 1, 0], R[:, 1, 1], R[:, 1, 2] = 2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (
        y * z - w * x)
    R[:, 2, 0], R[:, 2, 1], R[:, 2, 2] = 2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (
        x * x + y * y)
    return spine_posture(R)


def _segment_report(series, segment, configuration):
    t = series["time"]
    k = AXES.index(segment["axis"])
    others = [i for i in range(3) if i != k]
    inside = (t >= segment["start"]) & (t <= segment["end"])
    holds = []
    for end, target in segment["holds"]:
        window = (t > end - HOLD_AVERAGE) & (t <= end)
        front = series["front"][window].mean(axis=0)
        rear = series["rear"][window].mean(axis=0)
        rear_target = rear_posture(target, configuration)
        holds.append(dict(
            commanded_front_deg=float(np.degrees(target[k])),
            achieved_front_deg=float(np.degrees(front[k])),
            commanded_rear_deg=float(np.degrees(rear_target[k])),
            achieved_rear_deg=float(np.degrees(rear[k])),
            front_error_deg=float(np.degrees(front[k] - target[k])),
            rear_error_deg=float(np.degrees(rear[k] - rear_target[k]))))
    slack = series["slack"][inside]
    slack_events = int(np.sum((slack[1:] > 0.5) & (slack[:-1] < 0.5)))
    tensions = series["tensions"][inside]
    front_leak = np.abs(series["front"][inside][:, others]).max()
    rear_leak = np.abs(series["rear"][inside][:, others]).max()
    return dict(
        holds=holds,
        max_front_error_deg=max(abs(h["front_error_deg"]) for h in holds),
        max_rear_error_deg=max(abs(h["rear_error_deg"]) for h in holds),
        front_leakage_deg=float(np.degrees(front_leak)),
        rear_leakage_deg=float(np.degrees(rear_leak)),
        min_tension_n=float(tensions.min()), max_tension_n=float(tensions.max()),
        slack_events=slack_events,
        statics_held_s=float(np.sum(series["status"][inside] > 0) * (t[1] - t[0])))


def plot_bench(result, path: Path) -> Path:
    """Commanded vs achieved angles of both segments and the wire tensions, per axis."""
    # Deferred: matplotlib (slow to load, only plots need it).
    import matplotlib
    matplotlib.use("Agg")
    # Deferred: matplotlib (slow to load, only plots need it).
    import matplotlib.pyplot as plt
    series = result["series"]
    t = series["time"]
    fig, axs = plt.subplots(4, 1, figsize=(10, 10), sharex=True)
    for k, axis in enumerate(AXES):
        ax = axs[k]
        ax.plot(t, np.degrees(series["command"][:, k]), "k--", label="front commanded")
        ax.plot(t, np.degrees(series["front"][:, k]), label="front (IMU)")
        ax.plot(t, np.degrees(series["rear_command"][:, k]), ":", color="grey",
                label="rear commanded")
        ax.plot(t, np.degrees(series["rear"][:, k]), label="rear (IMU)")
        ax.set_ylabel(f"{axis} [deg]")
        ax.grid(True, alpha=0.3)
    axs[0].legend(loc="upper right", fontsize=8, ncol=2)
    axs[3].plot(t, series["tensions"])
    axs[3].set_ylabel("wire tension [N]")
    axs[3].set_xlabel("time [s]")
    axs[3].grid(True, alpha=0.3)
    gravity = " + gravity term" if result["gravity_compensation"] else ""
    fig.suptitle(f"Spine bench, configuration {result['configuration']}{gravity}")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def bench_report(results) -> dict:
    """The JSON object of `tqbot spine-bench --json`: per configuration, per axis."""
    out = {}
    for result in results:
        key = f"config_{result['configuration']}" + ("_gravity" if result[
            "gravity_compensation"] else "")
        out[key] = dict(realtime_factor=result["realtime_factor"], **result["axes"])
    return out


def write_json(report, path: Path) -> None:
    """Writes a report atomically (temporary file, then rename)."""
    write_text_atomic(path, json.dumps(report, indent=2))


__all__ = ["run_spine_bench", "bench_schedule", "BenchProfile", "front_segment_load",
           "plot_bench", "bench_report", "write_json", "AXES"]
