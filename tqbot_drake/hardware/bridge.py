"""``tqbot bridge``: the on-robot process between LCM and the motors (Drake-free).

Every control period (300 Hz, paced on the monotonic clock) the bridge

1. asks the `Supervisor` for this period's `MotorCommand` (watchdog, mode) and sends it
   through the driver, which returns the motors' replies and the IMU;
2. lets the supervisor check the tilt, and publishes one ``tqbot_status_t`` on the status
   channel (utime = the robot's clock, sequence + 1);
3. until the next period, hands every message on the command channel to the supervisor,
   which checks, counts and applies it.

Every message received and every status published goes into an LCM event log (readable by
``lcm-logplayer``; `tqbot replay-log` plots it). On exit (duration, SIGINT, SIGTERM, a driver
fault) the motors get one damping command and, on the real robot, the passive mode, and the
bridge writes a JSON summary: counters, mode changes (with monotonic times), the
status→command latencies and the overruns of the period.
"""

import json
import select
import signal
import sys
import time
from pathlib import Path

import lcm
import numpy as np

from tqbot_drake.atomic import write_text_atomic
from tqbot_drake.errors import UserError
from tqbot_drake.hardware.drivers import A1Driver
from tqbot_drake.hardware.realtime import realtime_scheduling
from tqbot_drake.hardware.safety import DAMPING, MotorCommand, Supervisor
from tqbot_drake.hardware.sim_driver import SimDriver  # Drake only once built
from tqbot_drake.wire.config import NUM_MOTORS, HardwareConfig, load_hardware_config
from tqbot_drake.wire.messages import MODE_NAMES, no_gc_pauses, tqbot_status_t


