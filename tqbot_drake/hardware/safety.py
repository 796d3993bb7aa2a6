"""The bridge's safety: every command checked, clamped, and watched (Drake-free).

`Supervisor` sits between LCM and the motor driver. Messages go in through `receive` (raw
bytes, as they came off the bus); once per control period `tick` returns the `MotorCommand` the
driver must send, from the mode the supervisor is in:

========  =====================================================  ==============================
mode      the motors get                                         left by
========  =====================================================  ==============================
HOLD      the pose measured on entering HOLD, hold_kp / hold_kd   the first valid RUN command
RUN       the last applied command, clamped (held between        watchdog, MODE_DAMP, tilt
          commands like a zero-order hold)
DAMPING   kp 0, kd damping_kd, no τ_ff                           MODE_REARM (→ HOLD); after
                                                                 passive_after_s → PASSIVE
PASSIVE   the motors' brake / passive mode                       MODE_REARM (→ HOLD)
ESTOP     as DAMPING, sticky (tilt ≥ tilt_limit)                 MODE_REARM (→ HOLD)
========  =====================================================  ==============================

A message is rejected — never passed on, counted by kind in `counters` — when it cannot be
decoded (random bytes, another type's fingerprint), has another size than 16 motors, holds a
NaN or inf, arrives before the bridge's first status (a stale controller still running), has a
utime later than the latest status (it answers no status of this run) or a utime or sequence
that does not increase (a MODE_REARM may restart the sequence: a new controller), or an
unknown mode, or is a RUN command while the bridge is stopped, or comes from another
controller than the one driving the robot (``controller``). An accepted command is clamped
to the joint limits, |dq| ≤ speed_limit, 0 ≤ kp ≤ kp_max, 0 ≤ kd ≤ kd_max, |τ_ff| ≤
effort_limit, and the winch targets move at most winch_rate_limit per second (the spine's 1
rad/s); a command with anything clamped is counted in ``clamped``.

**One controller at a time.** Every command carries its controller's id (drawn anew by each
controller run). The bridge follows the controller whose RUN command first took it out of
HOLD; commands of any mode from any other id are refused (``rejected_controller``) — two
controllers started by mistake cannot interleave their commands, nor can a second one stop or
re-arm the robot while the first drives it. After a stop (watchdog, MODE_DAMP, passive,
e-stop) an explicit MODE_REARM from any controller hands the robot to that controller. This
guards against mistakes, not attackers: LCM has no authentication, and anyone who can send on
the bus can forge an id (TTL 0 keeps the bus on the robot's computer).

**The watchdog tells jitter from death.** In RUN, a valid command may come up to
``hold_window_s`` after the last one and is applied — the last command is held (a zero-order
hold) meanwhile, and a command that came more than ``late_after_periods`` after the last is
counted in ``late_commands`` (the gaps' histogram is in `gap_histogram`). With no valid
command for the whole window the mode becomes DAMPING at that instant (the bridge wakes for
it), and the next tick — within one period — sends the damping command: a dead controller is
damped ``hold_window_s`` after its last command, and the motors get it at most one period
later. A bridge that is itself late (an overrun) does not count against the controller: the
deadline is never earlier than ``hold_window_s`` − 1 period after the oldest status the
controller has not answered yet (a command answers every status up to its utime), and with no
unanswered status there is no deadline. Times come from the caller (the bridge's monotonic
clock; tests pass their own).
"""

import collections
import dataclasses
import time

import numpy as np

from tqbot_drake.metrics import roll_pitch_yaw
from tqbot_drake.wire.config import LEG_MOTORS, NUM_MOTORS, HardwareConfig
from tqbot_drake.wire.lcmtypes.tqbot_lcm import tqbot_command_t, tqbot_status_t
from tqbot_drake.wire.messages import REJECTION_KINDS, command_blocks

HOLD, RUN, DAMPING, PASSIVE, ESTOP = (tqbot_status_t.MODE_HOLD, tqbot_status_t.MODE_RUN,
                                      tqbot_status_t.MODE_DAMPING, tqbot_status_t.MODE_PASSIVE,
                                      tqbot_status_t.MODE_ESTOP)
