"""``tqbot replay-log FILE``: what an LCM event log of a bridge run says, as plots (and Meshcat).

Reads the status and command channels of a log written by the bridge, by ``lcm-logger`` or
replayed with ``lcm-logplayer`` and re-logged. Plots (under ``--out``):

* ``joints.png``: commanded q vs measured q for each of the 16 motors;
* ``imu.png``: roll and pitch (from the IMU quaternion) and the body rates;
* ``feet.png``: each foot's contact as its force sensor reports it (blank where the statuses
  carry none: a driver without foot sensors);
* ``bridge.png``: the bridge's mode, and its applied/rejected/clamped counters, over time.

With ``--html`` the measured joint angles (and the IMU attitude of the middle segment, the
base fixed in place: a log has no position) animate the robot model in a Meshcat replay.
"""

import json
from pathlib import Path

import lcm
import numpy as np

from tqbot_drake.atomic import write_text_atomic
from tqbot_drake.errors import UserError
from tqbot_drake.metrics import roll_pitch_yaw
from tqbot_drake.wire.config import NUM_MOTORS, load_hardware_config
from tqbot_drake.wire.lcmtypes.tqbot_lcm import tqbot_command_t, tqbot_status_t
from tqbot_drake.wire.messages import MODE_NAMES, REJECTION_KINDS


def read_log(path, status_channel="TQBOT_STATUS", command_channel="TQBOT_COMMAND") -> dict:
    """Status and command series of a log: {"status": {...arrays}, "command": {...},
    "undecodable": count}. Times are the messages' utime [s]."""
    path = Path(path)
    if not path.is_file():
        raise UserError(f"log file {str(path)!r} does not exist")
    statuses, commands, bad = [], [], 0
    try:
        log = lcm.EventLog(str(path), "r")
    except OSError as e:
        raise UserError(f"{str(path)!r} is not an LCM event log: {e}") from None
    for event in log:
        try:
            if event.channel == status_channel:
                statuses.append(tqbot_status_t.decode(event.data))
            elif event.channel == command_channel:
                commands.append(tqbot_command_t.decode(event.data))
        except Exception:  # noqa: BLE001 — the fuzz test's random bytes end up in logs too
            bad += 1
    if not statuses:
        raise UserError(f"{str(path)!r} holds no {status_channel} message")
    statuses = [s for s in statuses if s.num_motors == NUM_MOTORS]
    commands = [c for c in commands if c.num_motors == NUM_MOTORS
                and np.isfinite(np.concatenate([c.q, c.kp])).all()]
    status = dict(
        t=np.array([s.utime for s in statuses]) * 1e-6,
        sequence=np.array([s.sequence for s in statuses]),
        q=np.array([s.q for s in statuses]), dq=np.array([s.dq for s in statuses]),
        tau=np.array([s.tau_est for s in statuses]),
        quaternion=np.array([s.imu_quaternion if s.imu_valid else [1.0, 0, 0, 0]
                             for s in statuses]),
        rate=np.array([s.imu_angular_velocity for s in statuses]),
        # (n, 4) 1 / 0 per foot (LF, LR, RF, RR), NaN in statuses without foot readings.
        feet=np.array([np.asarray(s.foot_contact, float) if s.feet_valid else np.full(4, np.nan)
                       for s in statuses]),
        mode=np.array([s.mode for s in statuses]),
        applied=np.array([s.commands_applied for s in statuses]),
        clamped=np.array([s.commands_clamped for s in statuses]),
        rejected=np.array([s.rejected_total for s in statuses]),
        rejected_by_kind={k: int(getattr(statuses[-1], f"rejected_{k}"))
                          for k in REJECTION_KINDS})
    command = dict(t=np.array([c.utime for c in commands]) * 1e-6,
                   q=np.array([c.q for c in commands]).reshape(-1, NUM_MOTORS),
                   mode=np.array([c.mode for c in commands]))
    return dict(status=status, command=command, undecodable=bad)


def summarize(data) -> dict:
    s, c = data["status"], data["command"]
    return dict(statuses=len(s["t"]), commands=len(c["t"]),
                duration_s=float(s["t"][-1] - s["t"][0]),
                final_mode=MODE_NAMES[int(s["mode"][-1])],
                modes_seen=sorted({MODE_NAMES[int(m)] for m in s["mode"]}),
                commands_applied=int(s["applied"][-1]), commands_clamped=int(s["clamped"][-1]),
                rejected=int(s["rejected"][-1]), rejected_by_kind=s["rejected_by_kind"],
                undecodable_events=data["undecodable"],
                feet_valid_statuses=int(np.isfinite(s["feet"][:, 0]).sum()))