class Bridge:
    """The loop above, over one ``lcm.LCM`` instance and one driver."""

    def __init__(self, config: HardwareConfig, driver, lc, log_path=None, clock=None):
        """``clock`` (seconds, default the monotonic clock) times the watchdog and latencies;
        lock-step tests pass the robot's clock."""
        self.clock = time.monotonic if clock is None else clock
        self.config = config
        self.driver = driver
        self.lc = lc
        self.period = 1.0 / config.control_rate_hz
        self.supervisor = Supervisor(config)
        self.sequence = -1
        self.status_utime = None  # [us] of the latest status
        self.log = None
        if log_path is not None:
            Path(log_path).parent.mkdir(parents=True, exist_ok=True)
            self.log = lcm.EventLog(str(log_path), "w", overwrite=True)
        self.latencies = []     # [s] status published → its command received
        self.overruns = 0
        self.max_tick_late_s = 0.0  # the latest a period's step started after its tick
        self.mode_times = []    # (monotonic time, mode name)
        self.first_command_time = self.last_command_time = None  # of the applied commands
        self.first_command_utime = None  # [us] the status the first applied command answers
        self.sent_mode_times = []  # (time, mode) of the ticks whose motor command changed mode
        self._sent_mode = None
        self._stop = False
        self.realtime = None  # what `run_bridge` got of real-time scheduling
        self._subscription = lc.subscribe(config.command_channel, self._on_command)

    def _on_command(self, channel, data) -> None:
        now = self.clock()
        if self.log is not None:
            self.log.write_event(int(time.time() * 1e6), channel, data)
        applied_before = self.supervisor.counters["commands_applied"]
        mode_before = self.supervisor.mode
        self.supervisor.receive(data, now)
        self._note_mode(mode_before)
        if self.supervisor.counters["commands_applied"] > applied_before:
            if self.supervisor.last_answer_latency is not None:
                self.latencies.append(self.supervisor.last_answer_latency)
            if self.first_command_time is None:
                self.first_command_time = now
                self.first_command_utime = self.supervisor.last_accepted_utime
            self.last_command_time = now

    def _publish(self, state) -> None:
        s = self.supervisor
        msg = tqbot_status_t()
        self.sequence += 1
        msg.utime, msg.sequence, msg.num_motors = self.status_utime, self.sequence, NUM_MOTORS
        msg.q, msg.dq, msg.tau_est = state.q.tolist(), state.dq.tolist(), state.tau.tolist()
        msg.temperature = state.temperature.tolist()
        msg.error_code = [int(e) for e in state.error]
        msg.imu_valid = state.quaternion is not None
        if msg.imu_valid:
            msg.imu_quaternion = list(map(float, state.quaternion))
            msg.imu_angular_velocity = list(map(float, state.angular_velocity))
            msg.imu_acceleration = list(map(float, state.acceleration))
        msg.feet_valid = state.foot_contact is not None
        if msg.feet_valid:
            msg.foot_contact = [bool(c) for c in state.foot_contact]
        for key, value in s.status_fields().items():
            setattr(msg, key, value)
        data = msg.encode()
        s.published(msg.utime, self.clock())
        self.lc.publish(self.config.status_channel, data)
        if self.log is not None:
            self.log.write_event(int(time.time() * 1e6), self.config.status_channel, data)

    def _observe(self, state) -> None:
        before = self.supervisor.mode
        self.status_utime = self.driver.time_us()  # this period's status time
        self.supervisor.observe(self.status_utime, state.q, state.quaternion)
        self._note_mode(before)

    def _note_mode(self, before) -> None:
        if self.supervisor.mode != before or not self.mode_times:
            self.mode_times.append((self.clock(), MODE_NAMES[self.supervisor.mode]))

    def stop(self, *_):
        self._stop = True

    def _drain(self, fileno) -> None:
        """Handles every message already waiting on the bus."""
        if fileno is None:
            while self.lc.handle_timeout(0) > 0:
                pass
            return
        while select.select([fileno], [], [], 0)[0]:
            self.lc.handle_timeout(0)

    def start(self) -> None:
        """Reads the motors (passive) and publishes the first status."""
        state = self.driver.read()
        self._observe(state)
        self._publish(state)

    def step(self) -> None:
        """One control period: the supervisor's command to the driver, the status out."""
        before = self.supervisor.mode
        now = self.clock()
        command = self.supervisor.tick(now)
        self._note_mode(before)
        if self.supervisor.mode != self._sent_mode:  # what the motors get changes this tick
            self._sent_mode = self.supervisor.mode
            self.sent_mode_times.append((now, MODE_NAMES[self._sent_mode]))
        state = self.driver.exchange(command)
        self._observe(state)
        self._publish(state)

    def run(self, duration: float | None = None) -> dict:
        """`start`, then one `step` per period, handling commands in between, until
        ``duration`` [s] (None: until stopped); returns the summary."""
        if self.clock is not time.monotonic:
            raise ValueError("Bridge.run paces on the monotonic clock: build it without clock")
        self.start()
        start = next_tick = time.monotonic()
        error = None
        fileno = self.lc.fileno()
        try:
            while not self._stop and (duration is None or next_tick - start < duration):
                next_tick += self.period
                while True:
                    self._drain(fileno)  # commands that queued up first: never blame the
                    now = time.monotonic()  # controller for a period the bridge was late
                    remaining = next_tick - now
                    if remaining <= 0:
                        break
                    deadline = self.supervisor.watchdog_deadline
                    if deadline is not None and deadline <= now:
                        before = self.supervisor.mode
                        self.supervisor.check_watchdog(now)  # trips now, damps next tick
                        self._note_mode(before)
                        continue
                    wait = remaining if deadline is None else min(remaining, deadline - now)
                    if fileno is None:
                        self.lc.handle_timeout(max(1, int(wait * 1000)))
                        continue
                    ready, _, _ = select.select([fileno], [], [], wait)
                    if ready:
                        self.lc.handle_timeout(0)
                self.max_tick_late_s = max(self.max_tick_late_s, -remaining)
                if -remaining > self.period:
                    self.overruns += 1
                    next_tick = time.monotonic()  # late by a whole period: do not catch up
                self.step()
        except Exception as e:  # noqa: BLE001 — a driver fault: stop the motors, then report
            error = f"{type(e).__name__}: {e}"
        finally:
            self._shutdown()
        return self.summary(time.monotonic() - start, error)

    def _shutdown(self) -> None:
        zeros = np.zeros(NUM_MOTORS)
        try:
            q = self.supervisor._measured_q if self.supervisor._measured_q is not None else zeros
            self.driver.exchange(MotorCommand(q, zeros, zeros, np.full(
                NUM_MOTORS, self.config.damping_kd), zeros, mode=DAMPING))
        except Exception:  # noqa: BLE001 — the driver may be what failed
            pass
        try:
            self.lc.unsubscribe(self._subscription)
        except Exception:  # noqa: BLE001 — a bus without unsubscribe
            pass

    def summary(self, wall: float, error=None) -> dict:
        latencies = np.array(self.latencies) * 1e3
        p50, p99 = np.percentile(latencies, [50, 99]) if len(latencies) else (None, None)
        result = dict(wall_s=wall, statuses=self.sequence + 1, overruns=self.overruns,
                      max_tick_late_ms=self.max_tick_late_s * 1e3,
                      **{k: v for k, v in self.supervisor.status_fields().items()
                         if k != "mode"},
                      mode=MODE_NAMES[self.supervisor.mode],
                      mode_changes=[dict(monotonic_s=t, mode=m) for t, m in self.mode_times],
                      motor_mode_changes=[dict(monotonic_s=t, mode=m)
                                          for t, m in self.sent_mode_times],
                      latency_ms_p50=None if p50 is None else float(p50),
                      latency_ms_p99=None if p99 is None else float(p99), error=error,
                      first_command_monotonic_s=self.first_command_time,
                      first_command_utime_s=None if self.first_command_utime is None
                      else self.first_command_utime * 1e-6,
                      last_command_monotonic_s=self.last_command_time,
                      command_gap_periods=self.supervisor.gap_histogram(),
                      max_command_gap_ms=self.supervisor.max_gap * 1e3,
                      hold_window_ms=self.config.hold_window_s * 1e3,
                      realtime=self.realtime)
        if hasattr(self.driver, "summary"):
            result["driver"] = self.driver.summary()
        return result