STOPPED = (DAMPING, PASSIVE, ESTOP)
# Bin edges of the command-gap histogram [control periods]: on time, one or two periods
# missed, then the hold window's range.
GAP_EDGES_PERIODS = (1.5, 3.0, 6.0, 12.0, 24.0)


@dataclasses.dataclass
class MotorCommand:
    """What the driver sends to the 16 motors this period (output side, actuator order)."""

    q: np.ndarray
    dq: np.ndarray
    kp: np.ndarray
    kd: np.ndarray
    tau: np.ndarray
    passive: bool = False  # the motors' brake / idle mode (the other fields are then unused)
    mode: int = HOLD  # the supervisor's mode that produced it

    def within(self, config: HardwareConfig, tolerance: float = 1e-9) -> bool:
        """Whether every field is finite and inside the configuration's limits."""
        fields = np.stack([self.q, self.dq, self.kp, self.kd, self.tau])
        if fields.shape != (5, NUM_MOTORS) or not np.isfinite(fields).all():
            return False
        t = tolerance
        return bool((self.q >= np.asarray(config.joint_lower) - t).all()
                    and (self.q <= np.asarray(config.joint_upper) + t).all()
                    and (np.abs(self.dq) <= config.speed_limit + t).all()
                    and (self.kp >= 0).all() and (self.kd >= 0).all()
                    and (self.kp <= np.asarray(config.kp_max) + t).all()
                    and (self.kd <= np.asarray(config.kd_max) + t).all()
                    and (np.abs(self.tau) <= config.effort_limit + t).all())


