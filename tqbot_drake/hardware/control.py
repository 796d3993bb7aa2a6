"""``tqbot control``: the walking controller as its own process against the robot over LCM.

The diagram is the hardware station (`make_station(scenario, hardware=True)`) with the same
controller (and optional policy) `tqbot walk` runs on the simulated one (`add_controller`).
The loop is message-driven — the robot is the clock (Drake's iiwa_controller pattern):

1. wait (at most ``first_status_timeout`` s) for a status; drop every status queued while the
   controller was starting, and wait for the next one: its utime becomes controller time 0
   (answering a queued status would start the CPG's clock that much ahead of the robot,
   which stays held on its stand until the first command arrives);
2. for each new status: advance the controller's Simulator to the status time (its 300 Hz
   CPG and spine drive tick up to it), then force-publish one command answering that status;
3. more than ``status_timeout`` s of waiting without a status ends the run with an error naming
   the channel: the bridge (or robot) stopped answering. Only time this process spent waiting
   counts, and what already arrived is read before judging: a controller that was itself
   stopped (SIGSTOP, a swap storm, a debugger) for longer than the timeout finds the bridge's
   statuses queued when it resumes, and must not blame the bridge for its own silence;
4. a bridge that reports damping, passive or e-stop after the controller drove it (its
   watchdog tripped, or its tilt e-stop) ends the run: the summary's ``bridge_stopped`` says
   what the bridge reports (its mode, watchdog trips, the controller's longest gap between
   answers) and that ``--rearm`` goes on; the bridge refuses every command until then.

5. a policy that reads the feet's contacts (``tqbot.foot_contact``) answers only statuses that
   carry them (``feet_valid``): one without — a driver with no foot sensors, sensors that
   stopped — ends the run with an error saying so, before any command from it; and so does
   one that reads the IMU's attitude or body rate (`tqbot_drake.rl.policy.policy_reads_imu`:
   a network, or a linear policy with those inputs) on statuses without them
   (``imu_valid``), which the hardware station would give it as a level, still body.

A bridge found stopped at the start gets no command unless ``rearm`` is set, which first
sends one MODE_REARM message (the explicit re-arm the bridge requires).
"""

import time

import numpy as np
from pydrake.lcm import DrakeLcm
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from tqbot_drake.controller import add_controller, gait_schedule
from tqbot_drake.errors import UserError
from tqbot_drake.hardware.realtime import realtime_scheduling
from tqbot_drake.hardware.safety import STOPPED
from tqbot_drake.hardware_station import COMMAND_PUBLISHER, STATUS_SUBSCRIBER, make_hardware_station
from tqbot_drake.rl.policy import (
    IMU_PORTS,
    load_policy_system,
    policy_command,
    policy_reads_imu,
)
from tqbot_drake.wire.lcmtypes.tqbot_lcm import tqbot_command_t, tqbot_status_t
from tqbot_drake.wire.messages import MODE_NAMES, make_command, no_gc_pauses


class NoRobotError(UserError):
    """No status arrived in time: no bridge is running, or it stopped."""


def make_control_diagram(scenario, gait="trot", policy=None, command=None, lcm=None,
                         allow_outside: bool = False):
    """(diagram, parts): hardware station + controller (+ policy: an exported policy's path,
    walking its own gait) on ``lcm``. ``command``: a spine policy's speed command
    (`tqbot_drake.rl.policy.policy_command`: its range's middle when None; outside the
    trained range refused unless ``allow_outside``)."""
    builder = DiagramBuilder()
    station = builder.AddNamedSystem("station", make_hardware_station(scenario, lcm))
    feedback, schedule = None, gait_schedule(gait)
    if policy is not None:
        feedback = load_policy_system(policy, scenario)
        schedule = feedback.gait_schedule()
        command = policy_command(feedback.task, command, allow_outside)
    elif command is not None:
        raise UserError("--command is a policy's speed command: give --policy")
    parts = add_controller(builder, station, scenario, schedule, feedback=feedback,
                           command=command)
    diagram = builder.Build()
    diagram.set_name("tqbot_control")
    return diagram, parts