class DrakeLcmBus:
    """A `pydrake.lcm.DrakeLcm` seen through the part of ``lcm.LCM``'s interface the bridge
    uses, so in-process tests run the bridge and `tqbot control` on one ``memq://`` bus."""

    def __init__(self, drake_lcm):
        self._lcm = drake_lcm

    def subscribe(self, channel, handler):
        return self._lcm.Subscribe(channel, lambda data: handler(channel, data))

    def unsubscribe(self, subscription):
        pass

    def publish(self, channel, data):
        self._lcm.Publish(channel, data)

    def handle_timeout(self, timeout_ms):
        return self._lcm.HandleSubscriptions(int(timeout_ms))

    def fileno(self):
        return None


def make_driver(name: str, config: HardwareConfig, scenario_file=None, **kwargs):
    """The bridge's driver: ``a1`` (the motors' serial buses) or ``sim`` (the Drake station in
    real time)."""
    if name == "a1":
        return A1Driver(config, **kwargs)
    if name == "sim":
        return SimDriver(scenario_file, **kwargs)
    raise UserError(f"unknown driver {name!r} (sim, a1)")


def run_bridge(driver_name: str, scenario_file=None, lcm_url=None, duration=None,
               log_path=None, summary_path=None, lc=None,
               realtime_priority: int | None = None) -> dict:
    """`tqbot bridge`: builds the driver and the LCM instance, asks for real-time scheduling
    (``realtime_priority``, default the scenario's ``hardware.realtime_priority``, or none for
    a driver whose ``realtime_by_default`` is False: the sim driver; the summary's
    ``realtime`` says what was granted and why not), runs, writes the summary."""
    config = load_hardware_config(scenario_file)
    driver = make_driver(driver_name, config, scenario_file)
    priority, skipped = realtime_priority, None
    if priority is None:  # the scenario's, unless the driver simulates the robot
        default = config.realtime_priority
        priority = default if driver.realtime_by_default else 0
        if default > 0 and not driver.realtime_by_default:
            skipped = (f"not requested for the {driver_name} driver (it simulates the robot in "
                       "the loop; --rt-priority N asks anyway)")
    if not driver.has_imu:
        print("tqbot bridge: warning: no IMU on this driver: the tilt e-stop is unavailable",
              file=sys.stderr)
    if not driver.has_feet:
        print("tqbot bridge: warning: no foot sensors on this driver: a policy that reads the "
              "feet's contacts cannot run", file=sys.stderr)
    for line in getattr(driver, "warnings", lambda: [])():
        print(f"tqbot bridge: warning: {line}", file=sys.stderr)
    lc = lc if lc is not None else lcm.LCM(lcm_url or config.lcm_url)
    bridge = Bridge(config, driver, lc, log_path)
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, bridge.stop)
    try:
        # After the build (it may allocate); for the run only (realtime_scheduling).
        with realtime_scheduling(priority, "bridge") as realtime, no_gc_pauses():
            bridge.realtime = realtime
            if skipped:
                realtime["reason"] = skipped  # see SimDriver.realtime_by_default
            summary = bridge.run(duration)
    finally:
        driver.close()
    if summary_path is not None:
        Path(summary_path).parent.mkdir(parents=True, exist_ok=True)
        write_text_atomic(Path(summary_path), json.dumps(summary, indent=2) + "\n")
    return summary


__all__ = ["Bridge", "run_bridge", "make_driver", "DrakeLcmBus"]