def plot_log(data, out: Path) -> list[Path]:
    # Deferred: matplotlib (slow to load, only plots need it).
    import matplotlib
    matplotlib.use("Agg")
    # Deferred: matplotlib (slow to load, only plots need it).
    import matplotlib.pyplot as plt

    # Deferred: pydrake (not on the robot's computer).
    from tqbot_drake.model import ACTUATED_JOINTS
    out.mkdir(parents=True, exist_ok=True)
    s, c = data["status"], data["command"]
    paths = []

    def save(fig, axes, name):
        for ax in axes:
            ax.grid(True)
        fig.tight_layout()
        paths.append(out / name)
        fig.savefig(paths[-1], dpi=90)
        plt.close(fig)

    fig, axes = plt.subplots(4, 4, figsize=(14, 9), sharex=True)
    for k, ax in enumerate(axes.flat):
        ax.plot(s["t"], s["q"][:, k], label="measured")
        if len(c["t"]):
            ax.plot(c["t"], c["q"][:, k], "--", label="commanded")
        ax.set_title(ACTUATED_JOINTS[k], fontsize=9)
    axes[0, 0].legend(fontsize=8)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    save(fig, axes.flat, "joints.png")
    rp = roll_pitch_yaw(s["quaternion"])
    fig, (a, b) = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    a.plot(s["t"], rp[:, 0], label="roll")
    a.plot(s["t"], rp[:, 1], label="pitch")
    a.set(ylabel="[rad]")
    for i, name in enumerate("xyz"):
        b.plot(s["t"], s["rate"][:, i], label=f"ω_{name}")
    b.set(ylabel="[rad/s]", xlabel="t [s]")
    a.legend()
    b.legend()
    save(fig, (a, b), "imu.png")
    fig, ax = plt.subplots(figsize=(8, 3))
    legs = ("LF", "LR", "RF", "RR")  # the status's order
    for k in range(4):  # stacked: leg k at 1.5 k, up 0.8 while touching
        ax.step(s["t"], 1.5 * k + 0.8 * s["feet"][:, k], where="post")
    ax.set_yticks([1.5 * k + 0.4 for k in range(4)], legs)
    ax.set(xlabel="t [s]", title="foot contact (up: touching)" if np.isfinite(s["feet"]).any()
           else "no foot sensor readings in this log")
    save(fig, (ax,), "feet.png")
    fig, (a, b) = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    a.step(s["t"], s["mode"], where="post")
    a.set_yticks(list(MODE_NAMES), list(MODE_NAMES.values()))
    a.set(ylabel="bridge mode")
    for key in ("applied", "clamped", "rejected"):
        b.plot(s["t"], s[key], label=key)
    b.set(ylabel="commands", xlabel="t [s]")
    b.legend()
    save(fig, (a, b), "bridge.png")
    return paths


def meshcat_replay(data, scenario, html: Path, rate_hz: float = 50.0) -> None:
    """The measured joints (and IMU attitude) on the model, recorded to a static HTML."""
    # Deferred: pydrake (not on the robot's computer).
    from pydrake.common.eigen_geometry import Quaternion
    from pydrake.math import RigidTransform, RotationMatrix
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.visualization import AddDefaultVisualization

    # Deferred: pydrake (not on the robot's computer).
    from tqbot_drake.model import ACTUATED_JOINTS, MODEL_NAME
    from tqbot_drake.station import add_plant, make_meshcat
    meshcat = make_meshcat()
    builder = DiagramBuilder()
    plant, _, instance = add_plant(builder, scenario, visual=True)
    AddDefaultVisualization(builder, meshcat)
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    joints = [plant.GetJointByName(n, instance) for n in ACTUATED_JOINTS]
    middle = plant.GetBodyByName("middle", plant.GetModelInstanceByName(MODEL_NAME))
    s = data["status"]
    height = scenario.stand.leg_height + scenario.robot.leg.foot_radius
    meshcat.StartRecording(frames_per_second=rate_hz, set_visualizations_while_recording=False)
    last = -np.inf
    for k, t in enumerate(s["t"] - s["t"][0]):
        if t - last < 1.0 / rate_hz:
            continue
        last = t
        context.SetTime(t)
        for joint, q in zip(joints, s["q"][k]):
            joint.set_angle(plant_context, q)
        w, x, y, z = s["quaternion"][k] / np.linalg.norm(s["quaternion"][k])
        plant.SetFreeBodyPose(plant_context, middle, RigidTransform(
            RotationMatrix(Quaternion(w, x, y, z)), [0.0, 0.0, height]))
        diagram.ForcedPublish(context)
    meshcat.StopRecording()
    meshcat.PublishRecording()
    write_text_atomic(html, meshcat.StaticHtml())


def replay_log(path, out="out/replay_log", scenario_file=None, html=None) -> dict:
    """`tqbot replay-log`: reads, plots, optionally replays in Meshcat; returns the summary."""
    hw = load_hardware_config(scenario_file)
    data = read_log(path, hw.status_channel, hw.command_channel)
    out = Path(out)
    summary = summarize(data)
    summary["plots"] = [str(p) for p in plot_log(data, out)]
    if html:
        # Deferred: pydrake (not on the robot's computer).
        from tqbot_drake.scenario import load_scenario
        scenario = load_scenario(scenario_file) if scenario_file else load_scenario()
        meshcat_replay(data, scenario, Path(html))
        summary["html"] = str(html)
    write_text_atomic(out / "summary.json", json.dumps(summary, indent=2) + "\n")
    return summary


__all__ = ["read_log", "summarize", "plot_log", "meshcat_replay", "replay_log"]