class _LatestStatus:
    """The newest status (and how many arrived), from a subscription of our own beside the
    station's subscriber (whose Context copy updates only when the Simulator advances)."""

    def __init__(self, lcm, channel: str):
        self.count, self.msg = 0, None
        lcm.Subscribe(channel, self._handle)

    def _handle(self, data: bytes) -> None:
        self.msg = tqbot_status_t.decode(data)
        self.count += 1

    @property
    def utime(self):
        return self.msg.utime

    @property
    def mode(self):
        return self.msg.mode


def _drain(lcm) -> None:
    """Handles every message already queued on the bus."""
    while lcm.HandleSubscriptions(0) > 0:
        pass


#: [s] the longest single wait for messages inside `_wait_for_status`: a wait that takes longer
#: than it asked for (this process was stopped or starved meanwhile) counts only this much.
_WAIT_SLICE_S = 0.02


def _wait_for_status(lcm, latest: _LatestStatus, count: int, timeout: float, what: str,
                     channel: str) -> int:
    """Handles the bus until status number ``count + 1`` has arrived; returns the count.

    Silence is the time spent waiting, not the wall time: each wait asks for at most
    `_WAIT_SLICE_S` and counts no more than it asked for, so a controller stopped for seconds
    inside a wait does not charge the bridge with its own stall; and before judging, whatever
    already arrived is handled."""
    _drain(lcm)
    waited = 0.0
    while latest.count <= count:
        if waited >= timeout:
            _drain(lcm)  # one last look at what is queued
            if latest.count > count:
                break
            raise NoRobotError(f"no status on {channel} within {timeout:g} s ({what})")
        ask = min(_WAIT_SLICE_S, timeout - waited)
        started = time.monotonic()
        lcm.HandleSubscriptions(max(1, int(ask * 1000)))
        waited += min(time.monotonic() - started, ask)
    _drain(lcm)  # statuses queued behind it: answer the newest
    return latest.count


def _reads_imu(feedback) -> bool:
    """Whether the feedback system's output depends on the IMU: it has an IMU input port and,
    for an exported policy (a `PolicySystem` with its ``metadata``, whose IMU ports always
    exist), `policy_reads_imu` says its actor reads them."""
    if feedback is None or not any(feedback.HasInputPort(name) for name in IMU_PORTS):
        return False
    metadata = getattr(feedback, "metadata", None)
    return True if metadata is None else policy_reads_imu(metadata)