class Supervisor:
    """The bridge's mode machine and command guard (see the module docstring)."""

    def __init__(self, config: HardwareConfig):
        self.config = config
        self.period = 1.0 / config.control_rate_hz
        self.lower = np.asarray(config.joint_lower, dtype=float)
        self.upper = np.asarray(config.joint_upper, dtype=float)
        self.kp_max = np.asarray(config.kp_max, dtype=float)
        self.kd_max = np.asarray(config.kd_max, dtype=float)
        self.mode = HOLD
        self.counters = {f"rejected_{k}": 0 for k in REJECTION_KINDS}
        self.counters.update(commands_applied=0, commands_clamped=0, watchdog_trips=0,
                             late_commands=0)
        self.controller_id = None  # the controller driving the robot (None: not yet)
        self._last_run_time = None  # when the last RUN command was applied
        #: applied RUN commands by their gap to the previous one [periods]: bin upper edges
        self.gap_edges = GAP_EDGES_PERIODS
        self.gap_counts = [0] * (len(GAP_EDGES_PERIODS) + 1)
        self.max_gap = 0.0  # [s]
        self.last_command_sequence = -1
        self._last_utime = None
        self._last_sequence = -1
        self._latest_status_utime = None
        self._measured_q = None
        self._hold_q = None
        self._applied = None  # the last applied (clamped) command, (5, 16)
        self._unanswered = collections.deque()  # (utime, publish time) of unanswered statuses
        self._last_accept_time = None
        self._stopped_since = None
        self._now = None
        self.last_answer_latency = None  # [s] status published → the command answering it

    # -- what the bridge tells the supervisor ---------------------------------------------
    def observe(self, status_utime: int, q, quaternion=None) -> None:
        """The state just read from the motors (and the IMU, None if absent), before the
        status with ``status_utime`` is published. Checks the tilt."""
        self._latest_status_utime = int(status_utime)
        self._measured_q = np.asarray(q, dtype=float).copy()
        if self._hold_q is None:
            self._hold_q = np.clip(self._measured_q, self.lower, self.upper)
        if quaternion is not None and self.mode not in (ESTOP, PASSIVE):
            roll, pitch, _ = roll_pitch_yaw(quaternion)
            if max(abs(roll), abs(pitch)) >= self.config.tilt_limit:
                self._set_mode(ESTOP)

    @property
    def total_rejected(self) -> int:
        return sum(self.counters[f"rejected_{k}"] for k in REJECTION_KINDS)

    def receive(self, data: bytes, now: float | None = None) -> str | None:
        """Checks one raw command message (received at ``now`` [s], default the monotonic
        clock); applies it if valid. Returns the rejection kind (one of `REJECTION_KINDS`) or
        None when accepted."""
        self._now = time.monotonic() if now is None else now
        kind = self._check(data)
        if kind is not None:
            self.counters[f"rejected_{kind}"] += 1
        return kind

    def _check(self, data: bytes) -> str | None:
        try:
            msg = tqbot_command_t.decode(data)
        except Exception:  # noqa: BLE001 — struct.error, ValueError (fingerprint), anything
            return "decode"
        if msg.num_motors != NUM_MOTORS:
            return "size"
        try:
            blocks = command_blocks(msg)
        except ValueError:
            return "size"
        if not np.isfinite(blocks).all():
            return "nonfinite"
        if self._latest_status_utime is None:
            return "early"
        if msg.utime > self._latest_status_utime:
            return "future"
        if msg.mode not in (tqbot_command_t.MODE_RUN, tqbot_command_t.MODE_DAMP,
                            tqbot_command_t.MODE_REARM):
            return "mode"
        restart = msg.mode == tqbot_command_t.MODE_REARM
        handover = restart and self.mode in STOPPED  # an explicit re-arm after a stop
        if self.controller_id is not None and msg.controller_id != self.controller_id \
                and not handover:
            return "controller"
        if self._last_utime is not None and msg.utime <= self._last_utime:
            return "order"
        if not restart and msg.sequence <= self._last_sequence:
            return "order"
        if msg.mode == tqbot_command_t.MODE_RUN and self.mode in STOPPED:
            return "mode"
        self._last_utime, self._last_sequence = msg.utime, msg.sequence
        self.last_answer_latency = None
        while self._unanswered and self._unanswered[0][0] <= msg.utime:
            utime, published = self._unanswered.popleft()
            if utime == msg.utime:
                self.last_answer_latency = self._now - published
        self._last_accept_time = self._now
        if msg.mode == tqbot_command_t.MODE_DAMP:
            if self.mode != PASSIVE:
                self._set_mode(DAMPING)
            return None
        if restart:
            if handover:
                self.controller_id = int(msg.controller_id)
                self._enter_hold()
            return None
        if self.controller_id is None:
            self.controller_id = int(msg.controller_id)
        self._note_gap()
        self._apply(blocks, msg.sequence)
        return None

    def _note_gap(self) -> None:
        """Counts a RUN command that came late, and its gap in the histogram."""
        if self.mode == RUN and self._last_run_time is not None:
            gap = self._now - self._last_run_time
            self.max_gap = max(self.max_gap, gap)
            periods = gap / self.period
            self.gap_counts[int(np.searchsorted(self.gap_edges, periods))] += 1
            if periods > self.config.late_after_periods:
                self.counters["late_commands"] += 1
        self._last_run_time = self._now

    def gap_histogram(self) -> dict:
        """Applied RUN commands by their gap to the previous one, in control periods."""
        edges = [0.0, *self.gap_edges]
        labels = [f"{a:g}-{b:g}" for a, b in zip(edges[:-1], edges[1:])]
        labels.append(f">{edges[-1]:g}")
        return dict(zip(labels, self.gap_counts))

    # -- the command that reaches the motors ----------------------------------------------
    def _apply(self, blocks: np.ndarray, sequence: int) -> None:
        q, dq, kp, kd, tau = blocks
        c = self.config
        clamped = np.stack([np.clip(q, self.lower, self.upper),
                            np.clip(dq, -c.speed_limit, c.speed_limit),
                            np.clip(kp, 0.0, self.kp_max), np.clip(kd, 0.0, self.kd_max),
                            np.clip(tau, -c.effort_limit, c.effort_limit)])
        # Winches: the target moves at most winch_rate_limit per period from the last one.
        w = slice(LEG_MOTORS, NUM_MOTORS)
        step = c.winch_rate_limit * self.period
        previous = (self._applied[0, w] if self.mode == RUN and self._applied is not None
                    else self._measured_q[w])
        clamped[0, w] = np.clip(clamped[0, w], previous - step, previous + step)
        clamped[1, w] = np.clip(clamped[1, w], -c.winch_rate_limit, c.winch_rate_limit)
        if not np.array_equal(clamped, blocks):
            self.counters["commands_clamped"] += 1
        self._applied = clamped
        self.counters["commands_applied"] += 1
        self.last_command_sequence = int(sequence)
        if self.mode == HOLD:
            self._set_mode(RUN)

    def _enter_hold(self) -> None:
        self._hold_q = np.clip(self._measured_q, self.lower, self.upper)
        self._applied = None
        self._set_mode(HOLD)

    def _set_mode(self, mode: int) -> None:
        if mode != self.mode:
            self.mode = mode
            self._stopped_since = self._now

    @property
    def last_accepted_utime(self) -> int | None:
        """[us] the time of the status the last accepted command answers (None: none yet)."""
        return self._last_utime

    def published(self, utime: int, now: float) -> None:
        """The bridge published the status with ``utime`` at ``now``."""
        self._unanswered.append((int(utime), now))
        if len(self._unanswered) > 1000:
            self._unanswered.popleft()

    @property
    def watchdog_deadline(self) -> float | None:
        """When the watchdog trips unless a valid command comes first (None: not armed)."""
        if self.mode != RUN or not self._unanswered or self._last_accept_time is None:
            return None
        window = self.config.hold_window_s
        return max(self._last_accept_time + window,
                   self._unanswered[0][1] + window - self.period)

    def check_watchdog(self, now: float | None = None) -> bool:
        """Trips the watchdog (RUN → DAMPING) if its deadline has passed; True if it did."""
        self._now = time.monotonic() if now is None else now
        deadline = self.watchdog_deadline
        if deadline is not None and self._now >= deadline - 1e-9:
            self.counters["watchdog_trips"] += 1
            self._set_mode(DAMPING)
            return True
        return False

    def tick(self, now: float | None = None) -> MotorCommand:
        """Once per control period (at ``now``): the watchdog, then the driver's command."""
        c = self.config
        self.check_watchdog(now)
        if self.mode == DAMPING and self._stopped_since is not None and \
                self._now - self._stopped_since >= c.passive_after_s - 1e-9:
            self._set_mode(PASSIVE)
        zeros = np.zeros(NUM_MOTORS)
        q = self._measured_q if self._measured_q is not None else zeros
        q = np.clip(q, self.lower, self.upper)
        if self.mode == HOLD:
            hold = self._hold_q if self._hold_q is not None else q
            return MotorCommand(hold.copy(), zeros, np.full(NUM_MOTORS, c.hold_kp),
                                np.full(NUM_MOTORS, c.hold_kd), zeros.copy(), mode=HOLD)
        if self.mode == RUN:
            return MotorCommand(*(row.copy() for row in self._applied), mode=RUN)
        if self.mode == PASSIVE:
            return MotorCommand(q.copy(), zeros, zeros.copy(), zeros.copy(), zeros.copy(),
                                passive=True, mode=PASSIVE)
        return MotorCommand(q.copy(), zeros, zeros.copy(),  # DAMPING, ESTOP
                            np.minimum(np.full(NUM_MOTORS, c.damping_kd), self.kd_max),
                            zeros.copy(), mode=self.mode)

    def status_fields(self) -> dict:
        """The bridge's part of the status message."""
        return dict(mode=int(self.mode), last_command_sequence=self.last_command_sequence,
                    rejected_total=self.total_rejected, controller_id=self.controller_id or 0,
                    **self.counters)


__all__ = ["Supervisor", "MotorCommand", "HOLD", "RUN", "DAMPING", "PASSIVE", "ESTOP"]