class ControlLoop:
    """The controller process's pieces: the diagram, its Simulator, the latest status."""

    def __init__(self, scenario, gait="trot", policy=None, command=None, lcm=None,
                 allow_outside: bool = False):
        self.scenario = scenario
        self.hw = scenario.hardware
        self.lcm = lcm if lcm is not None else DrakeLcm(self.hw.lcm_url)
        self.diagram, self.parts = make_control_diagram(scenario, gait, policy, command,
                                                        self.lcm, allow_outside)
        station = self.parts["station"]
        self.controller_id = station.GetSubsystemByName("command_encoder").controller_id
        self.publisher = station.GetSubsystemByName(COMMAND_PUBLISHER)
        self.latest = _LatestStatus(self.lcm, self.hw.status_channel)
        self.simulator = Simulator(self.diagram)
        self.context = self.simulator.get_mutable_context()
        cpg = self.parts["controller"].GetSubsystemByName("cpg")
        cpg.SetSoftStart(cpg.GetMyMutableContextFromRoot(self.context))
        self._pub_context = self.publisher.GetMyContextFromRoot(self.context)
        self.subscriber = station.GetSubsystemByName(STATUS_SUBSCRIBER)
        self._subscriber_context = self.subscriber.GetMyMutableContextFromRoot(self.context)
        feedback = self.parts["feedback"]
        # A policy that observes the feet's contacts needs a bridge whose driver reads them.
        self.reads_feet = feedback is not None and feedback.HasInputPort("foot_contact")
        # And one that reads the IMU, a bridge whose driver has one (the hardware station
        # gives a level, still body without it).
        self.reads_imu = _reads_imu(feedback)
        self._warm_up()
        self.simulator.Initialize()  # before any status: arming must not stall
        self.t0 = None
        self.answered = 0
        self._answered_count = self._armed_count = 0
        self.compute = []
        self._last_answer = None  # monotonic time of the last answer
        self.max_answer_gap_s = 0.0  # the longest wall time between two answers
        self.bridge_stopped = None  # what the bridge reported when it stopped taking commands
        self.realtime = None  # what `run_control` got of real-time scheduling

    def _warm_up(self, duration: float = 0.1) -> None:
        """Runs the controller for ``duration`` on a scratch Context before the first status,
        so first-call costs (compilation, caches) do not stall the first commands: measured,
        without it the first commands took up to 109 ms and the bridge's watchdog damped the
        robot 14 commands in. Nothing is published (the publisher is forced-only)."""
        scratch = Simulator(self.diagram)
        scratch.AdvanceTo(duration)
        cmd = self.parts["controller"].GetOutputPort("tqbot.command")
        cmd.Eval(self.parts["controller"].GetMyContextFromRoot(scratch.get_context()))

    def wait(self, timeout: float, what: str) -> None:
        """Handles the bus until a status newer than the last answered one arrives."""
        self._answered_count = _wait_for_status(self.lcm, self.latest, self._answered_count,
                                                timeout, what, self.hw.status_channel)

    def arm(self, rearm: bool = False) -> None:
        """After the first status: refuses (or re-arms) a stopped bridge, and drops every
        status seen so far. The clock starts at the first status `answer` answers, which
        `wait` must then bring: one that arrived after this drain, so at most about a period
        old. Measured before: a controller that came up 0.17-0.30 s after the bridge found
        status 0 still queued (DrakeLcm over udpm kept 2 of about 60 statuses sent while its
        process was busy), answered it, and ran its CPG that far ahead of the robot held on
        its stand; a two-process trot then went 26 % farther than the same trot in one
        process."""
        _drain(self.lcm)
        self._check_sensors(self.latest.msg)
        if self.latest.mode in STOPPED:
            if not rearm:
                raise UserError(f"the bridge is in {MODE_NAMES[self.latest.mode]} mode: it "
                                f"takes no command until re-armed (tqbot control --rearm)")
            self.lcm.Publish(self.hw.command_channel, make_command(
                self.latest.utime, self.latest.msg.sequence, None,
                tqbot_command_t.MODE_REARM, controller_id=self.controller_id).encode())
        self.t0 = None
        self._answered_count = self._armed_count = self.latest.count

    def answer(self) -> float:
        """Advances the controller to the latest status's time and publishes its command;
        returns that time [s]."""
        if self.t0 is None:
            if self.latest.count <= self._armed_count:
                raise RuntimeError("answer() after arm() needs a status that arrived after "
                                   "it: call wait() first")
            self.t0 = self.latest.utime
        self._check_sensors(self.latest.msg)
        t = (self.latest.utime - self.t0) * 1e-6
        started = time.perf_counter()
        # The newest status into the Context now. The subscriber's forced update syncs its
        # message count (so it schedules no update of its own inside AdvanceTo); its stored
        # message is then replaced by ours, because over udpm it was sometimes older than the
        # newest one handled (measured, with a check comparing the two after AdvanceTo: it
        # failed in 2 of about 10 two-process demo runs of 1500 statuses; DrakeLcm keeps one
        # message per subscription, drake#15234).
        self.subscriber.ExecuteForcedEvents(self._subscriber_context, publish=False)
        self._subscriber_context.SetAbstractState(0, self.latest.msg)
        self.simulator.AdvanceTo(max(t, self.context.get_time()))
        self.publisher.ForcedPublish(self._pub_context)
        self.compute.append(time.perf_counter() - started)
        now = time.monotonic()
        if self._last_answer is not None:
            self.max_answer_gap_s = max(self.max_answer_gap_s, now - self._last_answer)
        self._last_answer = now
        self.answered += 1
        self._answered_count = self.latest.count
        return t

    def _check_sensors(self, msg) -> None:
        """Refuses to drive a policy that reads the feet's contacts, or the IMU, from a status
        without them (a driver without foot sensors or IMU, or ones that stopped): zeros there
        would tell the policy that every foot is in the air, the identity attitude that the
        body is level."""
        if self.reads_feet and msg is not None and not msg.feet_valid:
            raise UserError(
                f"the policy reads the feet's contacts (tqbot.foot_contact), but status "
                f"{msg.sequence} from the bridge has none (feet_valid false: its driver has no "
                f"foot sensors, or they stopped reporting); run a policy that does not read "
                f"them, or a driver that does (--driver sim)")
        if self.reads_imu and msg is not None and not msg.imu_valid:
            raise UserError(
                f"the policy reads the IMU's attitude and body rate (imu.attitude, "
                f"imu.angular_velocity), but status {msg.sequence} from the bridge has none "
                f"(imu_valid false: its driver has no IMU, or it stopped reporting; the policy "
                f"would be told the body is level and still); run a policy that does not read "
                f"them, or a driver that does (--driver sim)")

    def check_bridge(self) -> str | None:
        """After answering: None while the bridge takes commands; once its latest status
        reports damping, passive or e-stop, what it says (kept in ``bridge_stopped``)."""
        msg = self.latest.msg
        if msg is None or msg.mode not in STOPPED or not self.answered:
            return None
        gap = self.max_answer_gap_s
        window = self.hw.hold_window_s
        cause = (f"its watchdog tripped {msg.watchdog_trips} time(s)"
                 if msg.watchdog_trips else "stopped")
        if gap > window:
            cause += (f"; this controller went {gap:.2f} s without answering, beyond the "
                      f"{window * 1e3:.0f} ms hold window")
        self.bridge_stopped = (f"the bridge is in {MODE_NAMES[msg.mode]} mode ({cause}) and "
                               f"refuses commands: tqbot control --rearm to go on")
        return self.bridge_stopped

    def run(self, duration: float | None, status_timeout: float) -> None:
        """Answers statuses until ``duration`` [s] of robot time, or until the bridge stops
        taking commands (`check_bridge`); raises `NoRobotError` after ``status_timeout`` s of
        waiting without a status."""
        while True:
            t = self.answer()
            if duration is not None and t >= duration:
                return
            self.wait(status_timeout, "the bridge stopped answering")
            if self.check_bridge() is not None:
                return

    def summary(self) -> dict:
        compute_ms = np.array(self.compute) * 1e3 if self.compute else np.zeros(1)
        msg = self.latest.msg
        return dict(statuses_answered=self.answered, controller_id=self.controller_id,
                    realtime=self.realtime,
                    controller_time_s=float(self.context.get_time()),
                    compute_ms_p50=float(np.percentile(compute_ms, 50)),
                    compute_ms_p99=float(np.percentile(compute_ms, 99)),
                    compute_ms_max=float(compute_ms.max()),
                    max_answer_gap_ms=self.max_answer_gap_s * 1e3,
                    skipped_statuses=int(self.latest.count - self.answered),
                    bridge_mode=None if msg is None else MODE_NAMES[msg.mode],
                    bridge_stopped=self.bridge_stopped)


def run_control(scenario, gait="trot", policy=None, command=None, duration=None, lcm=None,
                first_status_timeout: float = 10.0, status_timeout: float = 0.5,
                rearm: bool = False, allow_outside: bool = False,
                realtime_priority: int | None = None) -> dict:
    """Runs the loop of the module docstring; returns `ControlLoop.summary` (its
    ``bridge_stopped`` is not None when the run ended on a bridge that stopped taking
    commands; `tqbot control` then exits 1). Asks for
    real-time scheduling one priority below the bridge's (``realtime_priority``, default the
    scenario's ``hardware.realtime_priority``; the summary's ``realtime`` says what was
    granted)."""
    loop = ControlLoop(scenario, gait, policy, command, lcm, allow_outside)
    priority = (scenario.hardware.realtime_priority if realtime_priority is None
                else realtime_priority)
    with realtime_scheduling(max(priority - 1, 0) if priority else 0, "control") as realtime, \
            no_gc_pauses():
        loop.realtime = realtime
        loop.wait(first_status_timeout, "is the bridge running?")
        loop.arm(rearm)
        loop.wait(status_timeout, "the bridge stopped answering")
        loop.run(duration, status_timeout)
    return loop.summary()


__all__ = ["run_control", "ControlLoop", "make_control_diagram", "NoRobotError"]
